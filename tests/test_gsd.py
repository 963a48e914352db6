"""GSD trajectories: HOOMD's reader opens them, freud's box and neighbour
query agree with granstab's Lees-Edwards box and contact list, and a frame
gives back its PackingState bit for bit."""

import dataclasses

import freud
import gsd.hoomd
import numpy as np
import pytest

import granstab as gs
from granstab import dynamics
from granstab.cli import main
from granstab.io import GSDWriter, StepFrames, read_gsd, write_gsd
from granstab.io.gsd import gsd_frame
from granstab.storage import RunFile


@pytest.fixture(scope="module")
def sheared(jammed64):
    """The packing sheared to gamma = 0.3 in one step and relaxed, moving with
    some velocity: its disks have left the cell (image counts != 0)."""
    p = jammed64.copy()
    p.shear(0.3)
    p.relax("fire", tol=1e-12)
    rng = np.random.default_rng(4)
    p.set_velocities(1e-3 * rng.standard_normal((p.n, 2)), 1e-3 * rng.standard_normal(p.n))
    assert np.any(p.images != 0)
    return p


def at_strain(p, gamma):
    """The same disks at another strain of the same lattice (gamma + integer)."""
    return gs.Packing.from_state(dataclasses.replace(p.state, gamma=gamma), p.model)


@pytest.mark.parametrize("shift", [0, 10])
def test_freud_box_and_neighbours_are_granstabs(sheared, tmp_path, shift):
    p = at_strain(sheared, sheared.gamma + shift)
    write_gsd(p, tmp_path / "frame.gsd")
    with gsd.hoomd.open(tmp_path / "frame.gsd") as traj:
        frame = traj[0]
    assert frame.configuration.dimensions == 2 and p.n == frame.particles.N
    box = freud.box.Box.from_box(frame.configuration.box, dimensions=2)
    # freud's box matrix has the lattice vectors as columns; single precision
    np.testing.assert_allclose(box.to_matrix()[:2, :2], p.cell.lattice.T, rtol=1e-7, atol=1e-7)
    assert box.is2D and np.all(box.contains(frame.particles.position))
    r = p.radii
    query = freud.locality.AABBQuery(box, frame.particles.position)
    nlist = query.query(frame.particles.position, dict(r_max=2 * r.max(), exclude_ii=True)).toNeighborList()
    i, j, d = nlist.query_point_indices, nlist.point_indices, nlist.distances
    reach = r[i] + r[j]
    # no pair is so close to touching that single precision could decide it
    assert np.min(np.abs(d - reach)) > 1e-5
    touching = {(int(a), int(b)) for a, b, dd, c in zip(i, j, d, reach) if a < b and dd < c}
    ci, cj, _ = p.contacts
    assert touching == {(int(a), int(b)) for a, b in zip(ci, cj)}
    assert len(touching) > p.n  # a jammed packing: the test compares many contacts


def test_round_trip_is_bit_for_bit(sheared, tmp_path):
    path = tmp_path / "traj.gsd"
    packings = [sheared, at_strain(sheared, sheared.gamma + 10)]
    q = sheared.copy()
    q.run(200)
    packings.append(q)
    with GSDWriter(path) as w:
        for k, p in enumerate(packings):
            w.append(p, step=k)
    frames = read_gsd(path)
    assert [f.step for f in frames] == [0, 1, 2] and all(f.exact for f in frames)
    for f, p in zip(frames, packings):
        s = f.state
        assert s == p.state  # every array and number, bit for bit
        assert np.array_equal(s.positions, p.wrapped_positions())
        assert np.array_equal(s.images, p.images) and np.array_equal(s.angles, p.angles)
        rebuilt = gs.Packing.from_state(s, p.model)
        assert np.array_equal(rebuilt.positions, p.positions)
        assert np.array_equal(rebuilt.forces(), p.forces())
        assert f.log["gamma"] == p.gamma and f.log["sigma_xy"] == p.shear_stress()


def test_hoomd_fields_describe_the_same_disks(sheared):
    """What HOOMD, OVITO and freud read (single precision) is the state: the
    unwrapped positions shifted by (L/2, L/2), the angle as a quaternion, the
    spin as HOOMD's angular momentum quaternion."""
    p = sheared
    f = gsd_frame(p)
    pa = f.particles
    L, g = p.box_side, p.cell.reduced_gamma
    s = pa.position[:, 0] / L - g * pa.position[:, 1] / L  # fractional coordinates
    assert np.all((s >= -0.5) & (s < 0.5)) and np.all(np.abs(pa.position[:, 1]) <= L / 2)
    unwrapped = pa.position[:, :2] + pa.image[:, :1] * [L, 0] + pa.image[:, 1:2] * [g * L, L] + L / 2
    np.testing.assert_allclose(unwrapped, p.positions, atol=1e-6 * L)  # single precision
    theta = 2 * np.arctan2(pa.orientation[:, 3], pa.orientation[:, 0])
    np.testing.assert_allclose(np.cos(theta - p.angles), 1.0, atol=1e-12)
    I = p.model.I0 * p.masses * p.radii**2
    np.testing.assert_allclose(pa.moment_inertia[:, 2], I)
    spin = 0.5 * (pa.orientation[:, 0] * pa.angmom[:, 3] - pa.orientation[:, 3] * pa.angmom[:, 0])
    np.testing.assert_allclose(spin, I * p.angular_velocities, rtol=1e-12, atol=1e-18)
    assert set(pa.typeid) == {0, 1} and np.array_equal(
        pa.diameter[pa.typeid == 0], 2 * p.radii[p.radii == p.radii.min()]
    )


