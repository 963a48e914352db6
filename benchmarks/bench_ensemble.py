"""Ensembles on Dask: a sweep of 8 runs on a LocalCluster of 2 workers
against the same runs one after another in this process, and the overhead
per task (scheduling, file handling, progress) against the run itself.

    python benchmarks/bench_ensemble.py               # 8 runs, N = 64, 10 steps
    python benchmarks/bench_ensemble.py --n 64 --runs 8 --steps 10

Serial: granstab.ensemble.runs.run_member (the task) called in a loop.
Parallel: granstab.ensemble.run on a LocalCluster of 2 processes (one
force-kernel thread each, as the serial runs), started
before the clock (its start-up is timed apart). Overhead: the same sweep on
a LocalCluster of 1 worker, (its wall time - the seconds the tasks report
for their own runs, from DIR/progress.json) / runs, as a fraction of one
run's seconds. Also the tasks' own seconds over the wall time on 2 workers
(2.0: both workers always busy) and the load average, since other jobs on
the cores limit the speed-up. One measurement each, on a shared 2-core
machine: other jobs on the cores show up in every number.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

from common import parser
from granstab.ensemble import Sweep, run
from granstab.ensemble.cluster import local_client
from granstab.ensemble.runs import run_member, run_path


def sweep(n: int, runs: int, steps: int) -> Sweep:
    return Sweep.from_dict(
        {
            "scene": {"n": n, "mu": 10.0},
            "protocol": {"dgamma": 1e-3, "gamma_max": steps * 1e-3},
            "seeds": {"count": runs},
        }
    )


def serial(s: Sweep, out: Path) -> tuple[float, list[float]]:
    t0 = time.perf_counter()
    seconds = []
    for m in s.members():
        path = run_path(out, m)
        path.parent.mkdir(parents=True, exist_ok=True)
        seconds.append(run_member(m, str(path))["seconds"])
    return time.perf_counter() - t0, seconds


def on_cluster(s: Sweep, out: Path, workers: int) -> tuple[float, float, list[float]]:
    t0 = time.perf_counter()
    client = local_client(workers, threads=1)  # as the serial runs
    t_start = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        run(s, out, client=client, progress=False)
        wall = time.perf_counter() - t0
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    members = json.loads((out / "progress.json").read_text())["members"].values()
    return t_start, wall, [m["seconds"] for m in members]


def main():
    ap = parser(__doc__)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args()
    s = sweep(args.n, args.runs, args.steps)
    load0 = f"{os.getloadavg()[0]:.2f}"  # other jobs on the cores
    with tempfile.TemporaryDirectory() as d:
        t_serial, seconds = serial(s, Path(d) / "serial")
        start2, t_two, two_seconds = on_cluster(s, Path(d) / "two", 2)
        start1, t_one, task_seconds = on_cluster(s, Path(d) / "one", 1)
    per_run = sum(seconds) / len(seconds)
    overhead = (t_one - sum(task_seconds)) / len(task_seconds)
    print(f"{args.runs} runs, N = {args.n}, {args.steps} steps; one run {per_run:.2f} s (mean)")
    print(f"serial (one after another, this process): {t_serial:.1f} s")
    print(f"2 workers: {t_two:.1f} s (+ {start2:.1f} s cluster start): speed-up {t_serial / t_two:.2f}x")
    # how busy the workers were kept: 2 when both always run a task, whatever else loads the cores
    print(f"2 workers: tasks' own seconds / wall = {sum(two_seconds) / t_two:.2f}")
    print(f"load average before/after: {load0} / {os.getloadavg()[0]:.2f}")
    print(f"1 worker: {t_one:.1f} s (+ {start1:.1f} s cluster start), the tasks' own runs {sum(task_seconds):.1f} s")
    print(f"overhead per task: {overhead:.3f} s = {100 * overhead / per_run:.1f} % of a run")


if __name__ == "__main__":
    main()
