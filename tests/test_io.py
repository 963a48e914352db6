"""Extended XYZ frames: the sheared cell, wrapped positions, and a round trip."""

import numpy as np
import pytest

import granstab as gs
from granstab.io import read_extxyz, write_extxyz


def test_extxyz_round_trip_rebuilds_the_same_packing(sheared64, tmp_path):
    p = sheared64.copy()
    path = tmp_path / "traj.xyz"
    write_extxyz(p, path, step=0)
    p.shear(1e-3)
    write_extxyz(p, path, append=True, step=1)
    frames = read_extxyz(path)
    assert len(frames) == 2 and frames[1]["info"]["step"] == "1"
    f = frames[1]
    L = p.box_side
    g = p.gamma - round(p.gamma)
    np.testing.assert_allclose(f["lattice"][:2, :2], [[L, 0], [g * L, L]])
    assert float(f["info"]["gamma"]) == p.gamma
    # the frame rebuilds the same forces (positions are periodic images)
    q = gs.Packing(
        f["positions"], f["radii"], L, float(f["info"]["gamma"]), p.model, angles=f["angles"], contacts=p.contacts
    )
    np.testing.assert_allclose(q.forces(), p.forces(), atol=1e-15)
    np.testing.assert_allclose(f["forces"][:, :2], p.forces()[:, :2], atol=0)


def test_malformed_frames_are_refused_naming_the_file_and_line(sheared64, tmp_path):
    path = tmp_path / "traj.xyz"
    write_extxyz(sheared64, path, step=0)
    write_extxyz(sheared64, path, append=True, step=1)
    lines = path.read_text().splitlines()
    n = sheared64.n
    for cut, line in ((n + 2 + 5, n + 3), (n + 2 + 1, n + 3), (3, 1)):
        bad = tmp_path / f"cut{cut}.xyz"
        bad.write_text("\n".join(lines[:cut]) + "\n")
        with pytest.raises(gs.InvalidInput, match=f"cut{cut}.xyz: line {line}:"):
            read_extxyz(bad)
    junk = tmp_path / "junk.xyz"
    junk.write_text("three\nlines\nhere\n")
    with pytest.raises(gs.InvalidInput, match="junk.xyz: line 1:"):
        read_extxyz(junk)
