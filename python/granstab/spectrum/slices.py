"""One slice of a spectrum slicing: the eigenvalues nearest one real shift
by shift-invert, the disc in which that list is complete, and the set of
slices a slicing builds (_Slicer) with the rules that place the next shift.

The discs: slice s finds every eigenvalue with |lambda - sigma_s| < r_s
(_trust_radius) and is trusted for Re lambda within ALPHA r_s of sigma_s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import ConvergenceError
from ..linalg import ShiftInvert
from .determinant import determinant_sign
from .invariant import SchurBasis
from .krylov import _arpack_near, _block_krylov_schur
from .problem import StabilityProblem

#: a slice with trust radius rho certifies Re lambda in [sigma - ALPHA rho, sigma + ALPHA rho]
#: (the disc is at least disc_height(rho, ALPHA) = 0.6 rho high there).
ALPHA = 0.8
#: the next shift goes GAMMA * rho beyond the first uncovered point (overlap (ALPHA - GAMMA) rho).
GAMMA = 0.65


@dataclass(frozen=True, eq=False)
class Slice:
    """One shift of a slicing and what its solve certified (solve_slice)."""

    sigma: float
    radius: float  # every eigenvalue with |lambda - sigma| < radius is in lam
    lam: np.ndarray  # those eigenvalues
    solves: int
    restarts: int
    seconds: float
    sign: int | None = None  # sign det(K_r - sigma M_r) (determinant_sign), None if unknown
    solve_s: float = 0.0  # seconds in the solves (the rest of seconds - factor: orthogonalization)
    nev: int = 0  # eigenvalues asked of the solver
    alpha: float = ALPHA  # trusted for Re lambda within alpha * radius of sigma
    factor_s: float = 0.0  # seconds spent factoring
    subspace: SchurBasis | None = None  # the invariant subspace of the disc's eigenvalues (when kept)


def disc_height(radius, alpha: float = ALPHA):
    """The lowest height of a disc of `radius` over the part of its diameter
    trusted (within alpha * radius of its centre): sqrt(1 - alpha^2) radius.
    A pair with |Im lambda| below it there cannot hide outside the disc."""
    return math.sqrt(1.0 - alpha**2) * radius


def _trust_radius(lam: np.ndarray, sigma: float, converged: np.ndarray):
    """Radius of the disc in which the list is complete: all eigenvalues nearer
    than the first unconverged one are found; the disc ends in the middle of
    the last clear gap of distances before the farthest, so that an eigenvalue
    tied in distance with the farthest (its conjugate, a near-degenerate
    partner ARPACK left out) never sits on the edge."""
    d = np.abs(lam - sigma)
    o = np.argsort(d, kind="stable")
    d, lam, converged = d[o], lam[o], converged[o]
    nconv = int(np.argmin(converged)) if not converged.all() else d.size
    d, lam = d[:nconv], lam[:nconv]
    if d.size < 2:
        return 0.0, lam[:0]
    gaps = np.diff(d)
    clear = np.flatnonzero(gaps > 1e-6 * d[-1])
    if clear.size == 0:
        return 0.0, lam[:0]
    i = clear[-1]
    rho = 0.5 * (d[i] + d[i + 1])
    return float(rho), lam[: i + 1]


class _TimedOperator:
    """The shift-invert operator, timing its solves (the profile of a slicing)."""

    def __init__(self, si: ShiftInvert):
        self.si, self.seconds = si, 0.0

    def __call__(self, X):
        t = time.perf_counter()
        Y = self.si(X)
        self.seconds += time.perf_counter() - t
        return Y


def solve_slice(
    prob: StabilityProblem,
    sigma: float,
    nev: int,
    *,
    index: int = 0,
    seed: int = 0,
    factorize: Callable | None = None,
    solver: str = "krylov",
    block: int = 1,
    basis: int | None = None,
    tol: float = 1e-12,
    sign: bool = False,
    keep_basis: bool = False,
) -> Slice:
    """One slice: the nev eigenvalues nearest the real shift sigma by
    shift-invert (one sparse LU of K - sigma M), and the radius of the disc
    around sigma in which that list is complete (_trust_radius). `index`
    numbers the slices of one slicing (it seeds the start vectors, so a
    slicing is reproducible). sign: also the sign of det(K_r - sigma M_r) at
    the shift actually used (determinant_sign). keep_basis: also the
    orthonormal Schur vectors of the disc's eigenvalues (Slice.subspace; the
    Krylov-Schur solver only)."""
    W = prob.translations if prob.translations.shape[1] else None
    tol_abs = tol * (prob.norm if prob.norm > 0 else 1.0)
    t0 = time.perf_counter()
    si = prob.reduced.shift_invert(sigma, prob.norm, factorize, W, seed + index)
    det_sign = determinant_sign(si) if sign else None
    t1 = time.perf_counter()
    rng = np.random.default_rng([seed, index])
    op = _TimedOperator(si)
    if solver == "krylov":
        bas = min(prob.n_free - 1, max(2 * nev, nev + 2 * block) if basis is None else basis)
        bas = max(bas, nev + block)
        lam, ok, restarts, (V, H) = _block_krylov_schur(
            op, si.n, nev, si.shift, block=block, basis=bas, tol_abs=tol_abs, rng=rng, W=W
        )
    else:
        try:
            lam = _arpack_near(
                si, nev, rng, W, apply=op, tol=tol, ncv=min(prob.n_free - 1, 2 * nev + 1), return_eigenvectors=False
            )
        except spla.ArpackNoConvergence as exc:
            lam = np.asarray(exc.eigenvalues)
        ok = np.ones(np.size(lam), bool)
        restarts, V, H = 0, None, None
    rho, inside = _trust_radius(np.asarray(lam, complex), si.shift, np.asarray(ok, bool))
    kept = SchurBasis.of_disc(V, H, si.shift, rho) if keep_basis and V is not None and rho > 0 else None
    seconds = time.perf_counter() - t0
    return Slice(
        float(si.shift),
        rho,
        inside,
        si.solves,
        restarts,
        seconds,
        det_sign,
        op.seconds,
        int(nev),
        ALPHA,
        t1 - t0,
        kept,
    )


def _next_radius(s: Slice, count: int | None = None) -> float:
    """Predicted trust radius of the next slice to the right: `count`
    eigenvalues (default: as many as this slice found) at the density of the
    right half of this disc (the spectrum of a packing is far from uniform; a
    good guess saves fill-in shifts)."""
    right = int(np.sum(s.lam.real > s.sigma))
    if s.lam.size < 8 or right == 0:
        return s.radius
    count = s.lam.size if count is None else count
    return float(s.radius * np.clip(0.5 * count / right, 0.5, 2.0))


def _next_shift(gap: tuple[float, float], rho_est: float | None, gamma: float = GAMMA) -> float:
    """Where the next shift goes in the uncovered interval `gap`: gamma rho
    beyond its start (rho: the predicted trust radius), or its middle when it
    is narrow; its start when nothing is predicted yet."""
    x0, x1 = gap
    if rho_est is None:
        return x0
    if x1 - x0 <= 2 * gamma * rho_est:
        return 0.5 * (x0 + x1)
    return x0 + gamma * rho_est


def _height(lam: np.ndarray) -> float:
    return float(np.abs(lam.imag).max()) if lam.size else 0.0


class _Slicer:
    """The slices of one slicing, how each is solved, and their cost.
    `caller` names the slicing in its errors; alpha_max > ALPHA trusts each
    new disc as far as _trust_fraction allows (lowest_by_slicing)."""

    def __init__(
        self,
        prob: StabilityProblem,
        caller: str,
        *,
        factorize: Callable | None,
        tol: float,
        seed: int,
        block: int = 1,
        solver: str = "krylov",
        basis: int | None = None,
        progress: Callable | None = None,
        max_slices: int | None = None,
        trust: Callable[[Slice], Slice] | None = None,
        keep_basis: bool = False,
    ):
        self.prob, self.caller, self.factorize, self.tol, self.seed = prob, caller, factorize, tol, seed
        self.block, self.solver, self.basis, self.progress = block, solver, basis, progress
        self.max_slices, self.trust, self.keep_basis = max_slices, trust, keep_basis
        self.slices: list[Slice] = []
        self.runs = 0
        self.stats: dict[str, float] = dict(solves=0, restarts=0, factor_s=0.0, solve_s=0.0, other_s=0.0)

    @property
    def match_tol(self) -> float:
        """How close two slices' eigenvalues are to be one eigenvalue found
        twice: 1e3 times the solver's tolerance, at least 1e-9, of ||D||."""
        scale = self.prob.norm or 1.0
        return max(1e3 * self.tol * scale, 1e-9 * scale)

    def run(self, sigma: float, nev: int, basis: int | None = None, replace: Slice | None = None) -> Slice:
        """Solve one more slice (basis: the Krylov-Schur basis, default the
        slicer's); `replace`: a slice it supersedes."""
        if self.max_slices is not None and self.runs >= self.max_slices:
            raise ConvergenceError(f"{self.caller}: more than max_slices = {self.max_slices} shifts")
        s = solve_slice(
            self.prob,
            sigma,
            nev,
            index=self.runs,
            seed=self.seed,
            factorize=self.factorize,
            solver=self.solver,
            block=self.block,
            basis=self.basis if basis is None else basis,
            tol=self.tol,
            sign=True,
            keep_basis=self.keep_basis,
        )
        self.runs += 1
        st = self.stats
        st["solves"] += s.solves
        st["restarts"] += s.restarts
        st["factor_s"] += s.factor_s
        st["solve_s"] += s.solve_s
        st["other_s"] += s.seconds - s.factor_s - s.solve_s
        if self.trust is not None:
            s = self.trust(s)
        if replace is not None:  # by identity: slices hold arrays
            self.slices = [x for x in self.slices if x is not replace]
        self.slices.append(s)
        if self.progress is not None:
            self.progress(s)
        if s.radius <= 1e-14 * (self.prob.norm or 1.0):
            raise ConvergenceError(
                f"{self.caller}: no converged disc at sigma = {s.sigma:.6g} (nev = {nev}: too few for a "
                "cluster, or the solver did not converge)"
            )
        return s

    def uncovered(self, lo: float, hi: float) -> tuple[float, float] | None:
        """The lowest gap of [lo, hi] left by the trusted intervals, or None."""
        x = lo
        for a, b in sorted((s.sigma - s.alpha * s.radius, s.sigma + s.alpha * s.radius) for s in self.slices):
            if a > x:
                return (x, min(a, hi)) if x < hi else None
            x = max(x, b)
        return (x, hi) if x < hi else None
