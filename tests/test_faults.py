"""Nothing lost, nothing silently wrong: one writer per run file, every
changed bit or value of a run file refused by name on inspect and resume,
bad relaxation parameters refused, failed writes that leave the old file
and nothing else, and protocols that end where they say."""

import dataclasses
import errno
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

import granstab as gs
from granstab import digests
from granstab.aqs import AQSRun, Protocol, Scene
from granstab.cli import main
from granstab.runlock import exclusive_writer, lock_path
from granstab.storage import RunFile

SCENE = Scene(n=24, phi=0.86, seed=2, model=gs.Model(mu=10.0))
PROTO = Protocol(dgamma=2e-4, gamma_max=2e-3)
CLI_RUN = ["--n", "24", "--phi", "0.86", "--mu", "10", "--seed", "2", "--dgamma", "2e-4", "--no-progress"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "finished.h5"
    AQSRun(path, SCENE, PROTO, progress=False).run()
    return path


@pytest.fixture(scope="module")
def checkpointed(finished, tmp_path_factory):
    """A run file with a checkpoint half-way: the finished run's file as a
    run twice as long, killed half-way, leaves it."""
    path = tmp_path_factory.mktemp("faults") / "checkpointed.h5"
    path.write_bytes(finished.read_bytes())
    with h5py.File(path, "a") as f:
        f["protocol"].attrs["gamma_max"] = 2 * PROTO.gamma_max
        f["checkpoint"].attrs["finished"] = False
        digests.sign(f)
    return path


def one_error_line(err: str) -> bool:
    """stderr ends in exactly one line of granstab's error, with no traceback."""
    lines = err.strip().splitlines()
    return "Traceback" not in err and err.count("granstab: error") == 1 and lines[-1].startswith("granstab: error:")


# ------------------------------------------------------------ item 1: one writer
def test_a_second_writer_is_refused_naming_the_file_and_the_holder(tmp_path, refused_quickly):
    path = tmp_path / "run.h5"
    with exclusive_writer(str(path)):
        err = refused_quickly(AQSRun(path, SCENE, PROTO, progress=False).run, "run.h5", f"pid {os.getpid()}")
        assert "another process" in str(err)
    assert not os.path.exists(lock_path(str(path)))  # released and removed
    assert not path.exists()  # refused before any work


CONCURRENT = r"""
import sys
from granstab.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_concurrent_writers_never_corrupt_a_file(tmp_path):
    """20 tries of two `granstab aqs` on one file at once: one runs, the
    other is refused (exit 2) or finds the run finished; every file is
    complete, passes its checks and holds each step once."""
    for k in range(20):
        out = tmp_path / f"run{k}.h5"
        argv = [sys.executable, "-c", CONCURRENT, "aqs", "--out", str(out), *CLI_RUN, "--gamma-max", "4e-4"]
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
        procs = [
            subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env) for _ in "ab"
        ]
        results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
        codes = sorted(code for code, _ in results)
        assert codes in ([0, 0], [0, 2]), results
        for code, err in results:
            if code == 2:
                assert "another process" in err and str(out) in err and one_error_line(err), err
        d = RunFile(out).read()
        assert np.array_equal(d.records["step"], np.arange(3)) and d.checkpoint["finished"]
        assert not os.path.exists(f"{out}.tmp") and not os.path.exists(lock_path(str(out)))


# --------------------------------------------------- item 2: checked data
def objects(path):
    """(name, is_dataset, attribute or None) for every dataset and every attribute of the file."""
    found = []
    with h5py.File(path, "r") as f:
        for name, obj in [("/", f)] + _members(f):
            if isinstance(obj, h5py.Dataset):
                found.append((name, True, None))
            found += [(name, False, a) for a in obj.attrs]
    return found


def _members(f):
    out = []
    f.visititems(lambda name, obj: out.append((name, obj)))
    return out


def spoil(path, name, is_dataset, attr):
    """Flip one bit of a dataset's first element, or set a wrong attribute value."""
    with h5py.File(path, "a") as f:
        obj = f[name]
        if is_dataset:
            data = obj[()]
            raw = np.array(data).reshape(-1).view(np.uint8).copy() if np.ndim(data) else None
            if raw is None or raw.size == 0:
                obj.attrs["spoiled"] = 1  # an empty dataset: spoil its attributes instead
                return
            raw[0] ^= 1
            obj[...] = raw.view(np.asarray(data).dtype).reshape(np.shape(data))
        else:
            value = obj.attrs[attr]
            if isinstance(value, (str, bytes)):
                obj.attrs[attr] = (value.decode() if isinstance(value, bytes) else value) + "x"
            elif np.ndim(value):
                obj.attrs[attr] = np.append(np.asarray(value, float)[::-1], 1.0)
            else:
                obj.attrs[attr] = np.asarray(value).astype(float) + 1.5


@pytest.mark.parametrize("which", ["finished", "checkpointed"])
def test_every_spoiled_dataset_and_attribute_is_refused_by_name(which, request, tmp_path, capsys):
    source = request.getfixturevalue(which)
    targets = objects(source)
    assert len(targets) > 100
    for k, (name, is_dataset, attr) in enumerate(targets):
        bad = tmp_path / f"bad{k}.h5"
        bad.write_bytes(source.read_bytes())
        spoil(bad, name, is_dataset, attr)
        assert main(["inspect", str(bad)]) == 2, (name, attr)
        err = capsys.readouterr().err
        where = name.strip("/") or "/"
        assert str(bad) in err and where in err and one_error_line(err), (name, attr, err)
        with pytest.raises(gs.InvalidInput, match=where.replace("/", ".")):
            AQSRun(bad, SCENE, PROTO, progress=False).run()
        bad.unlink()


@pytest.mark.parametrize(
    "attr, value, words",
    [
        ("step", -5, "step = -5"),
        ("step", 10**6, "step = 1000000"),
        ("events", 3, "events = 3"),
        ("births", 7, "births = 7"),
        ("finished", True, "finished at step"),
    ],
)
def test_checkpoint_attributes_are_checked_against_the_records(checkpointed, tmp_path, attr, value, words):
    """A checkpoint written wrongly by a writer whose digests agree."""
    bad = tmp_path / "bad.h5"
    bad.write_bytes(checkpointed.read_bytes())
    with h5py.File(bad, "a") as f:
        f["checkpoint"].attrs[attr] = value
        digests.sign(f)
    proto = Protocol(dgamma=2e-4, gamma_max=2 * PROTO.gamma_max)
    with pytest.raises(gs.InvalidInput, match=words):
        AQSRun(bad, SCENE, proto, progress=False).run()
    assert main(["inspect", str(bad)]) == 2


def test_a_state_out_of_equilibrium_is_not_resumed(checkpointed, tmp_path, capsys):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(checkpointed.read_bytes())
    with h5py.File(bad, "a") as f:
        name = f["checkpoint"].attrs["state"]
        x = f[f"states/{name}/positions"]
        x[0, 0] = np.nextafter(np.nextafter(x[0, 0], 1.0), 1.0) + 1e-9
        digests.sign(f)
    with pytest.raises(gs.InvalidInput, match="not in equilibrium"):
        AQSRun(bad, SCENE, Protocol(dgamma=2e-4, gamma_max=2 * PROTO.gamma_max), progress=False).run()
    assert main(["inspect", str(bad)]) == 2


def test_inspect_reports_the_checks(finished, capsys):
    assert main(["inspect", str(finished)]) == 0
    out = capsys.readouterr().out
    assert "digests verified" in out and "consistent with 11 records" in out and "in equilibrium" in out


# --------------------------------------------------- item 3: FIRE parameters
@pytest.mark.parametrize("name", ["alpha0", "f_alpha", "f_inc", "f_dec", "max_step", "dt_max_factor"])
def test_non_finite_fire_parameters_are_refused(name, refused_quickly):
    p = gs.random_packing(16, phi=0.88, seed=1)
    refused_quickly(lambda: p.relax("fire", **{name: float("nan")}), name, "finite")
    refused_quickly(lambda: p.relax("fire", n_delay=-3), "n_delay")
    refused_quickly(lambda: p.relax("newton", regularization=float("nan")), "regularization")


# ----------------------------------------------- items 7 and 11: clean failures
def test_disk_full_leaves_the_old_file_and_no_temporary(finished, tmp_path, monkeypatch, capsys):
    """ENOSPC injected where the new copy is written to disk (the tmpfs test
    below does it for real where a file system can be mounted)."""
    import granstab.storage as st

    path = tmp_path / "run.h5"
    path.write_bytes(finished.read_bytes())
    before = path.read_bytes()
    real_write = st._write_bytes

    def full(target, data):
        real_write(target, data[: len(data) // 3])  # part of it reaches the disk, then it is full
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(st, "_write_bytes", full)
    with pytest.raises(gs.StorageError, match="No space left on device.*previous file is unchanged"):
        RunFile(path).commit({"records": {"gamma": [1.0]}}, {})
    assert path.read_bytes() == before and not (tmp_path / "run.h5.tmp").exists()
    argv = ["aqs", "--out", str(tmp_path / "new.h5"), *CLI_RUN, "--gamma-max", "1e-3"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert one_error_line(err) and "new.h5" in err and "No space left" in err
    assert sorted(os.listdir(tmp_path)) == ["run.h5"]


@pytest.mark.parametrize(
    "out, words",
    [("", "empty file name"), ("missing/dir/run.h5", "does not exist"), (".", "is a directory")],
)
def test_unusable_output_paths_are_named_with_their_cause(tmp_path, monkeypatch, capsys, out, words):
    monkeypatch.chdir(tmp_path)
    assert main(["aqs", "--out", out, *CLI_RUN, "--gamma-max", "1e-3"]) == 2
    err = capsys.readouterr().err
    assert words in err and one_error_line(err), err
    assert os.listdir(tmp_path) == []


def test_a_read_only_directory_is_named(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):  # root ignores the mode bits: a read-only bind mount would be needed
            pytest.skip("running as root: permissions are not enforced")
        assert main(["aqs", "--out", str(ro / "run.h5"), *CLI_RUN, "--gamma-max", "1e-3"]) == 2
        assert "permission denied" in capsys.readouterr().err
    finally:
        ro.chmod(0o755)


def test_a_seed_beyond_int64_is_refused(refused_quickly):
    refused_quickly(lambda: Scene(seed=10**23), "seed", "<=")


# ------------------------------------------------- items 9 and 10: the protocol
def test_the_step_count_is_exact_or_refused(refused_quickly):
    refused_quickly(lambda: Protocol(dgamma=1.0, gamma_max=2e-3), "dgamma", "larger than gamma_max")
    refused_quickly(lambda: Protocol(dgamma=1e-3, gamma_max=1.5e-3), "gamma_max", "whole number")
    refused_quickly(lambda: Protocol(dgamma=3e-4, gamma_max=1e-3), "gamma_max", "whole number")
    assert Protocol(dgamma=1e-3, gamma_max=1e-2).steps == 10
    assert Protocol(dgamma=2e-4, gamma_max=1.6e-2).steps == 80  # decimal strains: 80.00000000000001


def test_the_last_step_lands_on_gamma_max(finished):
    gamma = RunFile(finished).read().records["gamma"]
    assert gamma.size == PROTO.steps + 1 and abs(gamma[-1] - PROTO.gamma_max) <= 16 * np.finfo(float).eps


def test_bracketing_precision_is_checked_only_when_bracketing(refused_quickly):
    assert Protocol(dgamma=1e-12, gamma_max=1e-11, bracket=False).steps == 10
    refused_quickly(lambda: Protocol(dgamma=1e-12, gamma_max=1e-11), "bracket_precision")


# ------------------------------------------------------ item 8: the rounding floor
def test_a_tolerance_below_the_rounding_floor_is_refused_up_front(tmp_path, capsys, refused_quickly):
    p = gs.random_packing(16, phi=0.88, seed=1)
    floor = p.force_rounding_floor()
    assert 0 < floor < 5e-14  # the paper's tolerance is reachable
    refused_quickly(lambda: p.relax("fire", tol=floor / 2), "tol", "rounding floor", f"{floor:.2e}")
    out = tmp_path / "run.h5"
    assert main(["aqs", "--out", str(out), *CLI_RUN, "--gamma-max", "4e-4", "--tol", "1e-18"]) == 2
    err = capsys.readouterr().err
    assert one_error_line(err) and "rounding floor" in err
    assert sorted(os.listdir(tmp_path)) == []


# ------------------------------------------- item 12: a command line that starts fast
HEAVY = ("scipy", "matplotlib", "dask", "h5py", "granstab.spectrum", "granstab.bracketing")
STARTUP = r"""
import resource, sys
from granstab.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
heavy = sorted({m.split(".")[0] if not m.startswith("granstab") else m for m in sys.modules} & set(HEAVY))
use = resource.getrusage(resource.RUSAGE_SELF)
print("RESULT", code, use.ru_utime + use.ru_stime, ",".join(heavy), file=sys.stderr)
"""


@pytest.mark.parametrize(
    "argv, code",
    [(["--help"], 0), (["aqs", "--help"], 0), (["aqs", "--out", "x.h5", "--n", "-3"], 2), (["nope"], 2)],
)
def test_help_and_argument_errors_import_no_heavy_module(tmp_path, argv, code):
    script = f"HEAVY = {HEAVY!r}\n" + STARTUP
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    res = subprocess.run([sys.executable, "-c", script, *argv], capture_output=True, text=True, cwd=tmp_path, env=env)
    line = [x for x in res.stderr.splitlines() if x.startswith("RESULT")][-1].split(" ")
    got, cpu, heavy = int(line[1]), float(line[2]), line[3] if len(line) > 3 else ""
    assert got == code and heavy == "", (argv, got, heavy)
    assert cpu < 0.3, f"{argv}: {cpu:.2f} CPU seconds to start"  # 0.19 s measured (numpy and the core)
    assert "Traceback" not in res.stderr and os.listdir(tmp_path) == []


# --------------------------------------------------------- item 6: sizes bounded
def test_sizes_are_bounded_before_allocation(tmp_path, refused_quickly, capsys):
    from granstab import dynamics

    big = Scene(n=10**9, phi=0.86, seed=2, model=gs.Model(mu=10.0))
    refused_quickly(AQSRun(tmp_path / "big.h5", big, PROTO, progress=False).run, "n = 1000000000", "TiB", "available")
    small_limit = AQSRun(tmp_path / "lim.h5", Scene(n=2000), PROTO, progress=False, memory_limit=10**6)
    refused_quickly(small_limit.run, "n = 2000", "2.15 GiB", "977 KiB (memory_limit)")
    assert os.listdir(tmp_path) == []
    p = gs.random_packing(16, phi=0.88, seed=1)
    refused_quickly(lambda: dynamics.follow(p, 1e9), "time = 1e+09", "GiB")
    refused_quickly(lambda: dynamics.follow(p, 1e308), "time = 1e+308")
    refused_quickly(lambda: Protocol(bracket_workers=100000), "bracket_workers", "<=")
    assert main(["run", "--n", "1000000000"]) == 2
    assert "--memory-limit" in capsys.readouterr().err


# --------------------------------------------------------- item 12: doubtful inputs
def test_doubtful_inputs_are_refused_or_warned(tmp_path, refused_quickly):
    from granstab import dynamics

    refused_quickly(lambda: gs.Packing(np.array([[True, False], [False, True]]), [0.1, 0.1], 3.0), "positions", "bool")
    p = gs.random_packing(16, phi=0.88, seed=1)
    w = np.ones(3 * p.n) * (1 + 1j)
    refused_quickly(lambda: dynamics.kick(p, w, 1e-8), "direction", "real numbers")
    loose = Scene(n=3, phi=0.2, seed=1, model=gs.Model(mu=0.5))
    with pytest.warns(UserWarning, match="not jammed"):
        AQSRun(
            tmp_path / "loose.h5", loose, Protocol(dgamma=1e-3, gamma_max=2e-3, spectrum="none"), progress=False
        ).run()


# ------------------------------------------------------------- the CLI fuzz list
FUZZ = [
    ["aqs", "--out", "{tmp}/a.h5", "--n", "0"],
    ["aqs", "--out", "{tmp}/a.h5", "--n", "1e9"],
    ["aqs", "--out", "{tmp}/a.h5", "--phi", "nan"],
    ["aqs", "--out", "{tmp}/a.h5", "--phi", "1.5"],
    ["aqs", "--out", "{tmp}/a.h5", "--mu", "-1"],
    ["aqs", "--out", "{tmp}/a.h5", "--seed", "1e23"],
    ["aqs", "--out", "{tmp}/a.h5", "--seed", "100000000000000000000000"],
    ["aqs", "--out", "{tmp}/a.h5", "--dgamma", "1", "--gamma-max", "2e-3"],
    ["aqs", "--out", "{tmp}/a.h5", "--dgamma", "1e-3", "--gamma-max", "1.5e-3"],
    ["aqs", "--out", "{tmp}/a.h5", "--dgamma", "0"],
    ["aqs", "--out", "{tmp}/a.h5", "--tol", "inf"],
    ["aqs", "--out", "{tmp}/a.h5", "--n", "8", "--tol", "1e-18", "--gamma-max", "2e-4", "--dgamma", "1e-4"],
    ["aqs", "--out", "{tmp}/a.h5", "--bracket-workers", "100000"],
    ["aqs", "--out", "{tmp}/a.h5", "--bracket-workers", "many"],
    ["aqs", "--out", "{tmp}/a.h5", "--bracket-workers", "0"],
    ["aqs", "--out", "{tmp}/a.h5", "--band", "1", "0", "--spectrum", "slicing"],
    ["aqs", "--out", "{tmp}/a.h5", "--k", "1", "--spectrum", "shift-invert"],
    ["aqs", "--out", "{tmp}/a.h5", "--checkpoint-seconds", "-1"],
    ["aqs", "--out", ""],
    ["aqs", "--out", "{tmp}/missing/a.h5"],
    ["aqs", "--out", "{tmp}"],
    ["aqs", "--out", "{tmp}/a.h5", "--n", "100000"],
    ["aqs", "--out", "{tmp}/a.h5", "--n", "100000000", "--spectrum", "none"],
    ["run", "--n", "1000000000"],
    ["run", "--steps", "-1"],
    ["inspect", "{tmp}/absent.h5"],
    ["inspect", "{tmp}/text.h5"],
    ["inspect", "{tmp}"],
    ["nope"],
    [],
]


@pytest.mark.parametrize("argv", FUZZ, ids=[" ".join(a) or "(none)" for a in FUZZ])
def test_no_traceback_reaches_the_user(argv, tmp_path, capsys):
    (tmp_path / "text.h5").write_text("not hdf5")
    before = sorted(os.listdir(tmp_path))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith(("granstab: error:", "granstab")), err
    assert sorted(os.listdir(tmp_path)) == before, argv


def test_sweeps_and_local_workers_are_bounded(tmp_path, refused_quickly, capsys):
    from granstab.ensemble.sweep import Sweep

    toml = tmp_path / "sweep.toml"
    toml.write_text("seeds = {count = 1000000000}\n[scene]\nn = 16\n")
    refused_quickly(lambda: Sweep.from_toml(toml).members(), "seeds.count = 1000000000", "TiB")
    toml.write_text("seeds = {count = 2}\n[scene]\nn = 16\n")
    assert main(["ensemble", str(toml), "--out", str(tmp_path / "out"), "--workers", "100000"]) == 2
    assert "--workers: must be <=" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_scale_crowded_steps_and_nonlinear_kicks_are_warned(tmp_path):
    from granstab import dynamics

    p = gs.random_packing(32, phi=0.88, seed=1, model=gs.Model(mu=10.0))
    tiny = gs.Packing(p.wrapped_positions() * 1e-8, p.radii * 1e-8, p.box_side * 1e-8, model=p.model)
    with pytest.warns(UserWarning, match="not small against this packing's contact forces"):
        tiny.relax("fire")
    q = p.copy()
    dynamics.kick(q, np.random.default_rng(0).normal(size=3 * q.n), 1.0)
    with pytest.warns(UserWarning, match="left the linear regime"):
        dynamics.follow(q, 20.0)
    with pytest.warns(UserWarning, match="within one step of dgamma"):
        coarse = Protocol(dgamma=5e-2, gamma_max=5e-2, bracket=False)
        crowded = dataclasses.replace(SCENE, seed=4)  # 14 events in its one step (seed 2: 0)
        AQSRun(tmp_path / "coarse.h5", crowded, coarse, progress=False).run()


@pytest.fixture
def tiny_disk(tmp_path):
    """A 200 KB file system (tmpfs; needs root, else the test is skipped)."""
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.decode().strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


def test_a_full_disk_stops_the_run_cleanly_and_it_resumes_elsewhere(tiny_disk, tmp_path):
    """The run fills the disk at a commit: one line naming the file and the
    cause, exit 1, the last complete file and nothing else on the disk; that
    file, moved to a disk with room, resumes to the run never interrupted."""
    argv = ["aqs", *CLI_RUN, "--gamma-max", "4e-3", "--checkpoint-seconds", "1e-9"]
    cmd = [sys.executable, "-m", "granstab.cli"]
    full = subprocess.run([*cmd, *argv, "--out", str(tiny_disk / "run.h5")], capture_output=True, text=True)
    assert full.returncode == 1, full.stderr
    assert one_error_line(full.stderr) and "run.h5: cannot write (No space left on device)" in full.stderr
    assert os.listdir(tiny_disk) == ["run.h5"]
    kept = RunFile(tiny_disk / "run.h5").read()
    assert 0 < kept.checkpoint["step"] < 20 and not kept.checkpoint["finished"]
    moved = tmp_path / "moved.h5"
    moved.write_bytes((tiny_disk / "run.h5").read_bytes())
    assert subprocess.run([*cmd, *argv, "--out", str(moved)], capture_output=True).returncode == 0
    whole = tmp_path / "whole.h5"
    assert subprocess.run([*cmd, *argv, "--out", str(whole)], capture_output=True).returncode == 0
    a, b = RunFile(moved).read(), RunFile(whole).read()
    for column in ("gamma", "sigma_xy", "pressure", "residual", "n_pairs"):
        assert np.array_equal(a.records[column], b.records[column]), column
    assert RunFile(moved).state(a.checkpoint["state"]) == RunFile(whole).state(b.checkpoint["state"])


def test_wrong_causes_are_named(tmp_path, refused_quickly, capsys):
    refused_quickly(lambda: gs.random_packing(8, model="hertz"), "model", "granstab.Model")
    text = tmp_path / "report.json"
    text.write_text("not json")
    assert main(["tradeoffs", "--table", str(text)]) == 2
    err = capsys.readouterr().err
    assert one_error_line(err) and "report.json: not a tradeoffs report.json" in err


def test_inspect_finds_any_stored_state_out_of_equilibrium(finished, tmp_path, capsys):
    """Not only the checkpoint's: the initial state (and every event's)."""
    bad = tmp_path / "bad.h5"
    bad.write_bytes(finished.read_bytes())
    name = "initial"
    with h5py.File(bad, "a") as f:
        f[f"states/{name}/positions"][0, 0] += 1e-6
        digests.sign(f)
    assert main(["inspect", str(bad)]) == 2
    assert f"state {name} is not in equilibrium" in capsys.readouterr().err