def test_a_frame_without_granstabs_state_is_read_from_hoomds_fields(sheared, tmp_path):
    p = sheared
    with gsd.hoomd.open(tmp_path / "hoomd.gsd", "w") as traj:
        frame = gsd_frame(p, step=7)
        frame.log = {}
        traj.append(frame)
    (f,) = read_gsd(tmp_path / "hoomd.gsd")
    assert not f.exact and f.step == 7
    s = f.state
    assert abs(s.gamma - p.gamma) < 1e-7 and s.contacts[0].size == 0
    L = p.box_side
    back = gs.Box(s.box_side, s.gamma).unwrap(s.positions, s.images)
    np.testing.assert_allclose(back, p.positions, atol=2e-6 * L)
    np.testing.assert_allclose(s.angular_velocities, p.angular_velocities, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(s.velocities, p.velocities, rtol=1e-6, atol=1e-12)
    q = gs.Packing.from_state(s, p.model)  # the same contacts, histories at zero
    assert np.array_equal(q.contacts[0], p.contacts[0]) and np.array_equal(q.contacts[1], p.contacts[1])


def test_every_frame_carries_the_first_frames_values(sheared, tmp_path):
    """A value frame 0 has and a later frame lacks is NaN there, not frame 0's repeated."""
    path = tmp_path / "t.gsd"
    write_gsd(sheared, path, log={"n_pairs": 3})
    write_gsd(sheared, path, append=True, step=1)
    a, b = read_gsd(path)
    assert a.log["n_pairs"] == 3 and np.isnan(b.log["n_pairs"])


def test_not_a_gsd_file_is_refused_by_name(tmp_path):
    junk = tmp_path / "junk.gsd"
    junk.write_bytes(b"not a gsd file")
    with pytest.raises(gs.InvalidInput, match="junk.gsd: not a GSD file"):
        read_gsd(junk)
    with pytest.raises(gs.InvalidInput, match="missing.gsd: no such file"):
        read_gsd(tmp_path / "missing.gsd")


def test_step_frames_rewrite_what_a_resumed_run_recomputes(sheared, tmp_path):
    path = tmp_path / "steps.gsd"
    frames = StepFrames(path, every=2)
    for step in range(7):
        frames(step, sheared, {"step": step, "n_pairs": step})
    frames.close()
    assert [f.step for f in read_gsd(path)] == [0, 2, 4, 6]
    again = StepFrames(path, every=2)  # resumed after a checkpoint at step 3
    for step in range(4, 9):
        again(step, sheared, {"step": step, "n_pairs": 10 + step})
    again.close()
    frames_read = read_gsd(path)
    assert [f.step for f in frames_read] == [0, 2, 4, 6, 8]
    assert [f.log["n_pairs"] for f in frames_read] == [0, 2, 14, 16, 18]


def test_aqs_and_follow_write_trajectories(tmp_path, capsys):
    scene = ["--n", "16", "--phi", "0.86", "--mu", "10", "--seed", "2", "--dgamma", "2e-4", "--gamma-max", "1.2e-3"]
    out = ["--out", str(tmp_path / "run.h5"), "--no-progress", "--trajectory", str(tmp_path / "aqs.gsd")]
    assert main(["aqs", *scene, *out, "--trajectory-every", "2"]) == 0
    got = read_gsd(tmp_path / "aqs.gsd")
    rec = RunFile(tmp_path / "run.h5").read().records
    assert [f.step for f in got] == [0, 2, 4, 6]
    for f in got:
        assert f.log["gamma"] == rec["gamma"][f.step] and f.log["n_pairs"] == rec["n_pairs"][f.step]
        assert f.log["max_omega_i"] == rec["max_omega_i"][f.step]
    _, final = RunFile(tmp_path / "run.h5").checkpoint_state()
    assert got[-1].state == final
    p = gs.Packing.from_state(got[-1].state, gs.Model(mu=10.0))
    p.set_velocities(np.full((p.n, 2), 1e-5))
    tr = dynamics.follow(p, 10.0, record_every=1.0, trajectory=tmp_path / "follow.gsd", trajectory_every=3)
    kicked = read_gsd(tmp_path / "follow.gsd")
    assert len(kicked) == (len(tr) - 1) // 3 + 1
    assert [f.log["t"] for f in kicked] == list(tr.t[::3]) and kicked[1].log["msd"] == tr.msd[3]
