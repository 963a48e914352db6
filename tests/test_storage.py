"""Run files: states round-trip bit for bit, commits are atomic replacements."""

import h5py
import numpy as np
import pytest

from granstab.storage import RunFile, packing_from_state, packing_state


def test_state_round_trip_rebuilds_the_same_packing(sheared64, tmp_path):
    f = RunFile(tmp_path / "run.h5")
    f.create({"n": 64}, {"dgamma": 1e-4}, sheared64.radii, sheared64.masses, "test")
    f.commit({}, {}, {}, {}, {"s": (packing_state(sheared64), {"step": 3})})
    back = packing_from_state(f.read_named_state("s"), sheared64.model)
    for name in ("positions", "angles", "velocities", "radii", "masses"):
        assert np.array_equal(getattr(back, name), getattr(sheared64, name)), name
    assert back.gamma == sheared64.gamma and back.box == sheared64.box
    for a, b in zip(back.contacts, sheared64.contacts):
        assert np.array_equal(a, b)
    assert np.array_equal(back.forces(), sheared64.forces())
    # two rebuilds from one state evolve identically (what resuming relies on)
    again = packing_from_state(f.read_named_state("s"), sheared64.model)
    for q in (back, again):
        q.shear(1e-4)
        q.relax("fire", tol=1e-13)
    assert np.array_equal(back.positions, again.positions)
    assert np.array_equal(back.contacts[2], again.contacts[2])


def test_commits_append_columns_and_replace_the_file(tmp_path):
    path = tmp_path / "run.h5"
    f = RunFile(path)
    f.create({"n": 2}, {}, np.ones(2), np.ones(2), "test")
    f.commit({"gamma": [0.0, 1e-4]}, {}, {}, {}, {}, checkpoint={"step": 1}, tracker={"next_id": np.array([0])})
    f.commit({"gamma": [2e-4]}, {}, {}, {}, {}, checkpoint={"step": 2}, tracker={"next_id": np.array([1])})
    d = f.read()
    assert np.array_equal(d["records"]["gamma"], [0.0, 1e-4, 2e-4])
    assert d["checkpoint"]["step"] == 2 and d["tracker"]["next_id"][0] == 1
    assert not (tmp_path / "run.h5.tmp").exists()
    with pytest.raises(ValueError, match="unequal length"):
        f.commit({"a": [1], "b": [1, 2]}, {}, {}, {}, {})
    assert np.array_equal(f.read()["records"]["gamma"], [0.0, 1e-4, 2e-4])  # a failed commit changes nothing
    with h5py.File(tmp_path / "other.h5", "w") as h:
        h.attrs["format"] = "something else"
    with pytest.raises(ValueError, match="not a granstab"):
        RunFile(tmp_path / "other.h5").read()
