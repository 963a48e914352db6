"""Directions to kick a packing along: complex pairs of D, real modes,
random directions (docs/physics.md §6), and the kick itself.

The kick (docs/physics.md §6). For a complex pair lambda = lr +- i li of D = M^-1 K with
right eigenvector u = u_r + i u_i of the member with li > 0,

    D [u_r u_i] = [u_r u_i] [[lr, li], [-li, lr]],

so the plane span(u_r, u_i) is invariant and D acts on it as a
rotation-scaling. The kick sets the generalized velocities q' = (v_x, v_y,
sigma omega) along the paper's direction (§VI.A), the sum of the columns of
[u_r u_i] [[lr, li], [-li, lr]]:

    w = (lr + li) u_r + (lr - li) u_i = D (u_r + u_i)      (mode "pair", the default)

The direction granstab used before (the two coefficients swapped,
(lr - li) u_r + (lr + li) u_i) is mode "pair-swapped"; it lies in the same
plane and excites the pair as well.

Any velocity in the plane excites the growing mode: started from q = 0 the
plane's motion is c(t) = sin(sqrt(B) t) sqrt(B)^-1 c'(0), a growing and a
decaying spiral of equal weight, so the growth shows after a transient of a
few 1/omega_i. Because u is only defined up to a complex factor, the formula
needs a fixed normalization: `canonical_eigenvector` scales u to unit 2-norm
(sum |u_j|^2 = 1, docs/physics.md §6) and turns its phase so that u^T u (no conjugate) is
real and >= 0, i.e. u_r is orthogonal to u_i and |u_r| >= |u_i|, with the
largest |component| of u_r positive.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import scipy.sparse as sp

from .._arrays import float_array, real_number
from ..errors import InvalidInput
from ..packing import Packing
from ..spectrum import census


def _dense_d(d_or_packing) -> np.ndarray:
    if isinstance(d_or_packing, Packing):
        return d_or_packing.dynamical_matrix().toarray()
    if sp.issparse(d_or_packing):
        return d_or_packing.toarray()
    d = np.asarray(d_or_packing, dtype=float)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise InvalidInput(f"D_or_packing: expected a square matrix or a Packing, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise InvalidInput("D_or_packing: matrix entries must be finite")
    return d


def canonical_eigenvector(u) -> np.ndarray:
    """u scaled to unit 2-norm with the phase that makes u^T u real and >= 0
    (Re u orthogonal to Im u, |Re u| >= |Im u|) and the largest |component| of
    Re u positive. Unique for a simple eigenvalue (unless u^T u = 0, where any
    phase is as good and the one given is kept)."""
    u = np.asarray(u, dtype=complex).ravel()
    nrm = np.linalg.norm(u)
    if not np.isfinite(nrm) or nrm == 0:
        raise InvalidInput("u: eigenvector must be finite and non-zero")
    u = u / nrm
    s = np.sum(u * u)
    if abs(s) > 1e-14:
        u = u * np.exp(-0.5j * np.angle(s))
    k = int(np.argmax(np.abs(u.real)))
    if u.real[k] < 0:
        u = -u
    return u


def _all_eigenpairs(d_or_packing):
    """Every eigenvalue of D (sorted by Re, then Im), its unit right vectors and
    the complex-pair threshold, by granstab.census (dense LAPACK)."""
    if isinstance(d_or_packing, Packing):
        source = d_or_packing
    else:
        d = _dense_d(d_or_packing)
        source = (d, np.ones(d.shape[0]))  # D itself: M = 1
    c = census(source, method="dense", vectors="all")
    return c.eigenvalues, c.vectors, c.threshold


def dominant_pair(d_or_packing, threshold: float | None = None):
    """The complex pair of D with the largest omega_i = Im sqrt(lambda), by
    dense eigendecomposition: (lambda with Im > 0, canonical eigenvector u).
    Eigenvalues with |Im lambda| <= threshold (default: the census's
    complex-pair threshold of the state) count as real. ValueError if D has no complex pair."""
    lam, vecs, thr = _all_eigenpairs(d_or_packing)
    thr = thr if threshold is None else real_number("threshold", threshold)
    cand = np.flatnonzero(lam.imag > thr)
    if cand.size == 0:
        raise InvalidInput(f"D_or_packing: D has no complex pair (|Im lambda| <= {thr:.3g} for all eigenvalues)")
    growth = np.sqrt(lam[cand].astype(complex)).imag
    k = cand[int(np.argmax(np.abs(growth)))]
    return complex(lam[k]), canonical_eigenvector(vecs[:, k])


PAIR_MODES = ("pair", "pair-swapped")
"""Kick directions in the plane of a complex pair: the paper's, and its coefficients swapped."""


