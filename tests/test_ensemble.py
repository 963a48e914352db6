"""granstab.ensemble: sweeps on a dask LocalCluster of 2 processes, equality
with serial `granstab aqs` runs, fault injection (SIGKILL of a worker,
corrupt run files), idempotent reruns, bad sweep files, and the summary's
numbers against the run files read directly with h5py."""

import json
import os
import shutil
import signal
import threading
import time

import h5py
import numpy as np
import pytest
from scipy import stats

from granstab import InvalidInput
from granstab.cli import main
from granstab.ensemble import Sweep, run
from granstab.ensemble import cluster as ens_cluster
from granstab.ensemble import runs as ens_runs
from granstab.ensemble.bootstrap import bootstrap
from granstab.ensemble.summary import summarize
from granstab.schema import TIMING_COLUMNS

pytest.importorskip("dask.distributed")

SWEEP = """
seeds = [0, 1]
[scene]
n = [16, 32]
mu = 10.0
[protocol]
dgamma = 1e-3
gamma_max = 1e-2
checkpoint_seconds = 0.001
"""
# its N = 16 members only: the same run files, in half the time
SWEEP_16 = SWEEP.replace("n = [16, 32]", "n = 16")
TIMING = TIMING_COLUMNS


@pytest.fixture(scope="module")
def client():
    c = ens_cluster.local_client(2)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def finished(tmp_path_factory, client):
    """The small sweep, run once on the cluster."""
    d = tmp_path_factory.mktemp("ensemble")
    (d / "sweep.toml").write_text(SWEEP)
    sweep = Sweep.from_toml(d / "sweep.toml")
    out = d / "out"
    paths = run(sweep, out, client=client, progress=False)
    summarize(out)
    return sweep, out, paths


def _serial(tmp_path, member, name="serial.h5"):
    """The member run alone by `granstab aqs`."""
    s, p = member.scene, member.protocol
    path = tmp_path / name
    argv = ["aqs", "--out", str(path), "--n", str(s.n), "--mu", repr(s.model.mu), "--seed", str(s.seed)]
    argv += ["--dgamma", repr(p.dgamma), "--gamma-max", repr(p.gamma_max)]
    argv += ["--checkpoint-seconds", repr(p.checkpoint_seconds), "--no-progress"]
    assert main(argv) == 0
    return path


def _tables(path) -> dict:
    """Every non-timing dataset, every attribute, of a run file (h5py directly)."""
    out = {}
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            if name.split("/")[-1] in TIMING:
                return  # their values and so their digests differ between runs
            for k, v in obj.attrs.items():
                out[f"{name}@{k}"] = v
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]

        f.visititems(visit)
        for k in ("scene", "protocol"):
            out.update({f"{k}@{a}": v for a, v in f[k].attrs.items()})
    return out


def _assert_same_run(a, b):
    ta, tb = _tables(a), _tables(b)
    assert sorted(ta) == sorted(tb)
    for k in ta:
        if k.endswith("granstab_version"):
            continue
        x, y = np.asarray(ta[k]), np.asarray(tb[k])
        assert np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"), k


def test_runs_complete_and_equal_to_serial_aqs(finished, tmp_path):
    sweep, out, paths = finished
    members = sweep.members()
    assert [p.name for p in paths] == [f"{m.name}.h5" for m in members]
    assert sorted({m.scene.n for m in members}) == [16, 32] and len(members) == 4
    for m, path in zip(members, paths):
        with h5py.File(path, "r") as f:
            assert bool(f["checkpoint"].attrs["finished"])
            assert f["records/step"][-1] == 10
        _assert_same_run(path, _serial(tmp_path, m, f"{m.name}.h5"))
    state = json.loads((out / "progress.json").read_text())
    assert (state["done"], state["failed"], state["steps_done"], state["steps_total"]) == (4, 0, 40, 40)


