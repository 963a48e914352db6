"""Predicted growth of a pair: Newtonian omega_i = Im sqrt(lambda), and the
damped rate (docs/physics.md §5)."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput
from ..spectrum import growth_rate as undamped_growth  # omega_i = |Im sqrt(lambda)|, Newtonian

__all__ = ["damped_growth", "pencil_growth", "pencil_root", "pencil_threshold", "undamped_growth"]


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


def _companion(d, eta: float, translation_only: bool):
    """[[0, I], [-D, -eta P]] with P = diag(1, 1, 0) per particle (translations
    damped only, the paper's -m eta0 r-dot) or the identity."""
    import scipy.sparse as sp

    n3 = d.shape[0]
    damp = np.tile([1.0, 1.0, 0.0] if translation_only else [1.0, 1.0, 1.0], n3 // 3)
    eye = sp.identity(n3, format="csr")
    return sp.bmat([[None, eye], [-sp.csr_matrix(d), -eta * sp.diags(damp)]], format="csc")


def pencil_root(d, eta: float, s0: complex, translation_only: bool = True) -> complex:
    """The root s of det(s^2 + s eta P + D) = 0 nearest s0, D = M^-1 K of 3N
    particle-ordered DOFs, P the damped DOFs (translation_only: x and y, the
    paper's damping force -m eta0 r-dot; else all, where each mode obeys
    s^2 + eta s + lambda = 0). The quadratic pencil s^2 M + s eta M_t + K
    of docs/physics.md §5, by shift-invert on its companion matrix."""
    from scipy.sparse.linalg import eigs

    eta = float(eta)
    if not np.isfinite(eta) or eta < 0:
        raise InvalidInput(f"eta: must be finite and >= 0, got {eta}")
    a = _companion(d, eta, translation_only).astype(complex)  # a complex shift needs a complex operator
    v0 = np.ones(a.shape[0], complex)  # a fixed start: the same root to the last digit every time
    vals = eigs(a, k=min(4, a.shape[0] - 2), sigma=complex(s0), v0=v0, return_eigenvectors=False)
    return complex(vals[np.argmin(np.abs(vals - s0))])


def _undamped_root(lam: complex) -> complex:
    """s = omega_i + i omega_r of the growing member of the pair lambda."""
    w = np.sqrt(complex(lam) if complex(lam).imag >= 0 else complex(lam).conjugate())
    return complex(w.imag, w.real)


def pencil_growth(d, lam, eta: float, translation_only: bool = True, steps: int = 20) -> complex:
    """The root s of the pencil (pencil_root) that the pair lambda's growing
    mode becomes at damping eta, followed from eta = 0 in `steps` steps (so
    that no other root is picked up on the way)."""
    s = _undamped_root(lam)
    for k in range(1, steps + 1):
        s = pencil_root(d, eta * k / steps, s, translation_only)
    return s


def _growth_at(eta, d, start, translation_only):
    return pencil_root(d, eta, start, translation_only).real


def pencil_threshold(d, lam: complex, translation_only: bool = True, steps: int = 40) -> float:
    """The damping at which the pair lambda (of D) stops growing: Re s = 0 of
    the root followed from s = i sqrt(lambda) at eta = 0 (pencil_root), by
    continuation in eta up to 4 times the scalar threshold and a Brent root
    in the bracketing step."""
    from scipy.optimize import brentq

    lam = complex(lam)
    w = np.sqrt(lam if lam.imag >= 0 else lam.conjugate())
    s = _undamped_root(lam)  # e^{st} with Re s = omega_i > 0
    eta_c = lam.imag / np.sqrt(lam.real) if lam.real > 0 else 4 * w.imag
    grid = np.linspace(0, 4 * abs(eta_c), steps + 1)[1:]
    prev_eta, prev_s = 0.0, s
    for eta in grid:
        cur = pencil_root(d, eta, prev_s, translation_only)
        if cur.real <= 0:
            return float(brentq(_growth_at, prev_eta, eta, args=(d, prev_s, translation_only), xtol=1e-12 * eta))
        prev_eta, prev_s = eta, cur
    return float("inf")