def kick_direction(
    d_or_packing,
    lam=None,
    u=None,
    *,
    mode: str | int | np.ndarray = "pair",
    seed: int | None = None,
    canonical: bool = True,
) -> np.ndarray:
    """A real unit-2-norm direction of the 3N generalized velocities
    (particle order, DOF 3 i + a).

    mode "pair" (default): the paper's kick (docs/physics.md §6),
      (lr + li) u_r + (lr - li) u_i, from `lam` and its complex eigenvector `u`
      (given a member with Im lam < 0, its conjugate pair is used); if both
      are None, the pair of D with the largest omega_i (dominant_pair). With
      canonical=True (default) u is first brought to canonical_eigenvector's
      normalization; with canonical=False it is used as given (the direction
      depends on u's phase).
    mode "pair-swapped": the same with the two coefficients swapped,
      (lr - li) u_r + (lr + li) u_i (granstab's default before 0.2).
    mode "random": a normally distributed direction from `seed`, with the mean
      translation removed (mass-weighted when a Packing is given) so that the
      kick carries no momentum.
    mode k (int): the real eigenvector of D with the k-th smallest eigenvalue
      (ValueError if that eigenvalue is complex).
    mode an array of 3N reals: that vector, normalized.
    """
    if isinstance(mode, str) and mode == "random":
        return _random_direction(d_or_packing, seed)
    if isinstance(mode, np.ndarray) or (not isinstance(mode, (str, numbers.Integral)) and mode is not None):
        return _given_direction(d_or_packing, mode)
    if isinstance(mode, numbers.Integral) and not isinstance(mode, bool):
        return _real_mode_direction(d_or_packing, int(mode))
    if mode not in PAIR_MODES:
        raise InvalidInput(
            f"mode: expected one of {PAIR_MODES}, 'random', an eigenvalue index or a vector, got {mode!r}"
        )
    if lam is None and u is None:
        lam, u = dominant_pair(d_or_packing)
    elif lam is None or u is None:
        raise InvalidInput("lam, u: give both (a complex eigenvalue and its eigenvector) or neither")
    return _pair_direction(d_or_packing, lam, u, canonical, swapped=mode == "pair-swapped")


def _dofs(d_or_packing) -> int:
    return 3 * d_or_packing.n if isinstance(d_or_packing, Packing) else _shape_of(d_or_packing)