def _worker_threads():
    from threadpoolctl import threadpool_info

    blas = {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
    return blas, os.environ[ens_cluster.THREADS_ENV]


def test_local_cluster_workers_do_not_oversubscribe_the_cores(client):
    per_worker = client.run(_worker_threads)
    assert len(per_worker) == 2
    for blas, threads in per_worker.values():
        assert blas == {1}
        assert int(threads) == max(1, (os.cpu_count() or 1) // 2)


def _direct(path) -> dict:
    with h5py.File(path, "r") as f:
        ev = {
            k: f[f"events/table/{k}"][()] if "events/table" in f else np.zeros(0) for k in ("kind", "gamma_c", "x_real")
        }
        kind, gc = ev["kind"], ev["gamma_c"]
        n = int(f["scene"].attrs["n"])
        g = f["records/gamma"][()]
        return {
            "gamma_c1": gc[kind == 0].min() if np.any(kind == 0) else np.nan,
            "gamma_end": f["records/gamma"][-1],
            "births": np.sum(kind == 0) / ((g[-1] - g[0]) * 3 * n),
            "sigma_xy": f["records/sigma_xy"][()],
            "pairs_per_mode": f["records/n_pairs"][()] / (3 * n),
            "x_real": ev["x_real"],
        }


def test_summary_numbers_match_the_run_files(finished):
    sweep, out, paths = finished
    with h5py.File(out / "summary.h5", "r") as s:
        for m in sweep.members()[::2]:
            g = s[f"groups/{m.group}"]
            runs = [_direct(out / "runs" / f"{m.group}_seed{k}.h5") for k in (0, 1)]
            g1 = np.array([r["gamma_c1"] for r in runs])
            assert np.allclose(g["pooled/gamma_c1"][()], g1, equal_nan=True)
            assert g.attrs["runs_with_birth"] == np.isfinite(g1).sum()
            born = np.isfinite(g1)
            assert g.attrs["censored_fraction"] == np.mean(~born)
            km = stats.ecdf(
                stats.CensoredData(uncensored=g1[born], right=[r["gamma_end"] for r in runs if np.isnan(r["gamma_c1"])])
            ).sf
            below = np.flatnonzero(km.probabilities <= 0.5 + 1e-12)
            median = km.quantiles[below[0]] if below.size else np.nan
            assert np.array_equal(g.attrs["gamma_c1_survival_median"], median, equal_nan=True)
            assert g.attrs["birth_rate"] == pytest.approx(np.mean([r["births"] for r in runs]))
            sig = np.array([r["sigma_xy"] for r in runs])
            assert np.allclose(g["curves/sigma_xy_mean"][()], sig.mean(axis=0), rtol=1e-12, atol=0)
            assert np.allclose(g["curves/sigma_xy_std"][()], sig.std(axis=0, ddof=1), rtol=1e-12, atol=0)
            ppm = np.array([r["pairs_per_mode"] for r in runs]).mean(axis=0)
            assert np.allclose(g["curves/pairs_per_mode_mean"][()], ppm)
            x = np.concatenate([r["x_real"] for r in runs])
            assert g.attrs["x_real_median"] == pytest.approx(np.median(x[np.isfinite(x)]))
        medians = [g.attrs["gamma_c1_survival_median"] for g in s["groups"].values()]
        assert [int(g["scene"].attrs["n"]) for g in s["groups"].values()] == [16, 32]
        fits = list(s.get("scaling", {}).values())
        if np.all(np.isfinite(medians)):
            assert len(fits) == 1 and list(fits[0]["n"][()]) == [16, 32]
            assert fits[0].attrs["exponent"] == pytest.approx(np.log(medians[1] / medians[0]) / np.log(2.0))
        else:
            assert not fits
    report = (out / "report.md").read_text()
    assert "Finite-size scaling" in report
    for png in ("survival", "pairs", "distributions", "stress"):
        assert (out / "plots" / f"{png}.png").stat().st_size > 1000


def test_bootstrap_error_of_a_mean_is_the_standard_error():
    x = np.random.default_rng(7).normal(size=400)
    assert bootstrap(x, np.mean) == pytest.approx(1.0 / np.sqrt(400), rel=0.1)
    assert np.isnan(bootstrap(x[:1], np.mean))


def test_rerun_of_a_finished_dir_does_no_work(finished, monkeypatch):
    sweep, out, paths = finished
    before = {p: os.stat(p).st_mtime_ns for p in paths}

    def no_cluster(workers):
        raise AssertionError("a cluster was started for a finished sweep")

    monkeypatch.setattr(ens_cluster, "local_client", no_cluster)
    assert run(sweep, out, progress=False) == paths
    assert {p: os.stat(p).st_mtime_ns for p in paths} == before


def test_corrupt_run_file_reported_and_redone_only_on_request(finished, client, tmp_path, capsys):
    sweep, out, paths = finished
    copy = tmp_path / "out"
    shutil.copytree(out / "runs", copy / "runs")
    bad = copy / "runs" / paths[1].name
    bad.write_bytes(b"not an HDF5 file")
    assert len(run(sweep, copy, client=client, progress=False)) == 3
    assert bad.name in capsys.readouterr().err
    state = json.loads((copy / "progress.json").read_text())
    assert state["corrupt"] == 1 and bad.name in state["members"][bad.stem]["error"]
    assert bad.read_bytes() == b"not an HDF5 file"  # untouched without --redo-failed
    assert len(run(sweep, copy, client=client, progress=False, redo_failed=True)) == 4
    _assert_same_run(bad, paths[1])


def _worker_running(client, member):
    for addr, keys in client.processing().items():
        if any(k.startswith(ens_runs.TASK_PREFIX + member.name) for k in keys):
            return addr
    return None


def test_sigkilled_worker_run_resumes_and_equals_serial(client, tmp_path):
    sweep = Sweep.from_dict(
        {
            "scene": {"n": 32, "mu": 10.0},
            "protocol": {"dgamma": 1e-3, "gamma_max": 1.5e-2, "checkpoint_seconds": 0.001},
            "seeds": [3],
        }
    )
    (member,) = sweep.members()
    out = tmp_path / "out"
    result = {}
    t = threading.Thread(target=lambda: result.update(paths=run(sweep, out, client=client, progress=False)))
    t.start()
    path, deadline = ens_runs.run_path(out, member), time.monotonic() + 120
    while time.monotonic() < deadline:
        ck = ens_runs.checkpoint_of(path) if path.exists() else None
        if ck is not None and 3 <= ck["step"] < 10:
            addr = _worker_running(client, member)
            if addr is not None:
                pid = client.run(os.getpid, workers=[addr])[addr]
                os.kill(pid, signal.SIGKILL)
                break
        time.sleep(0.05)
    else:
        pytest.fail("the run never reached a checkpoint to kill it at")
    t.join(timeout=180)
    assert result["paths"] == [path]
    state = json.loads((out / "progress.json").read_text())["members"][member.name]
    assert state["state"] == "done" and state["resumed_from"] >= 3
    _assert_same_run(path, _serial(tmp_path, member))


def test_a_failing_run_is_reported_and_the_others_go_on(client, tmp_path, capsys):
    # k = 100 eigenvalues of a 48-DOF problem: refused by the census at step 0, on the worker
    sweep = Sweep.from_dict(
        {
            "scene": {"n": 16, "mu": 10.0},
            "protocol": {"dgamma": 1e-3, "gamma_max": 2e-3, "spectrum": "shift-invert", "k": [8, 100]},
        }
    )
    good, bad = sweep.members()
    out = tmp_path / "out"
    assert run(sweep, out, client=client, progress=False) == [ens_runs.run_path(out, good)]
    assert bad.name in capsys.readouterr().err
    failures = json.loads((out / "failures.json").read_text())
    assert list(failures) == [bad.name] and "exceeds the number of eigenvalues" in failures[bad.name]
    state = json.loads((out / "progress.json").read_text())
    assert (state["done"], state["failed"]) == (1, 1)
    # a rerun does not retry it (and needs no cluster); --redo-failed would
    assert ens_runs.classify(sweep, out)[bad.name][1] == "failed"
    assert ens_runs.classify(sweep, out, redo_failed=True)[bad.name][1] == "todo"


BAD = [
    ("[scene]\nsize = 16\n", "size"),
    ('[protocol]\ndgamma = "small"\n', "dgamma"),
    ("[scene]\nn = []\n", "n"),
    ("[scene]\nn = [16, 1]\n", "n"),
    ("seeds = {count = 0}\n", "seeds.count"),
    ('[protocol]\nrelax = ["fire", "nope"]\n', "relax"),
]


@pytest.mark.parametrize("text,key", BAD)
def test_bad_sweep_file_names_the_key_before_any_run(tmp_path, text, key, capsys):
    f = tmp_path / "sweep.toml"
    f.write_text(text)
    with pytest.raises(InvalidInput, match=key):
        Sweep.from_toml(f)
    assert main(["ensemble", str(f), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_sweep_members_are_the_product_of_the_lists():
    s = Sweep.from_dict(
        {
            "scene": {"n": [16, 32], "stiffness": "constant"},
            "protocol": {"band": [[-1, 1], [0, 2]]},
            "seeds": {"count": 2, "start": 5},
        }
    )
    ms = s.members()
    assert len(ms) == 8 and len({m.name for m in ms}) == 8
    assert [m.scene.seed for m in ms[:2]] == [5, 6]
    assert {m.protocol.band for m in ms} == {(-1.0, 1.0), (0.0, 2.0)}
    assert all(m.scene.model.tangential_stiffness == "constant" for m in ms)
    assert len({m.group for m in ms}) == 4


def test_progress_shows_the_strain_of_a_running_run(client, tmp_path, monkeypatch):
    """No checkpoint between step 0 and the end (checkpoint_seconds = 60):
    the strain shown while the run goes on comes from the task's reports."""
    monkeypatch.setattr(ens_runs, "POLL_SECONDS", 0.1)
    sweep = Sweep.from_dict(
        {"scene": {"n": 32, "mu": 10.0}, "protocol": {"dgamma": 1e-3, "gamma_max": 2e-2}, "seeds": [5]}
    )
    (member,) = sweep.members()
    out, seen = tmp_path / "out", []
    t = threading.Thread(target=run, args=(sweep, out), kwargs={"client": client, "progress": False})
    t.start()
    while t.is_alive():
        try:
            m = json.loads((out / "progress.json").read_text())["members"][member.name]
        except (OSError, ValueError):
            m = None
        if m and m["state"] == "running" and 0 < m["step"] < 20:
            seen.append((m["step"], m["gamma"]))
        time.sleep(0.05)
    t.join()
    assert seen, "no intermediate step was shown"
    assert all(g == pytest.approx(k * 1e-3) for k, g in seen)


def test_progress_json_counts_steps_and_time_left(tmp_path):
    from granstab.ensemble.progress import SweepProgress

    sweep = Sweep.from_dict({"scene": {"n": 16}, "protocol": {"dgamma": 1e-3, "gamma_max": 1e-2}, "seeds": [0, 1, 2]})
    a, b, c = sweep.members()
    now = [0.0]
    states = {a.name: (a, "done", {"step": 10}), b.name: (b, "todo", None), c.name: (c, "todo", None)}
    paths = {m.name: tmp_path / f"{m.name}.h5" for m in (a, b, c)}
    prog = SweepProgress(tmp_path, states, paths, enabled=False, clock=lambda: now[0])
    now[0] = 5.0
    prog.finished(b.name, {"events": 3, "gamma": 0.01, "resumed_from": None, "seconds": 5.0})
    state = json.loads((tmp_path / "progress.json").read_text())
    counts = {k: state[k] for k in ("done", "queued", "steps_done", "steps_total", "events")}
    assert counts == {"done": 2, "queued": 1, "steps_done": 20, "steps_total": 30, "events": 3}
    # 10 steps in 5 s since the start (the 10 already done not credited): 10 more take 5 s
    assert state["seconds_left"] == pytest.approx(5.0)
    prog.failed(c.name, "ConvergenceError: no")
    state = json.loads((tmp_path / "progress.json").read_text())
    assert state["failed"] == 1 and state["members"][c.name]["error"] == "ConvergenceError: no"


def test_cli_on_a_finished_dir_writes_the_report_without_running(finished, tmp_path, monkeypatch, capsys):
    sweep, out, paths = finished
    copy = tmp_path / "out"
    shutil.copytree(out / "runs", copy / "runs")
    monkeypatch.setattr(ens_cluster, "local_client", lambda *a: pytest.fail("a cluster was started"))
    (tmp_path / "sweep.toml").write_text(SWEEP)
    assert main(["ensemble", str(tmp_path / "sweep.toml"), "--out", str(copy), "--no-progress"]) == 0
    assert (copy / "summary.h5").exists() and (copy / "report.md").exists()
    capsys.readouterr()
    assert main(["ensemble-report", str(copy)]) == 0
    assert "# Ensemble report" in capsys.readouterr().out
    assert main(["ensemble-report", str(tmp_path / "nothing")]) == 2


def _inet_sockets(root) -> dict:
    """pid -> local (host, port, status) of every inet socket of `root` and
    its descendants (one scan of the machine's table: cheaper than one per
    process)."""
    import psutil

    try:
        tree = {root.pid, *(p.pid for p in root.children(recursive=True))}
    except psutil.NoSuchProcess:
        return {}
    out: dict = {pid: set() for pid in tree}
    for c in psutil.net_connections(kind="inet"):
        if c.pid in tree and c.laddr:
            out[c.pid].add((c.laddr.ip, c.laddr.port, c.status))
    return out


def test_default_ensemble_binds_every_socket_to_loopback(tmp_path):
    """`granstab ensemble` as a user runs it: every socket of the command and
    of the processes it starts (scheduler, nannies, workers, dashboard),
    sampled while it runs, is on a loopback address."""
    psutil = pytest.importorskip("psutil")
    import subprocess
    import sys

    (tmp_path / "sweep.toml").write_text(SWEEP_16)
    argv = ["-m", "granstab.cli", "ensemble", str(tmp_path / "sweep.toml"), "--out", str(tmp_path / "o")]
    proc = subprocess.Popen([sys.executable, *argv, "--no-progress", "--no-report"], stderr=subprocess.PIPE, text=True)
    root, seen, busiest = psutil.Process(proc.pid), set(), 0
    while proc.poll() is None:
        snapshot = _inet_sockets(root)
        listening = {pid for pid, socks in snapshot.items() if any(s[2] == psutil.CONN_LISTEN for s in socks)}
        busiest = max(busiest, len(listening))
        seen |= {s for socks in snapshot.values() for s in socks}
        time.sleep(0.2)
    err = proc.stderr.read()
    assert proc.wait() == 0, err
    outside = {s for s in seen if not ens_cluster.is_loopback(s[0])}
    assert not outside, f"sockets off loopback: {sorted(outside)}"
    # the sampling saw the cluster: the command's process and both workers listening, the dashboard among them
    assert busiest >= 3, f"{busiest} listening processes seen"
    (port,) = [int(w.split(":")[-1].split("/")[0]) for w in err.split() if w.startswith("http://127.0.0.1:")]
    assert ("127.0.0.1", port, psutil.CONN_LISTEN) in seen


def test_loopback_dashboard_and_unencrypted_addresses():
    assert all(ens_cluster.is_loopback(h) for h in ("127.0.0.1", "127.3.0.9", "::1", "::ffff:127.0.0.1", "localhost"))
    assert not any(ens_cluster.is_loopback(h) for h in ("0.0.0.0", "::", "10.0.0.1", "head"))
    assert ens_cluster.dashboard_address("0.0.0.0:8787") == "0.0.0.0:8787"
    assert "not encrypted" in ens_cluster.unencrypted_warning("tcp://head:8786")
    assert "not encrypted" in ens_cluster.unencrypted_warning("10.1.2.3:8786")
    for quiet in ("tls://head:8786", "tcp://127.0.0.1:8786", "tcp://[::1]:8786", "localhost:8786"):
        assert ens_cluster.unencrypted_warning(quiet) is None, quiet
    for bad in (":8787", "8787", "host:port", "127.0.0.1:99999"):
        with pytest.raises(InvalidInput, match="--dashboard"):
            ens_cluster.dashboard_address(bad)


def _certificate(d) -> tuple[str, str]:
    """A self-signed certificate and its key (PEM files), the CA of itself."""
    import shutil as sh
    import subprocess

    if sh.which("openssl") is None:
        pytest.skip("no openssl command to make test certificates")
    cert, key = str(d / "cert.pem"), str(d / "key.pem")
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
        + ["-keyout", key, "-out", cert, "-days", "1", "-subj", "/CN=granstab-test"],
        check=True,
        capture_output=True,
    )
    return cert, key


def test_sweep_on_a_tls_scheduler_equals_the_default_run(finished, tmp_path, capsys):
    from distributed import Security

    sweep, out, paths = finished
    cert, key = _certificate(tmp_path)
    roles = {
        f"tls_{r}_{kind}": f for r in ("client", "scheduler", "worker") for kind, f in (("cert", cert), ("key", key))
    }
    c = ens_cluster.local_client(2, security=Security(require_encryption=True, tls_ca_file=cert, **roles))
    try:
        address = c.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        (tmp_path / "sweep.toml").write_text(SWEEP_16)
        argv = [
            "ensemble",
            str(tmp_path / "sweep.toml"),
            "--out",
            str(tmp_path / "tls"),
            "--no-progress",
            "--no-report",
        ]
        tls = ["--scheduler", address, "--tls-ca-file", cert, "--tls-cert", cert, "--tls-key", key]
        assert main([*argv, *tls]) == 0
        done = sorted((tmp_path / "tls" / "runs").glob("*.h5"))
        assert len(done) == 2
        for p in done:
            _assert_same_run(p, out / "runs" / p.name)
        # without certificates the address is refused before connecting
        assert main([*argv, "--scheduler", address]) == 2
        assert "--tls-ca-file" in capsys.readouterr().err
        # certificates from dask's config, as a cluster's users set them once
        import dask

        with dask.config.set(dict(zip(ens_cluster.TLS_CONFIG, (cert, cert, key)))):
            client = ens_cluster.connect(address)
            assert client.submit(sum, [1, 2]).result() == 3
            client.close()
    finally:
        local = c.cluster
        c.close()
        local.close()


def test_cluster_options_refused_by_name(tmp_path, capsys):
    (tmp_path / "sweep.toml").write_text(SWEEP)
    argv = ["ensemble", str(tmp_path / "sweep.toml"), "--out", str(tmp_path / "o"), "--no-progress"]
    for extra, name in (
        (["--scheduler", "tcp://127.0.0.1:1", "--dashboard", "127.0.0.1:0"], "--dashboard"),
        (["--tls-cert", "c.pem"], "--tls-cert"),
        (["--scheduler", "tcp://127.0.0.1:1", "--tls-ca-file", "c.pem"], "tls://"),
        (["--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", "no.pem", "--tls-cert", "no.pem"], "no such file"),
        (["--dashboard", ":8787"], "--dashboard"),
    ):
        assert main([*argv, *extra]) == 2
        assert name in capsys.readouterr().err
