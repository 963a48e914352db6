"""granstab.Box: the core's Lees-Edwards box seen from Python. Its minimum
image is the nearest image (brute force), its wrap lands in the cell and
unwraps back, and it agrees with the core's force kernel (the overlaps of
the contact table) also at gamma = k + 1/2, where Python's round (ties to
even) and the core's (ties away from zero) disagree."""

import itertools

import numpy as np
import pytest

import granstab as gs

STRAINS = [0.0, 0.3, 0.5, -0.5, 1.5, 2.5, -7.25, 1e3 + 0.5]


def nearest_image(d, L, gamma):
    """Brute force over the images n1 a1 + n2 a2 with the unreduced strain:
    |n2| <= 4 and n1 within 4 of the -n2 round(gamma) that undoes a2's tilt."""
    best = None
    for k1, n2 in itertools.product(range(-4, 5), repeat=2):
        n1 = k1 - n2 * round(gamma)
        x = d - n1 * np.array([L, 0.0]) - n2 * np.array([gamma * L, L])
        if best is None or x @ x < best @ best:
            best = x
    return best


def test_reduced_strain_rounds_half_away_from_zero():
    for k in range(-3, 4):
        b = gs.Box(2.0, k + 0.5)
        want = -0.5 if k + 0.5 > 0 else 0.5
        assert b.reduced_gamma == want
        np.testing.assert_array_equal(b.lattice, [[2.0, 0.0], [want * 2.0, 2.0]])
    # Python's round ties to even: for gamma = 2.5 it reduces to +1/2, the core to -1/2
    assert 2.5 - round(2.5) == 0.5 and gs.Box(1.0, 2.5).reduced_gamma == -0.5
    assert gs.Box(1.0, 0.3).reduced_gamma == 0.3 and gs.Box(1.0, -7.25).reduced_gamma == -0.25


@pytest.mark.parametrize("gamma", STRAINS)
def test_min_image_is_the_nearest_image(gamma):
    L = 3.0
    b = gs.Box(L, gamma)
    d = np.random.default_rng(7).uniform(-2 * L, 2 * L, (200, 2))
    # differences whose nearest image is unique (closer than 0.45 L)
    got = b.min_image(d)
    qualified = 0
    for row, g in zip(d, got):
        want = nearest_image(row, L, gamma)
        if np.hypot(*want) < 0.45 * L:
            np.testing.assert_allclose(g, want, atol=1e-12 * max(1.0, abs(gamma)) * L)
            qualified += 1
    assert qualified >= 80, f"only {qualified} of 200 differences had a unique nearest image"
    np.testing.assert_array_equal(b.min_image(d[0]), got[0])


@pytest.mark.parametrize("gamma", STRAINS)
def test_wrap_lands_in_the_cell_and_unwraps(gamma):
    L = 7.0
    b = gs.Box(L, gamma)
    x = np.random.default_rng(3).uniform(-50, 50, (300, 2))
    x[:3] = [[0.0, 0.0], [L, L], [-1e-17, -1e-17]]
    w, img = b.wrap(x)
    assert w.shape == x.shape and img.dtype == np.int64
    assert np.all((w >= 0) & (w < L))
    a1, a2 = b.lattice
    np.testing.assert_allclose(w + img[:, :1] * a1 + img[:, 1:] * a2, x, atol=1e-12 * 50)
    np.testing.assert_allclose(b.unwrap(w, img), x, atol=1e-12 * 50)
    # a wrapped point is an image of the original
    np.testing.assert_allclose(b.min_image(x - w), 0.0, atol=1e-12 * 50)


@pytest.mark.parametrize("gamma", [0.5, 1.5, -0.5, 2.5, 0.3])
def test_box_agrees_with_the_core_s_overlaps(gamma):
    """The contact table's overlaps (the core's kernel) from Box.min_image,
    with pairs across the sheared face at a half-integer strain."""
    p = gs.random_packing(64, phi=0.88, seed=4)
    q = gs.Packing(p.wrapped_positions(), p.radii, p.box_side, gamma, p.model)  # new images across the y faces
    t = q.contact_table()
    raw = q.positions[t["i"]] - q.positions[t["j"]]
    assert np.sum(np.abs(raw[:, 1]) > q.box_side / 2) >= 3  # pairs across the sheared faces
    d = gs.Box(q.box_side, q.gamma).min_image(raw)
    delta = q.radii[t["i"]] + q.radii[t["j"]] - np.hypot(d[:, 0], d[:, 1])
    np.testing.assert_allclose(delta, t["delta"], rtol=0, atol=1e-14 * q.box_side)
    assert np.all(delta > 0) and t["i"].size > 32
    assert q.cell == gs.Box(q.box_side, q.gamma)
    w = q.wrapped_positions()
    assert np.all((w >= 0) & (w < q.box_side))


def test_bad_boxes_are_refused_by_name():
    for kw, field in (
        (dict(box_side=0.0), "box_side"),
        (dict(box_side=-1.0), "box_side"),
        (dict(box_side=1.0, gamma=np.nan), "gamma"),
    ):
        with pytest.raises(gs.InvalidInput, match=field):
            gs.Box(**kw)
    b = gs.Box(1.0)
    with pytest.raises(gs.InvalidInput, match="d"):
        b.min_image(np.zeros((3, 3)))
    with pytest.raises(gs.InvalidInput, match="positions"):
        b.wrap([[np.inf, 0.0]])
    with pytest.raises(gs.InvalidInput, match="images"):
        b.unwrap(np.zeros((2, 2)), np.zeros((3, 2), np.int64))


def test_the_old_names_of_the_side_still_work_with_a_warning(jammed64):
    """box_side is the side's one name; box (Packing, PackingState, the
    keyword) and L (Box) are accepted for one version, with a warning."""
    p = jammed64
    with pytest.warns(DeprecationWarning, match=r"Packing\.box is deprecated: use Packing\.box_side"):
        assert p.box == p.box_side
    with pytest.warns(DeprecationWarning, match=r"PackingState\.box is deprecated"):
        assert p.state.box == p.box_side
    with pytest.warns(DeprecationWarning, match=r"Box\.L is deprecated"):
        assert p.box_side == p.cell.L
    with pytest.warns(DeprecationWarning, match="box_side"):
        assert gs.Box(L=2.0) == gs.Box(2.0)
    with pytest.warns(DeprecationWarning, match="box_side"):
        q = gs.Packing(p.wrapped_positions(), p.radii, box=p.box_side, model=p.model)
    assert q.box_side == p.box_side
