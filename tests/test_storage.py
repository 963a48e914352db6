"""Run files and states: a PackingState round-trips bit for bit, commits are
atomic replacements, the schema is versioned, and broken files are refused
with the file and the fault named."""

import dataclasses
import inspect
import shutil

import h5py
import numpy as np
import pytest

import granstab as gs
from granstab import prepare
from granstab.schema import UNRECORDED_PREPARATION
from granstab.state import PackingState
from granstab.storage import SCHEMA_VERSION, RunFile, open_file, read_attrs, read_state, write_state


def new_run(path, p):
    f = RunFile(path)
    f.create({"n": p.n, **p.model.to_attrs()}, {"dgamma": 1e-4}, p.radii, p.masses, "test")
    return f


def test_state_round_trip_rebuilds_the_same_packing(sheared64, tmp_path):
    f = new_run(tmp_path / "run.h5", sheared64)
    f.commit({}, {"s": (sheared64.state, {"step": 3})})
    back = gs.Packing.from_state(f.state("s"), sheared64.model)
    assert f.state("s") == sheared64.state == back.state
    for name in ("positions", "angles", "velocities", "radii", "masses"):
        assert np.array_equal(getattr(back, name), getattr(sheared64, name)), name
    assert back.gamma == sheared64.gamma and back.box_side == sheared64.box_side
    for a, b in zip(back.contacts, sheared64.contacts):
        assert np.array_equal(a, b)
    assert np.array_equal(back.forces(), sheared64.forces())
    # two rebuilds from one state evolve identically (what resuming relies on)
    again = gs.Packing.from_state(f.state("s"), sheared64.model, threads=2)
    for q in (back, again):
        q.shear(1e-4)
        q.relax("fire", tol=1e-13)
    assert back.state == again.state
    assert back.state != sheared64.state


