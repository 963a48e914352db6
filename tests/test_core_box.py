"""The core's Lees-Edwards box as the binding exposes it (granstab._core.min_image, wrap,
unwrap, reduced_gamma), checked against brute-force images, and the singular-matrix error."""

import numpy as np
import pytest

import granstab as gs
from granstab import _core


def nearest_image(d, L, gamma):
    """The closest of the images d - n1 (L, 0) - n2 (gamma L, L), |n| <= 6, by brute force."""
    n1, n2 = np.meshgrid(np.arange(-6, 7), np.arange(-6, 7))
    x = d[0] - n1 * L - n2 * gamma * L
    y = d[1] - n2 * L
    k = np.argmin(x * x + y * y)
    return np.array([x.flat[k], y.flat[k]])


@pytest.mark.parametrize("gamma", [0.0, 0.3, 0.5, -0.5, 1.5, 2.5, -3.7])
def test_min_image_is_the_nearest_image(gamma):
    L = 5.0
    rng = np.random.default_rng(1)
    # close pairs (|d| < L/2, so the nearest image is unique) moved by lattice vectors
    r = 0.49 * L * rng.random(300)
    a = 2 * np.pi * rng.random(300)
    close = np.column_stack([r * np.cos(a), r * np.sin(a)])
    n = rng.integers(-4, 5, size=(300, 2))
    d = close + np.column_stack([n[:, 0] * L + n[:, 1] * gamma * L, n[:, 1] * L])
    got = _core.min_image(d, L, gamma)
    assert np.allclose(got, close, atol=1e-12)
    for k in range(0, 300, 30):
        assert np.allclose(got[k], nearest_image(d[k], L, gamma), atol=1e-12)


def test_reduced_gamma_rounds_half_away_from_zero():
    # Python's round ties to even (round(0.5) = 0, round(2.5) = 2); the core rounds away.
    assert _core.reduced_gamma(0.5) == -0.5
    assert _core.reduced_gamma(-0.5) == 0.5
    assert _core.reduced_gamma(2.5) == -0.5
    assert _core.reduced_gamma(1.25) == 0.25


@pytest.mark.parametrize("gamma", [0.0, 0.5, 1e3 + 0.2, -7.5])
def test_wrap_lands_in_the_cell_and_unwraps_back(gamma):
    L = 3.0
    rng = np.random.default_rng(2)
    pos = rng.uniform(-40, 40, size=(200, 2))
    pos[0] = [-1e-17, -1e-17]  # rounds onto the face: must land at 0, not L
    pos[1] = [L, L]
    wrapped, images = _core.wrap(pos, L, gamma)
    assert wrapped.shape == (200, 2) and images.shape == (200, 2) and images.dtype == np.int64
    assert np.all((wrapped >= 0) & (wrapped < L))
    g = _core.reduced_gamma(gamma)
    rebuilt = wrapped + images[:, :1] * np.array([L, 0.0]) + images[:, 1:] * np.array([g * L, L])
    assert np.allclose(rebuilt, pos, rtol=0, atol=1e-12)
    assert np.allclose(_core.unwrap(wrapped, images, L, gamma), pos, rtol=0, atol=1e-12)
    # the wrapped point is an image of the original one
    assert np.allclose(_core.min_image(pos - wrapped, L, gamma), 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: _core.wrap(np.zeros((2, 2)), 0.0, 0.0), "box"),
        (lambda: _core.wrap(np.zeros((2, 2)), 1.0, np.nan), "gamma"),
        (lambda: _core.min_image(np.array([[np.inf, 0.0]]), 1.0, 0.0), "d"),
        (lambda: _core.min_image(np.zeros((2, 3)), 1.0, 0.0), "d"),
        (lambda: _core.unwrap(np.zeros((2, 2)), np.zeros((3, 2), dtype=np.int64), 1.0, 0.0), "images"),
    ],
)
def test_bad_box_inputs_are_refused_by_name(call, field):
    with pytest.raises(gs.InvalidInput, match=field):
        call()


def test_a_singular_matrix_raises_singular_matrix_error():
    # row 1 = 2 row 0: an exact zero pivot
    data = np.array([1.0, 2.0, 2.0, 4.0, 5.0])
    indices = np.array([0, 1, 0, 1, 2], dtype=np.int64)
    indptr = np.array([0, 2, 4, 5], dtype=np.int64)
    with pytest.raises(gs.SingularMatrixError, match="singular"):
        _core.SparseLU(data, indices, indptr, 3)
