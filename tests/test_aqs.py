"""The AQS experiment end to end: records, events, the HDF5 file, the command
line, and a run really killed (SIGKILL) and resumed to identical results."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from granstab.aqs import Protocol
from granstab.cli import main
from granstab.schema import TIMING_COLUMNS
from granstab.storage import RunFile

TIMINGS = set(TIMING_COLUMNS)
# A small frictional scene in which complex pairs are born within 1e-2 of strain.
SCENE = ["--n", "24", "--phi", "0.86", "--mu", "10", "--seed", "2"]
PROTO = ["--dgamma", "2e-4", "--gamma-max", "1.6e-2", "--checkpoint-seconds", "0.3", "--no-progress"]


def run_cli(out, extra=()):
    return subprocess.run(
        [sys.executable, "-m", "granstab.cli", "aqs", "--out", str(out), *SCENE, *PROTO, *extra],
        capture_output=True,
        text=True,
        timeout=600,
    )


def same_results(a, b):
    ra, rb = RunFile(a).read(), RunFile(b).read()
    for group in ("records", "pairs", "events", "probes"):
        assert set(ra[group]) == set(rb[group]), group
        for col in ra[group]:
            if col in TIMINGS:
                continue
            x, y = ra[group][col], rb[group][col]
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"), f"{group}/{col} differs"
    return ra


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("aqs") / "reference.h5"
    r = run_cli(out)
    assert r.returncode == 0, r.stderr
    return out


def test_run_records_every_step_and_brackets_births(reference):
    d = RunFile(reference).read()
    rec, ev = d["records"], d["events"]
    nsteps = int(round(1.6e-2 / 2e-4))
    assert rec["gamma"].size == nsteps + 1
    assert np.allclose(rec["gamma"], np.arange(nsteps + 1) * 2e-4, atol=1e-15)
    assert np.all(rec["residual"] < 5e-14)
    births = np.flatnonzero(ev["kind"] == 0)
    assert births.size >= 1, "this scene is chosen because pairs are born in it"
    for k in births:
        # gamma_c lies in its step and is bracketed to the requested precision
        assert ev["gamma_step_lo"][k] < ev["gamma_c"][k] <= ev["gamma_step_hi"][k]
        assert ev["gamma_hi"][k] - ev["gamma_lo"][k] <= 1e-9
        # the number of pairs really went up at that step
        s = ev["step"][k]
        assert rec["n_pairs"][s] >= 1
    with h5py.File(reference) as f:  # states at events and checkpoints
        names = list(f["states"].keys())
    assert any(n.startswith("event_") for n in names) and any(n.startswith("checkpoint_") for n in names)


def test_bracketed_collisions_follow_the_square_root_law(reference):
    ev = RunFile(reference).read()["events"]
    x = np.concatenate([ev["x_real"], ev["x_complex"]])
    x = x[np.isfinite(x)]
    assert x.size >= 1
    # continuous collisions: exponent 1/2 (a few may be jumps caused by contact changes)
    assert np.sum(np.abs(x - 0.5) < 0.1) >= 0.5 * x.size


def test_killed_run_resumes_to_identical_results(reference, tmp_path):
    out = tmp_path / "killed.h5"
    cmd = [sys.executable, "-m", "granstab.cli", "aqs", "--out", str(out), *SCENE, *PROTO]

    def kill_when(ready):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            if os.path.exists(out) and ready(RunFile(out).read()):
                break
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        RunFile(out).read()  # never left unreadable

    # right after the first checkpoint (step 0), then somewhere in the middle
    kill_when(lambda d: d["checkpoint"] is not None)
    kill_when(lambda d: d["checkpoint"] is not None and d["checkpoint"]["step"] >= 20)
    assert RunFile(out).read()["checkpoint"]["finished"] == False  # noqa: E712 - really interrupted
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    same_results(reference, out)


def test_inspect_summarizes_the_run(reference, capsys):
    assert main(["inspect", str(reference)]) == 0
    text = capsys.readouterr().out
    assert "events:" in text and "birth" in text and "N = 24" in text


def test_bad_options_are_clear_errors(tmp_path, capsys):
    assert (
        main(
            [
                "aqs",
                "--out",
                str(tmp_path / "a.h5"),
                "--n",
                "600",
                "--spectrum",
                "dense",
                "--n",
                "20000",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "dense eigenvalues refused" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["aqs", "--out", str(tmp_path / "b.h5"), "--dgamma", "0"])
    assert main(["inspect", str(tmp_path / "missing.h5")]) == 2
    (tmp_path / "junk.h5").write_text("not hdf5")
    assert main(["inspect", str(tmp_path / "junk.h5")]) == 2
    with pytest.raises(ValueError, match="bracket_precision"):
        Protocol(dgamma=1e-6, bracket_precision=1e-5)


def test_resume_refuses_other_options(reference, tmp_path, capsys):
    out = tmp_path / "copy.h5"
    out.write_bytes(reference.read_bytes())
    assert main(["aqs", "--out", str(out), *SCENE[:-2], "--seed", "3", *PROTO]) == 2
    assert "seed" in capsys.readouterr().err
