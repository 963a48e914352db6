"""The phase and depth of a kicked pair's M(t), A(t) oscillation: linear
theory's prediction for a pair kick (growth.kicked_oscillation) against a
least-squares fit (fit_growth, growth.fitted_oscillation) of the exact
motion in the pair's plane, q(t) = Re(c0 u sin(omega t) / omega)."""

import numpy as np
import pytest

from granstab.errors import InvalidInput
from granstab.growth import fit_growth, fitted_oscillation, kicked_oscillation


def exact_motion(lam, u, c0, t):
    omega = np.sqrt(lam)
    return (c0 * u[None, :] * (np.sin(omega * t) / omega)[:, None]).real


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_predicted_phase_and_depth_match_the_fit_of_the_exact_motion(seed):
    rng = np.random.default_rng(seed)
    n = 8
    u = rng.standard_normal(3 * n) + 1j * rng.standard_normal(3 * n)
    lam = 0.8 + 0.04j
    c0 = complex(*rng.standard_normal(2))
    kick = (c0 * u).real
    t = np.arange(0.0, 400.0, 0.25)
    q = exact_motion(lam, u, c0, t)
    radii = rng.uniform(0.5, 0.7, n)
    translations = np.tile([1.0, 1.0, 0.0], n)
    rotations = np.repeat(1.0 / radii, 3) * np.tile([0.0, 0.0, 1.0], n)
    for weights in (translations, rotations):
        y = np.sum((q * weights[None, :]) ** 2, axis=1)
        predicted = kicked_oscillation(lam, u, kick, weights)
        fitted = fitted_oscillation(fit_growth(t, y).model)
        dphi = (fitted.phase - predicted.phase + np.pi / 2) % np.pi - np.pi / 2
        assert abs(dphi) < 1e-3, (fitted, predicted)
        assert fitted.depth == pytest.approx(predicted.depth, abs=1e-3)
        assert 0.0 <= predicted.phase < np.pi and 0.0 <= predicted.depth <= 1.0


def test_a_mode_in_phase_gives_the_papers_sin_squared():
    """Coordinates all in phase (u real up to one complex factor): depth 1,
    the pure sin^2(omega_r t + phi) e^{2 omega_i t} of the paper."""
    u = np.exp(0.3j) * np.array([1.0, -2.0, 0.5, 1.5, 0.2, -0.7])
    kick = (0.4 * u).real
    osc = kicked_oscillation(1.0 + 0.01j, u, kick, np.ones(6))
    assert osc.depth == pytest.approx(1.0, abs=1e-12)


def test_a_kick_outside_the_plane_is_refused():
    rng = np.random.default_rng(3)
    u = rng.standard_normal(6) + 1j * rng.standard_normal(6)
    with pytest.raises(InvalidInput, match="plane"):
        kicked_oscillation(1.0 + 0.01j, u, rng.standard_normal(6), np.ones(6))
    with pytest.raises(InvalidInput, match="lengths"):
        kicked_oscillation(1.0 + 0.01j, u, (u).real, np.ones(5))