def test_packing_state_is_frozen_and_checked(sheared64):
    s = sheared64.state
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.gamma = 1.0
    with pytest.raises(ValueError, match="read-only"):
        s.positions[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        s.contacts[2][0] = 1.0
    assert sheared64.positions[0, 0] != 1.0
    with pytest.raises(gs.InvalidInput, match="velocities"):
        dataclasses.replace(s, velocities=np.zeros((3, 2)))
    with pytest.raises(gs.InvalidInput, match="contacts"):
        dataclasses.replace(s, contacts=(s.contacts[0], s.contacts[1]))
    with pytest.raises(gs.InvalidInput, match="missing"):
        PackingState.from_arrays({"positions": s.positions}, "here")
    with pytest.raises(gs.InvalidInput, match="state"):
        gs.Packing.from_state(s.as_arrays(), sheared64.model)


@pytest.mark.parametrize(
    "model",
    [gs.Model(), gs.Model(mu=0.0), gs.Model.scene("harmonic-abrupt", mu=0.3), gs.Model(kn=2.0, kt=0.1, I0=0.25)],
)
def test_model_attrs_round_trip_through_a_file(model, tmp_path):
    with open_file(tmp_path / "m.h5", "w") as f:
        for k, v in model.to_attrs().items():
            f.attrs[k] = v
    with open_file(tmp_path / "m.h5") as f:
        back = gs.Model.from_attrs(dict(f.attrs))
    assert back.to_attrs() == model.to_attrs()
    assert back.tangential_stiffness_constant == model.tangential_stiffness_constant
    with pytest.raises(gs.InvalidInput, match="kt"):
        gs.Model.from_attrs({k: v for k, v in model.to_attrs().items() if k != "kt"})


def test_commits_append_columns_and_replace_the_file(tmp_path):
    path = tmp_path / "run.h5"
    f = RunFile(path)
    f.create({"n": 2}, {}, np.ones(2), np.ones(2), "test")
    f.commit({"records": {"gamma": [0.0, 1e-4]}}, {}, checkpoint={"step": 1}, tracker={"next_id": np.array([0])})
    f.commit({"records": {"gamma": [2e-4]}}, {}, checkpoint={"step": 2}, tracker={"next_id": np.array([1])})
    d = f.read()
    assert np.array_equal(d.records["gamma"], [0.0, 1e-4, 2e-4])
    assert d.checkpoint["step"] == 2 and d.tracker["next_id"][0] == 1 and d.schema == SCHEMA_VERSION
    assert not (tmp_path / "run.h5.tmp").exists()
    with pytest.raises(gs.InvalidInput, match="unequal length"):
        f.commit({"records": {"a": [1], "b": [1, 2]}}, {})
    assert np.array_equal(f.read()["records"]["gamma"], [0.0, 1e-4, 2e-4])  # a failed commit changes nothing
    with h5py.File(tmp_path / "other.h5", "w") as h:
        h.attrs["format"] = "something else"
    with pytest.raises(gs.InvalidInput, match="not a granstab"):
        RunFile(tmp_path / "other.h5").read()


def write_version_1_file(path, p):
    """A run file as granstab wrote them before the schema attribute: the
    layout of the storage module's docstring, written with h5py directly."""
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "granstab-aqs-1"
        s = f.create_group("scene")
        for k, v in {"n": p.n, **p.model.to_attrs()}.items():
            s.attrs[k] = v
        s["radii"], s["masses"] = p.radii, p.masses
        f.create_group("protocol").attrs["dgamma"] = 1e-4
        g = f.create_group("states/checkpoint_00000007")
        for k in ("positions", "angles", "velocities", "angular_velocities", "radii", "masses"):
            g[k] = getattr(p, k)
        g["contact_i"], g["contact_j"], g["contact_tau"] = p.contacts
        g.attrs["box"], g.attrs["gamma"], g.attrs["step"] = p.box_side, p.gamma, 7
        c = f.create_group("checkpoint")
        c.attrs["step"], c.attrs["state"] = 7, "checkpoint_00000007"


def test_files_without_a_schema_read_as_version_1_and_newer_ones_are_refused(sheared64, tmp_path):
    old = tmp_path / "old.h5"
    write_version_1_file(old, sheared64)
    d = RunFile(old).read()
    assert d.schema == 1 and d.checkpoint["step"] == 7
    ck, state = RunFile(old).checkpoint_state()
    # version 1 holds unwrapped positions: read back wrapped, equal to rounding
    now = sheared64.state
    assert np.array_equal(state.images, now.images) and np.any(now.images != 0)
    assert np.max(np.abs(state.positions - now.positions)) <= 4 * np.finfo(float).eps * sheared64.box_side
    assert state.contact_sliding is None  # before schema 3: the core derives the flags
    assert dataclasses.replace(state, positions=now.positions) == dataclasses.replace(now, contact_sliding=None)
    assert gs.Model.from_attrs(d.scene) == gs.Model(kt=sheared64.model.tangential_stiffness_constant)
    newer = tmp_path / "newer.h5"
    shutil.copyfile(old, newer)
    with h5py.File(newer, "a") as f:
        f.attrs["schema"] = SCHEMA_VERSION + 1
    with pytest.raises(gs.InvalidInput, match=f"newer.h5: written in schema version {SCHEMA_VERSION + 1}"):
        RunFile(newer).read()
    with pytest.raises(gs.InvalidInput, match="schema version"):
        RunFile(newer).state("checkpoint_00000007")


def test_broken_run_files_are_refused_naming_the_file_and_the_fault(sheared64, tmp_path, refused_quickly):
    good = tmp_path / "good.h5"
    write_version_1_file(good, sheared64)
    data = good.read_bytes()
    for cut in (100, len(data) // 2, len(data) - 1):
        bad = tmp_path / f"cut{cut}.h5"
        bad.write_bytes(data[:cut])
        refused_quickly(RunFile(bad).read, f"cut{cut}.h5", "truncated")
    refused_quickly(RunFile(tmp_path / "absent.h5").read, "absent.h5", "no such file")
    # a checkpoint naming a state the file does not have
    with h5py.File(good, "a") as f:
        f["checkpoint"].attrs["state"] = "checkpoint_00000099"
    refused_quickly(RunFile(good).checkpoint_state, "good.h5", "checkpoint_00000099")
    # a state with a part missing
    with h5py.File(good, "a") as f:
        del f["states/checkpoint_00000007/contact_tau"]
    refused_quickly(lambda: RunFile(good).state("checkpoint_00000007"), "checkpoint_00000007", "contact_tau")
    # a run file without its scene
    with h5py.File(good, "a") as f:
        del f["scene"]
    refused_quickly(RunFile(good).read, "good.h5", "scene")


def test_state_groups_in_other_files(sheared64, tmp_path):
    """write_state / read_state are the one state reader and writer for any file."""
    with open_file(tmp_path / "dyn.h5", "w") as f:
        write_state(f.create_group("initial"), sheared64.state, note="x")
    with open_file(tmp_path / "dyn.h5") as f:
        assert f.attrs["schema"] == SCHEMA_VERSION
        assert read_state(f["initial"]) == sheared64.state and f["initial"].attrs["note"] == "x"


def test_read_attrs_gives_python_values(tmp_path):
    """read_attrs: numpy scalars become Python numbers, fixed-length byte
    strings become str, arrays stay arrays; open_file stamps the schema."""
    path = tmp_path / "attrs.h5"
    with open_file(path, "w") as f:
        f.attrs["n"] = np.int64(7)
        f.attrs["x"] = np.float64(0.25)
        f.attrs["word"] = np.bytes_(b"fire")
        f.attrs["text"] = "damped"
        f.attrs["v"] = np.arange(3.0)
    with open_file(path) as f:
        a = read_attrs(f)
    assert a["schema"] == SCHEMA_VERSION and type(a["schema"]) is int
    assert type(a["n"]) is int and a["n"] == 7
    assert type(a["x"]) is float and a["x"] == 0.25
    assert a["word"] == "fire" and a["text"] == "damped"
    assert isinstance(a["v"], np.ndarray) and a["v"].tolist() == [0.0, 1.0, 2.0]


def test_a_run_file_records_how_its_packing_was_prepared(sheared64, tmp_path):
    """The scene records the start and the finisher that random_packing
    uses by default (what aqs prepares with); a file written before they
    were recorded reads as the preparation of that time."""
    defaults = inspect.signature(prepare.random_packing).parameters
    attrs = gs.Scene(n=sheared64.n).attrs()
    assert attrs["prepare_start"] == defaults["start"].default == prepare.DEFAULT_START == "compressed"
    assert defaults["finish"].default == prepare.DEFAULT_FINISH == "auto"
    assert attrs["prepare_finish"] == prepare.finish_method(sheared64.n) == "relax"  # what "auto" ran
    assert gs.Scene(n=prepare.NEWTON_MIN_N).attrs()["prepare_finish"] == "late-newton"
    new = RunFile(tmp_path / "new.h5")
    new.create(attrs, {"dgamma": 1e-4}, sheared64.radii, sheared64.masses, "test")
    scene = new.read().scene
    assert (scene["prepare_start"], scene["prepare_finish"]) == (prepare.DEFAULT_START, "relax")
    old = new_run(tmp_path / "old.h5", sheared64).read().scene  # a scene without them
    assert {k: old[k] for k in UNRECORDED_PREPARATION} == {"prepare_start": "uniform", "prepare_finish": "relax"}
