"""Wrapped positions with image counts (docs/physics.md §2): precision does
not decay with strain.

The strains are exact in binary (k / 512 + 10^4 and k / 512 + 10^12 are
representable), so a packing at gamma and the same packing at gamma + k sit
in the same lattice bit for bit: any difference in overlaps, K or the AQS
path comes from how positions are stored, which is what is tested."""

import dataclasses

import numpy as np
import pytest

import granstab as gs

DGAMMA = 2.0**-9


@pytest.fixture(scope="module")
def base(jammed64):
    """jammed64 sheared in exact steps: its strain 5 / 512 is exact in binary."""
    return aqs(jammed64.copy(), 5)


def at_strain(p, gamma):
    """The same wrapped particles, images and history at another strain."""
    args = (p.wrapped_positions(), p.radii, p.box_side, gamma, p.model)
    return gs.Packing(*args, angles=p.angles, contacts=p.contacts, images=p.images)


def aqs(p, steps, dgamma=DGAMMA, tol=1e-12):
    for _ in range(steps):
        p.shear(dgamma)
        p.relax("fire", tol=tol)
    return p


@pytest.mark.parametrize("offset", [1e4, 1e12])
def test_the_same_packing_far_along_in_strain_has_the_same_contacts_overlaps_and_k(base, offset):
    p, q = aqs(base.copy(), 3), aqs(at_strain(base, base.gamma + offset), 3)
    assert q.gamma == 8 * DGAMMA + offset  # exact: the strain carries no rounding
    a, b = p.contact_table(), q.contact_table()
    assert np.array_equal(a.i, b.i) and np.array_equal(a.j, b.j), "a contact was lost or gained"
    assert np.max(np.abs(a.delta - b.delta)) <= 1e-14 * p.box_side
    ka, kb = p.stiffness_matrix().toarray(), q.stiffness_matrix().toarray()
    assert np.max(np.abs(ka - kb)) <= 1e-10 * np.max(np.abs(ka))
    assert q.max_force() <= 1e-12


def test_a_horizontal_overlap_survives_shear_to_gamma_1000():
    # Two disks at the same height: affine shear moves both by the same
    # dgamma y, so their overlap must not change. Unwrapped, x reaches
    # 1000 L and keeps only ~1e-13 of the 1e-9 overlap's digits.
    L, delta = 8.0, 1e-9
    x = np.array([[1.0, 2.0], [2.0 - delta, 2.0]])
    p = gs.Packing(x, [0.5, 0.5], L, model=gs.Model(mu=0.0))
    for _ in range(8000):
        p.shear(0.125)
    assert p.gamma == 1000.0
    (got,) = p.contact_table().delta
    assert abs(got - delta) <= 1e-6 * delta
    w = p.wrapped_positions()
    assert np.all((w >= 0) & (w < L))
    # unwrapped: each x moved by gamma y (the y are unchanged)
    np.testing.assert_allclose(p.positions, x + [[2000.0, 0.0], [2000.0, 0.0]], rtol=0, atol=1e-12 * 2000)


def test_unwrapped_positions_follow_the_motion_across_faces_and_half_integer_strains(sheared64):
    # shear past gamma = 1/2 (a2 = (g L, L) loses a1) and push particles
    # across every face: positions - start == the displacements applied
    p = sheared64.copy()
    start = p.positions
    rng = np.random.default_rng(1)
    expected = start.copy()
    for _ in range(40):
        dq = rng.normal(scale=0.3, size=(p.n, 3)) * [1.0, 1.0, 0.0]
        expected = expected + dq[:, :2]
        p.displace(dq)
        expected[:, 0] += 0.03 * expected[:, 1]
        p.shear(0.03)
    assert p.gamma > 1.0
    assert np.any(p.images[:, 1] != 0) and np.any(p.images[:, 0] != 0)
    np.testing.assert_allclose(p.positions, expected, rtol=0, atol=1e-12 * p.box_side)
    w = p.wrapped_positions()
    assert np.all((w >= 0) & (w < p.box_side))
    np.testing.assert_array_equal(p.cell.unwrap(w, p.images), p.positions)


def test_the_state_with_images_rebuilds_bit_for_bit(sheared64):
    p = sheared64.copy()
    p.shear(0.7)  # across gamma = 1/2: image counts relabelled
    p.relax("fire", tol=1e-12)
    s = p.state
    assert np.any(s.images != 0)
    q = gs.Packing.from_state(s, p.model)
    assert q.state == s
    np.testing.assert_array_equal(q.positions, p.positions)
    np.testing.assert_array_equal(q.forces(), p.forces())
    q.shear(1e-3), p.shear(1e-3)
    np.testing.assert_array_equal(q.forces(), p.forces())


def test_bad_image_counts_are_refused_with_the_field_named(sheared64):
    p = sheared64
    args = (p.wrapped_positions(), p.radii, p.box_side)
    with pytest.raises(gs.InvalidInput, match=r"images: expected shape \(64, 2\)"):
        gs.Packing(*args, images=np.zeros((3, 2)))
    with pytest.raises(gs.InvalidInput, match="images x: expected integer"):
        gs.Packing(*args, images=np.full((64, 2), 0.5))
    with pytest.raises(gs.InvalidInput, match=r"images: expected shape \(64, 2\)"):
        dataclasses.replace(p.state, images=np.zeros(2))