def _random_direction(d_or_packing, seed) -> np.ndarray:
    masses: np.ndarray | None
    if isinstance(d_or_packing, Packing):
        n3 = 3 * d_or_packing.n
        masses = d_or_packing.masses
    else:
        n3 = _shape_of(d_or_packing)
        masses = np.ones(n3 // 3) if n3 % 3 == 0 else None
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(n3)
    if masses is not None:  # no net momentum
        q = w.reshape(-1, 3)
        q[:, :2] -= (masses[:, None] * q[:, :2]).sum(0) / masses.sum()
    return w / np.linalg.norm(w)


def _given_direction(d_or_packing, mode) -> np.ndarray:
    w = float_array("mode", mode, (None,))
    n3 = _dofs(d_or_packing)
    if w.size != n3:
        raise InvalidInput(f"mode: expected a vector of length {n3}, got {w.size}")
    nrm = np.linalg.norm(w)
    if nrm == 0:
        raise InvalidInput("mode: the direction must be non-zero")
    return w / nrm


def _real_mode_direction(d_or_packing, mode: int) -> np.ndarray:
    lam_all, vecs, thr = _all_eigenpairs(d_or_packing)
    order = np.argsort(lam_all.real, kind="stable")
    if not 0 <= mode < order.size:
        raise InvalidInput(f"mode: index {mode} outside 0..{order.size - 1}")
    k = order[mode]
    if abs(lam_all[k].imag) > thr:
        raise InvalidInput(f"mode: eigenvalue {mode} ({lam_all[k]:.6g}) is complex; use mode='pair'")
    w = vecs[:, k].real
    w = w / np.linalg.norm(w)
    i = int(np.argmax(np.abs(w)))
    return w if w[i] > 0 else -w


def _pair_direction(d_or_packing, lam, u, canonical: bool, swapped: bool) -> np.ndarray:
    lam = complex(lam)
    if not (math.isfinite(lam.real) and math.isfinite(lam.imag)):
        raise InvalidInput(f"lam: must be finite, got {lam}")
    u = np.asarray(u, dtype=complex).ravel()
    if d_or_packing is not None:
        n3 = _dofs(d_or_packing)
        if u.size != n3:
            raise InvalidInput(f"u: expected an eigenvector of length {n3}, got {u.size}")
    if lam.imag < 0:
        lam, u = lam.conjugate(), np.conj(u)
    if lam.imag == 0:
        raise InvalidInput(f"lam: not a complex eigenvalue ({lam}); use mode=<index> for a real mode")
    if canonical:
        u = canonical_eigenvector(u)
    lr, li = lam.real, lam.imag
    a, b = (lr - li, lr + li) if swapped else (lr + li, lr - li)
    w = a * u.real + b * u.imag
    nrm = np.linalg.norm(w)
    if nrm == 0 or not np.isfinite(nrm):
        raise InvalidInput("u: the kick direction vanishes (u_r = u_i = 0?)")
    return w / nrm


def _shape_of(d) -> int:
    if d is None:
        raise InvalidInput("D_or_packing: needed to know the number of degrees of freedom")
    shape = d.shape if hasattr(d, "shape") else np.shape(d)
    if len(shape) != 2 or shape[0] != shape[1]:
        raise InvalidInput(f"D_or_packing: expected a square matrix or a Packing, got shape {tuple(shape)}")
    return int(shape[0])


KICK_NORMS = ("max", "l2")


def kick(packing: Packing, direction, amplitude: float, norm: str = "max", add: bool = False) -> np.ndarray:
    """Set the generalized velocities q' = (v_x, v_y, sigma omega) of `packing`
    to `amplitude` times `direction` (3N in particle order, or (N, 3)),
    scaled so that the chosen norm of q' equals amplitude:
    norm "max" (default): max over the 3N components |q'_k| = amplitude;
    norm "l2": sqrt(sum_k q'_k^2) = amplitude.
    Angular velocities are omega_i = q'_{3i+2} / sigma_i. With add=True the
    kick is added to the current velocities. Returns the (N, 3) kick."""
    if not isinstance(packing, Packing):
        raise InvalidInput(f"packing: expected granstab.Packing, got {type(packing).__name__}")
    n = packing.n
    w = float_array("direction", direction, (None,) * max(1, min(np.ndim(direction), 2)))  # complex refused
    if w.shape not in ((3 * n,), (n, 3)):
        raise InvalidInput(f"direction: expected {3 * n} components (or shape ({n}, 3)), got shape {w.shape}")
    w = w.reshape(n, 3)
    amplitude = real_number("amplitude", amplitude)
    if amplitude < 0:
        raise InvalidInput(f"amplitude: must be >= 0, got {amplitude}")
    if norm not in KICK_NORMS:
        raise InvalidInput(f"norm: expected one of {KICK_NORMS}, got {norm!r}")
    scale = np.abs(w).max() if norm == "max" else np.linalg.norm(w)
    if scale == 0:
        raise InvalidInput("direction: must be non-zero")
    v = amplitude * w / scale
    if add:
        v = v + packing.generalized_velocities()
    packing.set_velocities(v[:, :2], v[:, 2] / packing.radii)
    return v
