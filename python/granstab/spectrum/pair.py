"""One pair of eigenvalues of D followed through nearby states: the probes
of event bracketing (granstab.bracketing).

A complex pair (or the two real modes that collide into one) spans a
two-dimensional invariant subspace of D, well conditioned even at the
collision where its two eigenvectors coalesce. Its 2 x 2 Rayleigh-Ritz
matrix h gives the pair's mean and its signed squared gap

    Delta = (lambda_1 - lambda_2)^2 = (h11 - h22)^2 + 4 h12 h21,

> 0 on the real side, -(2 Im lambda)^2 on the complex side.

`PairSolver` finds that subspace at a state from the block of a nearby
state (the nearest probe): shift-invert subspace iteration on the state's
own LU, the fill-reducing order computed once per event, started from the
nearby block (the pair and its neighbours), so that a few block solves
usually suffice. Where that does not converge, the probe falls back
to the same iteration on the reduced problem from a fresh block
(`subspace_pair`), then to ARPACK (`arpack_pair`).

In a crowded spectrum a third eigenvalue is often nearer the pair's mean
than one of its members, so the pair is not "the two eigenvalues nearest
the shift": `match_pair` keeps the two-dimensional invariant subspace of
the Ritz values most aligned with the reference subspace.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import SingularMatrixError
from ..linalg import metis_order, static_lu, superlu
from .krylov import eigs_near
from .problem import StabilityProblem

#: residual ||D Y - Y h|| / ||h|| at which a pair's subspace is accepted:
#: Delta's error is of its order times the pair's scale, and near gamma_c
#: Delta itself is ~ precision times its slope.
PAIR_TOL = 1e-12
#: a residual above this after every iteration sends the probe to the fallbacks.
PAIR_ACCEPT = 1e-9


@dataclass(frozen=True, eq=False)
class PairEstimate:
    """The pair at one state: mean, signed squared gap, its orthonormal basis
    in the full space (n x 2), the residual, the LU solves spent, and how it
    was found ("davidson", "subspace" or "arpack")."""

    mean: float
    gap2: float
    basis: np.ndarray
    residual: float
    solves: int
    method: str
    context: np.ndarray | None = None  # (n, k) orthonormal: the basis, then the rest of the converged block


def _converged(res: float, best: float) -> bool:
    """Below PAIR_TOL, or below PAIR_ACCEPT and no longer falling below the
    best so far (the rounding floor of the LU's solves, 1e-13 .. 3e-12 at
    N = 500, is reached; past it the residual wanders and may rise)."""
    return res < PAIR_TOL or (res < PAIR_ACCEPT and res > 0.5 * best)


def signed_gap(h: np.ndarray) -> float:
    """(lambda_1 - lambda_2)^2 of the 2 x 2 matrix h."""
    return float((h[0, 0] - h[1, 1]) ** 2 + 4.0 * h[0, 1] * h[1, 0])


def match_pair(H: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The pair among the Ritz values of H (b x b, b >= 2): the invariant
    subspace of the Ritz value(s) whose eigenvectors lie most in the
    reference subspace `ref` (b x 2, in H's coordinates): a complex Ritz pair,
    or the two best real Ritz values. Its basis is the null space of the real
    quadratic (H - w_a)(H - w_b), which stays well conditioned where the two
    eigenvectors coalesce and eigenvectors would not. Returns it (b x 2,
    orthonormal columns)."""
    w, v = np.linalg.eig(H)
    q, _ = np.linalg.qr(ref)
    score = np.linalg.norm(q.conj().T @ v, axis=0) / np.maximum(np.linalg.norm(v, axis=0), 1e-300)
    order = np.argsort(-score, kind="stable")
    first = int(order[0])
    if w[first].imag != 0:
        trace, det = 2.0 * w[first].real, abs(w[first]) ** 2
    else:
        second = next(int(a) for a in order[1:] if w[a].imag == 0) if np.any(w[order[1:]].imag == 0) else first
        trace, det = w[first].real + w[second].real, w[first].real * w[second].real
    quad = H @ H - trace * H + det * np.eye(H.shape[0])
    return np.linalg.svd(quad)[2][-2:].T


