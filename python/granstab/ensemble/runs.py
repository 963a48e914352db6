"""The runs of a sweep on dask.distributed: one task = one AQS run writing
its own run file DIR/runs/<group>_seed<k>.h5 (granstab.storage's format,
the one `granstab inspect` reads and `granstab aqs` resumes).

Fault tolerance comes from the run files: a task starts by resuming its
file from the last checkpoint (AQSRun), so a task retried after its worker
died (Dask reschedules it; `retries` covers exceptions) loses at most the
work since that checkpoint and produces the same bits. Before submitting,
every existing file is classified: finished (skipped), unfinished (resumed),
unreadable (reported as corrupt, recomputed only with redo_failed). Runs
that failed are listed in DIR/failures.json with their error and are
retried only with redo_failed; the other runs go on regardless.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
import uuid
from pathlib import Path

from . import cluster
from .cluster import BLAS_THREADS, DEFAULT_DASHBOARD, THREADS_ENV
from .progress import SweepProgress, checkpoint_of
from .sweep import Member, Sweep

DEFAULT_WORKERS = 2  # processes of the LocalCluster
DEFAULT_RETRIES = 2  # of a task that raised (a killed worker's task is rescheduled regardless)
FAILURES = "failures.json"
POLL_SECONDS = 2.0
TASK_PREFIX = "granstab-run-"  # a task's Dask key: prefix, member name, a tag of the call
# A running task's step and strain, sent as Dask events on this topic (+ the
# call's tag) at most every REPORT_SECONDS: the progress of running runs.
PROGRESS_TOPIC = "granstab-progress-"
REPORT_SECONDS = 1.0


def run_path(out, member: Member) -> Path:
    return Path(out) / "runs" / f"{member.name}.h5"


def _reporter(name: str, topic: str, start: dict | None):
    """Log {name, step, gamma} on the running worker's event `topic`: now
    (the task has started, at its checkpoint `start`), then as an AQSRun
    on_step at most every REPORT_SECONDS."""
    from distributed import get_worker

    worker, last = get_worker(), [time.monotonic()]
    start = start or {}
    worker.log_event(topic, {"name": name, "step": int(start.get("step", 0)), "gamma": float(start.get("gamma", 0.0))})

    def report(step, packing, record):
        now = time.monotonic()
        if now - last[0] >= REPORT_SECONDS:
            last[0] = now
            worker.log_event(topic, {"name": name, "step": int(step), "gamma": float(record["gamma"])})

    return report


def run_member(member: Member, path: str, topic: str | None = None) -> dict:
    """The task: start or resume one run; what it did, for the progress.
    topic: report the steps as they are done on this Dask event topic (on
    a worker only)."""
    from threadpoolctl import threadpool_limits

    from ..aqs import AQSRun

    t0 = time.perf_counter()
    threads = int(os.environ.get(THREADS_ENV, "1"))
    before = checkpoint_of(path)
    scene = dataclasses.replace(member.scene, threads=threads)
    on_step = None if topic is None else _reporter(member.name, topic, before)
    with threadpool_limits(limits=BLAS_THREADS, user_api="blas"):
        data = AQSRun(path, scene, member.protocol, progress=False, on_step=on_step).run()
    ck = data["checkpoint"]
    return {
        "name": member.name,
        "resumed_from": None if before is None else int(before["step"]),
        "step": int(ck["step"]),
        "events": int(ck["events"]),
        "gamma": float(ck["gamma"]),
        "seconds": time.perf_counter() - t0,
    }


def _load_failures(out: Path) -> dict:
    p = out / FAILURES
    return json.loads(p.read_text()) if p.exists() else {}


def _write_json(path: Path, obj):
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True))
    os.replace(tmp, path)


def classify(sweep: Sweep, out, redo_failed: bool = False) -> dict:
    """Each member's state before running: name -> (member, state, checkpoint)
    with state 'done', 'todo' (new or unfinished), 'corrupt' or 'failed'.
    With redo_failed, corrupt files are deleted and failed runs are todo."""
    out = Path(out)
    failures = _load_failures(out)
    states: dict[str, tuple[Member, str, dict | None]] = {}
    for m in sweep.members():
        path = run_path(out, m)
        try:
            ck = checkpoint_of(path)
        except (OSError, ValueError, KeyError) as exc:
            if redo_failed:
                path.unlink()
                states[m.name] = (m, "todo", None)
            else:
                states[m.name] = (m, "corrupt", {"error": f"{path.name}: unreadable run file ({exc})"})
            continue
        if ck is not None and ck.get("finished"):
            states[m.name] = (m, "done", ck)
        elif m.name in failures and not redo_failed:
            states[m.name] = (m, "failed", {"error": failures[m.name]})
        else:
            states[m.name] = (m, "todo", ck)
    return states


def run(
    sweep: Sweep,
    out,
    client=None,
    workers: int | None = None,
    threads: int | None = None,
    redo_failed: bool = False,
    retries: int = DEFAULT_RETRIES,
    progress: bool = True,
    dashboard: str = DEFAULT_DASHBOARD,
) -> list[Path]:
    """Run every member of the sweep not yet finished; return the paths of
    the finished run files, in the sweep's order. client: a
    dask.distributed.Client (default: a LocalCluster of `workers`
    processes, DEFAULT_WORKERS by default, with `threads` force-kernel
    threads each and its dashboard on `dashboard`, printed on stderr,
    closed at the end: granstab.ensemble.cluster.local_client). Failed
    and corrupt runs are reported on stderr and in DIR/progress.json and
    DIR/failures.json."""
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    states = classify(sweep, out, redo_failed)
    todo = [m for m, state, _ in states.values() if state == "todo"]
    failures = {name: info["error"] for name, (m, state, info) in states.items() if state in ("corrupt", "failed")}
    own = client is None and bool(todo)
    if own:
        client = cluster.local_client(workers or DEFAULT_WORKERS, threads, dashboard)
        print(f"# granstab ensemble: {cluster.dashboard_note(client)}", file=sys.stderr)
    try:
        prog = SweepProgress(out, states, {name: run_path(out, m) for name, (m, _, _) in states.items()}, progress)
        try:
            if todo:
                failures.update(_execute(client, todo, out, retries, prog))
        finally:
            prog.close()
    finally:
        if own:
            local = client.cluster
            client.close()
            local.close()
    _write_json(out / FAILURES, {k: v for k, v in failures.items() if states[k][1] != "corrupt"})
    for name, error in failures.items():
        print(f"granstab ensemble: {name} failed: {error}", file=sys.stderr)
    return [run_path(out, m) for m, _, _ in states.values() if _finished(run_path(out, m))]


def _finished(path) -> bool:
    try:
        ck = checkpoint_of(path)
    except (OSError, ValueError, KeyError):
        return False
    return ck is not None and bool(ck.get("finished"))


def _execute(client, todo: list, out: Path, retries: int, prog: SweepProgress) -> dict:
    """Submit the runs, follow them to the end; name -> error of those that failed."""
    # keys unique to this call: two sweeps on one scheduler may share members, never their files
    tag = uuid.uuid4().hex[:8]
    topic = f"{PROGRESS_TOPIC}{tag}"
    reported: dict[str, dict] = {}
    # called on the client's event-loop thread: one dict item set per event
    client.subscribe_topic(topic, lambda event: reported.__setitem__(event[1]["name"], event[1]))
    futures = {
        client.submit(
            run_member, m, str(run_path(out, m)), topic, key=f"{TASK_PREFIX}{m.name}-{tag}", retries=retries
        ): m
        for m in todo
    }
    try:
        return _follow(client, futures, prog, reported)
    finally:
        client.unsubscribe_topic(topic)


def _follow(client, futures: dict, prog: SweepProgress, reported: dict) -> dict:
    """Wait for the runs, updating the progress; name -> error of those that failed."""
    from dask.distributed import wait

    pending, failures = set(futures), {}
    while pending:
        try:
            done, pending = wait(pending, timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        for f in done:
            name = futures[f].name
            if f.status == "finished":
                prog.finished(name, f.result())
            elif f.status == "cancelled":  # the scheduler forgot it (lost, or restarted)
                failures[name] = "cancelled: the scheduler lost the task"
                prog.failed(name, failures[name])
            else:
                exc = f.exception()
                failures[name] = f"{type(exc).__name__}: {exc}"
                prog.failed(name, failures[name])
        seen = dict(reported)
        prog.poll([name for name in _processing(client, futures, pending) if name in seen], seen)
    return failures


def _processing(client, futures: dict, pending: set) -> list[str]:
    """Names of the pending runs that the scheduler has given to a worker
    (a worker may hold more than it runs: those that reported have started)."""
    try:
        keys = {k for ks in client.processing().values() for k in ks}
    except Exception:  # the scheduler is between workers: report none running
        return []
    return [futures[f].name for f in pending if f.key in keys]
