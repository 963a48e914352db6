"""Resuming an AQS run: killed (SIGKILL) in the middle of writing a
checkpoint, then resumed with another thread count and its events
bracketed in worker processes, it ends in the same
final state (positions, angles, contact histories) and the same records as
the run that was never interrupted. Broken run files are refused by name."""

import shutil
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

import granstab as gs
from granstab import digests
from granstab.aqs import AQSRun, Protocol, Scene
from granstab.schema import TIMING_COLUMNS
from granstab.storage import RunFile

TIMINGS = set(TIMING_COLUMNS)
SCENE = ["--n", "24", "--phi", "0.86", "--mu", "10", "--seed", "2"]
PROTO = ["--dgamma", "2e-4", "--gamma-max", "8e-3", "--no-progress"]
N_STEPS = 40

# Runs the command line with hooks that SIGKILL the process in the middle of
# its `at`-th commit: "state" after the first dataset of a state is written
# into the new copy (in memory), "write" when half of that copy is written
# to the temporary file on disk.
DRIVER = r"""
import os, signal, sys
import granstab.storage as st
from granstab.cli import main

mode, at = sys.argv[1], int(sys.argv[2])
commits = [0]
real_commit, real_write_state, real_write = st.RunFile.commit, st.write_state, st._write_bytes

def commit(self, *args, **kw):
    commits[0] += 1
    return real_commit(self, *args, **kw)

def write_state(group, state, **attrs):
    if mode == "state" and commits[0] == at:
        group.create_dataset("positions", data=state.positions)
        group.file.flush()
        os.kill(os.getpid(), signal.SIGKILL)
    return real_write_state(group, state, **attrs)

def write_bytes(path, data):
    if mode == "write" and commits[0] == at:
        with open(path, "wb") as fh:
            fh.write(data[: len(data) // 2])
            fh.flush()
            os.fsync(fh.fileno())
        os.kill(os.getpid(), signal.SIGKILL)
    return real_write(path, data)

st.RunFile.commit, st.write_state, st._write_bytes = commit, write_state, write_bytes
sys.exit(main(sys.argv[3:]))
"""


def aqs_cli(out, extra=(), driver=None):
    head = [sys.executable, "-c", DRIVER, *driver] if driver else [sys.executable, "-m", "granstab.cli"]
    cmd = [*head, "aqs", "--out", str(out), *SCENE, *PROTO, *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("resume") / "reference.h5"
    r = aqs_cli(out)
    assert r.returncode == 0, r.stderr
    return out


def final_state(path):
    ck, state = RunFile(path).checkpoint_state()
    assert ck["finished"] and ck["step"] == N_STEPS
    return state


def test_killed_while_writing_checkpoints_resumes_to_the_same_final_state(uninterrupted, tmp_path):
    out = tmp_path / "killed.h5"
    every_step = ["--checkpoint-seconds", "1e-9"]
    steps_seen = []
    for mode, at in (("state", 6), ("write", 5), ("state", 4)):
        r = aqs_cli(out, every_step, driver=(mode, str(at)))
        assert r.returncode == -signal.SIGKILL, (mode, r.returncode, r.stderr)
        # killed while writing the temporary file: it is half written; while
        # building the new copy in memory: nothing reached the disk
        assert (tmp_path / "killed.h5.tmp").exists() == (mode == "write")
        ck = RunFile(out).read().checkpoint  # the published file is whole
        assert not ck["finished"]
        steps_seen.append(int(ck["step"]))
    assert steps_seen[0] < steps_seen[1] < steps_seen[2] < N_STEPS, steps_seen
    # resumed on another thread count, its events bracketed in two worker processes
    r = aqs_cli(out, [*every_step, "--threads", "2", "--bracket-workers", "2"])
    assert r.returncode == 0, r.stderr
    want, got = final_state(uninterrupted), final_state(out)
    assert got == want  # positions, angles, velocities, contacts (i, j, tau), box, gamma: bit for bit
    assert np.any(got.contacts[2] != 0)
    a, b = RunFile(uninterrupted).read(), RunFile(out).read()
    for group in ("records", "pairs", "events", "probes"):
        assert set(a[group]) == set(b[group]), group
        for col in set(a[group]) - TIMINGS:
            x, y = a[group][col], b[group][col]
            assert np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"), f"{group}/{col}"
    assert a.events["kind"].size >= 1  # the run brackets events, so the probes are compared too
    assert np.any(b.events["step"] > steps_seen[2])  # and some of them were bracketed by the worker processes


def test_resume_from_a_broken_file_is_refused_by_name(uninterrupted, tmp_path, refused_quickly):
    scene = Scene(n=24, phi=0.86, seed=2, model=gs.Model(mu=10.0))
    proto = Protocol(dgamma=2e-4, gamma_max=8e-3)
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(uninterrupted.read_bytes()[:4096])
    refused_quickly(AQSRun(truncated, scene, proto, progress=False).run, "truncated.h5", "truncated")
    missing = tmp_path / "missing.h5"
    shutil.copyfile(uninterrupted, missing)
    with h5py.File(missing, "a") as f:
        f["checkpoint"].attrs["finished"] = False
        f["checkpoint"].attrs["state"] = "checkpoint_00000077"
    refused_quickly(AQSRun(missing, scene, proto, progress=False).run, "missing.h5", "group checkpoint is corrupt")
    with h5py.File(missing, "a") as f:
        digests.sign(f)  # the same fault in a file whose digests agree: the checkpoint's own check
    refused_quickly(AQSRun(missing, scene, proto, progress=False).run, "missing.h5", "checkpoint_00000077")


def test_a_file_prepared_by_an_older_default_resumes(uninterrupted, tmp_path):
    """A run file written before the scene recorded its preparation (read as
    the uniform start of that time) goes on from its checkpoint under
    today's default preparation; what the run computes must still match."""
    scene = Scene(n=24, phi=0.86, seed=2, model=gs.Model(mu=10.0))
    proto = Protocol(dgamma=2e-4, gamma_max=8e-3)
    older = tmp_path / "older.h5"
    shutil.copyfile(uninterrupted, older)
    with h5py.File(older, "a") as f:
        for key in ("prepare_start", "prepare_finish"):
            del f["scene"].attrs[key]
        digests.sign(f)
    assert RunFile(older).read().scene["prepare_start"] == "uniform"
    data = AQSRun(older, scene, proto, progress=False).run()
    assert data.checkpoint["finished"] and data.checkpoint["step"] == N_STEPS
    other = Scene(n=24, phi=0.87, seed=2, model=gs.Model(mu=10.0))
    with pytest.raises(gs.InvalidInput, match="phi"):
        AQSRun(older, other, proto, progress=False).run()