def _orthonormal_extension(X: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Orthonormal columns spanning the part of T outside span(X) (X orthonormal),
    by two passes of Gram-Schmidt against X; directions that vanish are dropped."""
    for _ in range(2):
        T = T - X @ (X.T @ T)
    q, r = np.linalg.qr(T)
    keep = np.abs(np.diag(r)) > 1e-10 * max(float(np.abs(np.diag(r)).max(initial=0.0)), 1e-300)
    return q[:, keep]


class PairSolver:
    """The pair at the states of one event (one AQS step, one pair).

    At each state: one LU of K - sigma M (sigma: the pair's Re lambda at the
    nearest probe) on a METIS order computed once per solver (the pattern
    changes only with the contact list, and any order stays valid), and
    shift-invert subspace iteration of a block of `block` vectors started
    from the nearest probe's block (the pair first, then its neighbours, so
    that two to four block solves usually suffice) to the `block`
    eigenvalues nearest sigma; the pair is the two-dimensional invariant
    subspace of the Ritz values nearest the start (match_pair). Full 3N
    coordinates: an empty DOF or a translation is an eigenvalue 0, far from
    sigma, and adds nothing to the block.

    Measured and dropped (benchmarks/README.md, "bench_step.py"): reusing
    the LU of a nearby probe as a Davidson preconditioner. K changes by
    ~60 x the strain distance (relative, Hertz stiffness ~ delta^1/2 of
    small overlaps), so even 1e-9 away the start residual is ~1e-7 and the
    corrections stall."""

    #: iterations before the fallbacks. More would save some of them late in a
    #: run (15 % of a crowded step's probes need more than 12), but a block
    #: iterated that long drifts to the eigenvalues nearest sigma: with 20, 15
    #: of the 431 events of the first 15 steps at N = 500 followed another pair
    #: (gamma_c moved by up to 7.4e-5) and 5 more lost their fits, where the
    #: fallbacks (a fresh block, then ARPACK with an overlap test) keep the pair
    #: (benchmarks/README.md, "bench_step.py")
    ITERATIONS = 12

    def __init__(self, K_pattern: sp.spmatrix, block: int = 6, iterations: int = ITERATIONS):
        self.block, self.iterations = block, iterations
        self.order = metis_order(K_pattern)

    def solve(
        self, K: sp.spmatrix, mass: np.ndarray, sigma: float, norm: float, start: np.ndarray, context=None
    ) -> PairEstimate | None:
        """The pair of D = M^-1 K near the real shift sigma from the pair's
        subspace `start` (n x 2) and the rest of a nearby block `context`
        (n x k, pair first) at a nearby state; None when it does not converge
        or the shift is singular (the caller falls back)."""
        sigma = sigma if abs(sigma) > 1e-9 * norm else -1e-9 * norm
        try:  # static pivots, no probe of the LU: the pair's residual below checks the result itself
            lu = static_lu(sp.csr_matrix(K - sigma * sp.diags(mass)), self.order)
        except SingularMatrixError:
            return None
        found = _iterate(lu, K, mass, self._start(start, context, K.shape[0]), self.iterations)
        if found is None:
            return None
        res, y, h, x, solves = found
        context = np.column_stack([y, _orthonormal_extension(y, x)])
        return PairEstimate(0.5 * (h[0, 0] + h[1, 1]), signed_gap(h), y, res, solves, "subspace", context)

    def _start(self, start, context, n) -> np.ndarray:
        """The start block: `start`, the rest of `context`, pseudo-random columns to fill."""
        ref, _ = np.linalg.qr(start)
        cols = [ref]
        if context is not None and context.shape[1] > 2:
            cols.append(context[:, 2 : self.block])
        have = sum(c.shape[1] for c in cols)
        if have < self.block:
            cols.append(np.random.default_rng(0).standard_normal((n, self.block - have)))
        return np.linalg.qr(np.column_stack(cols))[0]


def _iterate(lu, K: sp.spmatrix, mass: np.ndarray, x: np.ndarray, iterations: int):
    """Shift-invert subspace iteration of the orthonormal block x (its first two
    columns the pair's reference) with the LU of K - sigma M, until the pair's
    residual converges: the best iterate's (residual, basis, h, block) and the
    solves spent, or None."""
    ref = x[:, :2]
    best: tuple = (math.inf,)
    solves = 0
    for _ in range(iterations):
        z = lu.solve(mass[:, None] * x)
        if not np.all(np.isfinite(z)):  # a pivot too small for static pivoting: the fallbacks take over
            break
        x, _ = np.linalg.qr(z)
        solves += x.shape[1]
        dx = (K @ x) / mass[:, None]
        res, y, h = _pair_of(x, dx, ref)
        done = _converged(res, best[0])
        if res < best[0]:
            best = (res, y, h, x)
        if done:
            break
    return (*best, solves) if best[0] < PAIR_ACCEPT else None


def _pair_of(x: np.ndarray, dx: np.ndarray, ref: np.ndarray):
    """(residual ||D y - y h|| / ||h||, basis y, 2 x 2 matrix h) of the pair in span(x), dx = D x."""
    H = x.T @ dx
    c = match_pair(H, x.T @ ref)
    h = c.T @ H @ c
    return float(np.linalg.norm(dx @ c - x @ (c @ h)) / max(float(np.linalg.norm(h)), 1e-300)), x @ c, h


def subspace_pair(prob: StabilityProblem, sigma: float, start: np.ndarray, iterations: int = 12, block: int = 6):
    """The pair by block subspace iteration with (D - sigma)^-1 on the
    problem's own LU, from `start` (n_full x 2) and block - 2 fixed
    pseudo-random vectors: converges in a few solves to the `block`
    eigenvalues nearest sigma; the pair is the subspace among them nearest
    `start`. None when it does not converge (or the shift is singular)."""
    live, kr, m = prob.reduced.kept, prob.reduced.K, prob.reduced.mass
    norm = prob.norm
    sigma = sigma if abs(sigma) > 1e-9 * norm else -1e-9 * norm
    ref, _ = np.linalg.qr(start[live])
    extra = np.random.default_rng(0).standard_normal((live.size, max(0, min(block, live.size) - 2)))
    x, _ = np.linalg.qr(np.column_stack([ref, extra]))
    try:
        lu = superlu((kr - sigma * sp.diags(m)).tocsc())
    except SingularMatrixError:
        return None
    found = _iterate(lu, kr, m, x, iterations)
    if found is None:
        return None
    res, y, h, _, solves = found
    full = np.zeros((prob.n_full, 2))
    full[live] = y
    return PairEstimate(0.5 * (h[0, 0] + h[1, 1]), signed_gap(h), full, res, solves, "subspace")


def arpack_pair(prob: StabilityProblem, lam_ref: complex, start: np.ndarray, threshold: float) -> PairEstimate:
    """Last resort: the eigenvalues of D nearest Re lam_ref by ARPACK
    shift-invert; the pair is the complex one that overlaps `start` best
    (score > 0.3), else the two real eigenvalues nearest Re lam_ref (nan
    when there are fewer than two)."""
    near = eigs_near(prob, None, lam_ref.real, min(8, prob.near_limit()))
    lam, vec = near.eigenvalues, near.vectors
    q, _ = np.linalg.qr(start)
    best, score = None, 0.3
    for a in range(lam.size):
        if lam[a].imag > threshold:
            u = vec[:, a] / np.linalg.norm(vec[:, a])
            s_ = float(np.linalg.norm(q.T @ np.column_stack([u.real, u.imag]), 2))
            if s_ > score:
                best, score = a, s_
    if best is not None:
        u = vec[:, best]
        basis, _ = np.linalg.qr(np.column_stack([u.real, u.imag]))
        return PairEstimate(lam[best].real, -((2.0 * lam[best].imag) ** 2), basis, 0.0, 0, "arpack")
    real = lam[np.abs(lam.imag) <= threshold].real
    if real.size < 2:
        return PairEstimate(lam_ref.real, math.nan, start, math.inf, 0, "arpack")
    two = real[np.argsort(np.abs(real - lam_ref.real))[:2]]
    return PairEstimate(float(two.mean()), float((two[0] - two[1]) ** 2), start, 0.0, 0, "arpack")
