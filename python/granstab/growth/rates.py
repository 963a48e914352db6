"""Predicted growth of a pair: Newtonian omega_i = Im sqrt(lambda), and the
damped rate (docs/physics.md §5)."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput
from ..spectrum import growth_rate as undamped_growth  # omega_i = |Im sqrt(lambda)|, Newtonian

__all__ = ["damped_growth", "undamped_growth"]


def damped_growth(lam, eta: float):
    """Roots s of s^2 + eta s + lambda = 0 (the mode exp(s t) of
    q'' = -D q - eta q', damping eta on translations and rotations alike):
    returns (max Re s, |Im s| of that root). For eta = 0 this is
    (omega_i, omega_r). Works elementwise on arrays of lambda. The conjugate
    lambda has the conjugate roots, hence |Im s|."""
    eta = float(eta)
    if not np.isfinite(eta) or eta < 0:
        raise InvalidInput(f"eta: must be finite and >= 0, got {eta}")
    lam = np.asarray(lam, dtype=complex)
    disc = np.sqrt(eta * eta - 4.0 * lam)
    s1, s2 = (-eta + disc) / 2.0, (-eta - disc) / 2.0
    s = np.where(s1.real >= s2.real, s1, s2)
    re, im = s.real, np.abs(s.imag)
    if re.ndim == 0:
        return float(re), float(im)
    return re, im
