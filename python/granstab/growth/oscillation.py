"""The oscillation of a kicked pair's quadratic observable (M, A) during the
growth: its phase phi and depth, as the paper writes it,
  y ~ e^{2 omega_i t} (1 - depth cos(2 omega_r t + 2 phi)) / 2,
which is sin^2(omega_r t + phi) e^{2 omega_i t} for depth 1 (paper §VI,
Fig. 6: phi = 0 for M, pi/2 for A).

Two independent routes: from a fit of the linear-theory form
(`fitted_oscillation`), and from linear theory for a velocity kick in the
pair's plane (`kicked_oscillation`): with q(0) = 0 and q'(0) = w = Re(c0 u)
the motion stays in the plane, q(t) = Re(c0 u sin(omega t) / omega), whose
growing part is e^{omega_i t} Re(Z e^{-i omega_r t}), Z = i c0 u / (2 omega).
Summed over the chosen coordinates (weights g_j),
  sum_j g_j^2 (Re Z_j e^{-i omega_r t})^2
    = (1/2) [sum g^2 |Z|^2 + Re(e^{-2 i omega_r t} sum g^2 Z^2)],
so depth = |sum g^2 Z^2| / sum g^2 |Z|^2 and 2 phi = pi - arg(sum g^2 Z^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
from .linear_theory import ModelFit

#: the kick must lie in the pair's plane to this relative residual
IN_PLANE = 1e-8


@dataclass(frozen=True)
class Oscillation:
    """phi in [0, pi) and depth in [0, 1] of y ~ e^{2 omega_i t} (1 - depth cos(2 omega_r t + 2 phi))."""

    phase: float
    depth: float


def _from_complex(s1: float, s2: complex) -> Oscillation:
    return Oscillation(float(((math.pi - np.angle(s2)) / 2) % math.pi), float(abs(s2) / s1))


def fitted_oscillation(model: ModelFit) -> Oscillation:
    """The growing part's oscillation in a fit of a quadratic observable
    (power 2, oscillating): c1 + c2 cos(2 omega_r (t - t_phase)) + c3 sin(...)."""
    if model.power != 2 or not model.oscillating:
        raise InvalidInput("model: an oscillating fit of a quadratic observable (power 2) is needed")
    c1, c2, c3 = model.coefficients[:3]
    # c2 cos(x - x0) + c3 sin(x - x0) = Re((c2 + i c3) e^{-i (x - x0)}) with x = 2 omega_r t
    s2 = (c2 + 1j * c3) * np.exp(2j * model.omega_r * model.t_phase)
    return _from_complex(float(c1), complex(s2))


def kicked_oscillation(lam: complex, u, kick, weights) -> Oscillation:
    """The oscillation that linear theory predicts for the velocity kick
    `kick` (in the plane of the pair (lam, u)) in sum_j (weights_j q_j)^2:
    weights 1 on the translations and 0 elsewhere give M, 1 / r_i on the
    rotations (q = r theta) and 0 elsewhere give A."""
    u = np.asarray(u, complex).ravel()
    w = np.asarray(kick, float).ravel()
    g = np.asarray(weights, float).ravel()
    if not (u.size == w.size == g.size):
        raise InvalidInput(f"u, kick, weights: expected equal lengths, got {u.size}, {w.size}, {g.size}")
    plane = np.column_stack([u.real, -u.imag])  # Re(c0 u) = Re c0 u_r - Im c0 u_i
    x = np.linalg.lstsq(plane, w, rcond=None)[0]
    if np.linalg.norm(plane @ x - w) > IN_PLANE * np.linalg.norm(w):
        raise InvalidInput("kick: not in the plane of the pair (Re u, Im u); the prediction needs a pair kick")
    omega = np.sqrt(complex(lam))
    if omega.imag < 0:  # sin(omega t) / omega is even in omega: take the root that grows as e^{-i omega t}
        omega = -omega
    z = (1j * complex(x[0], x[1]) / (2 * omega)) * u * g
    return _from_complex(float(np.sum(np.abs(z) ** 2)), complex(np.sum(z**2)))
