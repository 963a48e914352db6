"""Shift-invert eigen-solvers on one factorization of K - sigma M: the k
eigenvalues nearest a shift with their vectors (ARPACK, eigs_near), one
eigenpair by inverse iteration (eigenvector), and the block Krylov-Schur
method the slices use (_block_krylov_schur)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from .._arrays import count, real_number
from ..errors import ConvergenceError, InvalidInput
from ..linalg import ShiftInvert
from ..records import Unpackable
from .checks import MatrixLike
from .invariant import _reorder, _schur_eigenvalues
from .problem import ProblemSource, StabilityProblem
from .vectors import _full


# ---------------------------------------------------------------- eigs_near
@dataclass(frozen=True, eq=False)
class NearResult(Unpackable):
    """What eigs_near found."""

    eigenvalues: np.ndarray  # (k,) complex, nearest the shift first
    vectors: np.ndarray  # (3N, k) complex right eigenvectors of D, unit 2-norm
    sigma: float  # the shift actually used (0 moved below, nudged if singular)


#: ARPACK's basis per wanted eigenvalue and its relative tolerance: at k = 50
#: they need 110-119 operator applications at 3N = 3e4-3e5 against 128 for
#: ncv = 2k + 1 and tol = 0, with the same eigenvalues to 1e-14
#: (benchmarks/bench_large.py).
NCV_PER_K = 1.4
ARPACK_TOL = 1e-10


def eigs_near(
    K: ProblemSource | MatrixLike,
    mass_diagonal: ArrayLike | None,
    sigma: float,
    k: int = 6,
    factorize: Callable | None = None,
    tol: float = ARPACK_TOL,
    seed: int = 0,
    *,
    ncv: int | None = None,
    maxiter: int | None = None,
    include_removed: bool = True,
) -> NearResult:
    """The k eigenvalues of D nearest the real shift sigma, with right
    eigenvectors, by ARPACK shift-invert (scipy.sparse.linalg.eigs, OPinv =
    (A - sigma)^-1 = M^1/2 (K - sigma M)^-1 M^1/2, one factorization reused by
    every ARPACK iteration). The start vector is drawn from `seed`, so repeated
    calls give identical results. tol: ARPACK's relative tolerance (0:
    machine precision).

    The two translations (when K annihilates them) are deflated exactly and
    returned as zeros with the uniform vectors; with include_removed the exact
    zeros of dropped DOFs (unit vectors) compete too. sigma = 0 is moved to
    -ZERO_SHIFT ||D|| (below the spectrum of a stable packing, so the zero modes
    are the nearest); a singular factorization is retried with sigma nudged
    (see ReducedProblem.shift_invert). Returns (eigenvalues, vectors, sigma_used), sorted by
    distance to sigma_used."""
    prob = StabilityProblem.of(K, mass_diagonal)
    sigma = real_number("sigma", sigma)
    k = count("k", k, minimum=1)
    tol = real_number("tol", tol)
    if tol < 0:
        raise InvalidInput(f"tol: must be >= 0, got {tol}")
    n_full, red, W, n_free, norm = prob.n_full, prob.reduced, prob.translations, prob.n_free, prob.norm
    if k > prob.near_limit():
        raise InvalidInput(
            f"k: {k} is too large; ARPACK can return at most {prob.near_limit()} eigenvalues of this "
            f"{n_free}-dimensional reduced problem (use dense_spectrum for the whole spectrum)"
        )
    si = red.shift_invert(sigma, norm, factorize, W, seed)
    ncv = min(n_free, max(int(NCV_PER_K * k) + 1, 20)) if ncv is None else count("ncv", ncv, minimum=1)
    options: dict[str, Any] = dict(tol=tol, which="LM", ncv=ncv, maxiter=maxiter)
    try:
        lam, vec = _arpack_near(si, k, np.random.default_rng(seed), W, **options)
    except spla.ArpackNoConvergence:
        options.update(ncv=min(n_free, 2 * ncv), maxiter=None if maxiter is None else 2 * maxiter)
        try:
            lam, vec = _arpack_near(si, k, np.random.default_rng(seed), W, **options)
        except spla.ArpackNoConvergence as exc:
            raise ConvergenceError(
                f"eigs_near: ARPACK converged {len(exc.eigenvalues)} of {k} eigenvalues near "
                f"sigma = {si.shift:.6g} (try a larger ncv or another shift)"
            ) from None
    cand_lam = [np.asarray(lam, complex)]
    cand_vec = [_full(red, n_full, vec)]
    zeros = []
    for j in range(W.shape[1]):
        zeros.append(_full(red, n_full, W[:, j])[:, None])
    if include_removed and red.zero_modes:
        # all at 0, equal in distance: no more than k of them can be among the k nearest
        removed = np.setdiff1d(np.arange(n_full), red.kept)[:k]
        E = np.zeros((n_full, removed.size), complex)
        E[removed, np.arange(removed.size)] = 1.0
        zeros.append(E)
    if zeros:
        Z = np.hstack(zeros)
        cand_lam.append(np.zeros(Z.shape[1], complex))
        cand_vec.append(Z)
    lam = np.concatenate(cand_lam)
    vec = np.hstack(cand_vec)
    order = np.lexsort((lam.imag, lam.real, np.abs(lam - si.shift)))[:k]
    return NearResult(lam[order], vec[:, order], float(si.shift))


def _arpack_near(
    si: ShiftInvert, k: int, rng: np.random.Generator, W: np.ndarray | None, apply: Callable | None = None, **options
):
    """ARPACK (scipy.sparse.linalg.eigs) on the k eigenvalues nearest si.shift,
    with OPinv = `apply` (default si itself) and a start vector from rng
    with the translations W projected out; options go to eigs."""
    n = si.n
    v0 = rng.standard_normal(n)
    if W is not None and W.shape[1]:
        v0 -= W @ (W.T @ v0)
    ident = spla.LinearOperator((n, n), matvec=lambda x: x, dtype=float)
    op = spla.LinearOperator((n, n), matvec=si if apply is None else apply, dtype=float)
    return spla.eigs(ident, k=k, sigma=si.shift, OPinv=op, v0=v0, **options)


# ---------------------------------------------------------------- eigenvector
@dataclass(frozen=True)
class EigenPair:
    """One eigenpair of D: value (refined by the two-sided Rayleigh quotient when
    the left vector is available), right vector u (D u = lambda u) and left
    vector z (z^T D = lambda z^T), both complex, unit 2-norm, in the full 3N
    space; residual = ||D u - lambda u||; condition = 1 / |z^H u| (the
    eigenvalue's condition number; it diverges at an exceptional point)."""

    value: complex
    right: np.ndarray
    left: np.ndarray | None
    residual: float
    condition: float | None
    iterations: int


def eigenvector(
    K: ProblemSource | MatrixLike,
    mass_diagonal: ArrayLike | None,
    lam: complex,
    factorize: Callable | None = None,
    *,
    tol: float = 1e-10,
    maxiter: int = 30,
    seed: int = 0,
    left: bool = True,
) -> EigenPair:
    """Right (and left) eigenvector of the isolated eigenvalue of D nearest lam,
    by inverse iteration with the fixed complex shift lam (one complex sparse
    LU; a real factorization when lam is real: a plugged-in `factorize` must
    accept complex matrices for complex lam, which the default SuperLU does).
    The left vector reuses the same LU (its transposed solve; skipped where
    the factorization has none: Factorization.transposed).
    Stops when ||D u - lambda u|| <= tol * ||D||. lam must be closer to the
    wanted eigenvalue than to any other (take it from a spectrum: the rate of
    convergence is |lambda - lam| / |lambda' - lam| per step)."""
    prob = StabilityProblem.of(K, mass_diagonal)
    lam = complex(lam)
    if not (math.isfinite(lam.real) and math.isfinite(lam.imag)):
        raise InvalidInput(f"lam: must be finite, got {lam}")
    maxiter = count("maxiter", maxiter, minimum=1)
    n_full, red, A, norm = prob.n_full, prob.reduced, prob.A, prob.norm
    scale = norm if norm > 0 else 1.0
    if red.K.shape[0] == 0:
        raise InvalidInput("eigenvector: K has no nonzero entry (every eigenvalue is an exact zero)")
    shift = lam.real if lam.imag == 0 else lam
    si = red.shift_invert(shift, norm, factorize, None, seed)
    dtype = complex if isinstance(si.shift, complex) else float
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(si.n).astype(dtype)
    w /= np.linalg.norm(w)
    y = None
    if left and si.transposed:
        y = rng.standard_normal(si.n).astype(dtype)
        y /= np.linalg.norm(y)
    value = complex(si.shift)
    res = math.inf
    it = 0
    for it in range(1, maxiter + 1):  # noqa: B007 (the count is returned)
        w = si(w)
        w /= np.linalg.norm(w)
        if y is not None:
            y = si.solve_transposed(y)
            y /= np.linalg.norm(y)
        Aw = A @ w
        if y is not None and abs(y @ w) > 0:
            value = complex((y @ Aw) / (y @ w))
        else:
            value = complex(np.vdot(w, Aw) / np.vdot(w, w))
        # residual in D-space: D u - lambda u with u = S w
        u = w / si.sq
        Du = (A @ w) / si.sq
        res = float(np.linalg.norm(Du - value * u) / np.linalg.norm(u))
        if res <= tol * scale:
            break
    right = _full(red, n_full, w)
    lvec = cond = None
    if y is not None:
        z = np.zeros(n_full, complex)
        z[red.kept] = si.sq * y
        z /= np.linalg.norm(z)
        lvec = z
        cond = float(1.0 / max(abs(np.vdot(z, right)), 1e-300))
    return EigenPair(value, right, lvec, res, cond, it)


# ---------------------------------------------------------------- slicing
def _block_krylov_schur(
    op,
    n: int,
    nev: int,
    sigma: float,
    *,
    block: int,
    basis: int,
    tol_abs: float,
    rng: np.random.Generator,
    W: np.ndarray | None = None,
    max_restarts: int = 60,
):
    """The nev eigenvalues lambda = sigma + 1/theta with the largest |theta| of
    the real operator T = op ((A - sigma)^-1), by a block Krylov-Schur method
    (block Arnoldi with classical Gram-Schmidt twice, all BLAS-3; thick restart
    by a reordered real Schur form, LAPACK trsen). A Ritz pair (theta, x)
    counts as converged when its estimated eigenvalue error
    ||T x - theta x|| / |theta|^2 <= tol_abs. Returns (lambda, converged mask,
    restarts) for every Ritz value of the final basis, nearest sigma first (the
    converged prefix often reaches well beyond nev) and the final basis and
    Rayleigh quotient (V, H) with T V = V H + residual (invariant subspaces
    of H give those of T: SchurBasis)."""
    b = block
    m_max = basis
    V = np.empty((n, m_max + b), order="F")
    G = np.zeros((m_max + b, m_max), order="F")
    X = rng.standard_normal((n, b))
    if W is not None:
        X -= W @ (W.T @ X)
    V[:, :b] = np.linalg.qr(X)[0]
    m = 0
    restarts = 0
    while True:
        while m + b <= m_max:
            _arnoldi_block(op, V, G, m, b, rng)
            m += b
        H = G[:m, :m]
        E = G[m : m + b, :m]
        theta, Yr = sla.eig(H, check_finite=False)
        Yr /= np.linalg.norm(Yr, axis=0)
        resid = np.linalg.norm(E @ Yr, axis=0)
        absth = np.abs(theta)
        err = resid / np.maximum(absth**2, 1e-300)
        order = np.lexsort((theta.imag, theta.real, -absth))
        top = order[:nev]
        conv = err <= tol_abs
        if conv[top].all() or restarts >= max_restarts:
            # every Ritz value, nearest first: the converged prefix may reach beyond nev
            o = order[absth[order] > 0]
            lam = sigma + 1.0 / theta[o]
            return lam, conv[o], restarts, (V[:, :m], H)
        restarts += 1
        # thick restart: keep the p wanted Schur vectors, conjugate pairs together
        p = min(m - b, nev + max((m_max - nev) // 2, b))
        G, m = _thick_restart(V, G, m, p, b)


def _arnoldi_block(op, V: np.ndarray, G: np.ndarray, m: int, b: int, rng: np.random.Generator) -> None:
    """One block Arnoldi step in place: V[:, m + b : m + 2b] from op(V[:, m : m + b])
    orthogonalized against V[:, : m + b] (classical Gram-Schmidt, a second pass
    only when cancellation was large), its coefficients into G."""
    n: int = V.shape[0]
    c = m + b
    Y = op(V[:, m:c])
    Vc = V[:, :c]
    y0 = np.linalg.norm(Y, axis=0)
    h = Vc.T @ Y
    Y -= Vc @ h
    ynorm = np.linalg.norm(Y, axis=0)
    if np.any(ynorm < 0.7 * y0):  # DGKS: a second pass only when cancellation was large
        h2 = Vc.T @ Y
        Y -= Vc @ h2
        h += h2
        ynorm = np.linalg.norm(Y, axis=0)
    Q, R = np.linalg.qr(Y)
    small = np.abs(np.diag(R)) <= 1e-10 * max(float(np.abs(h).max()), float(ynorm.max()), 1e-300)
    if small.any():  # (near) invariant subspace: continue with fresh random directions
        for j in np.flatnonzero(small):
            z = rng.standard_normal(n)
            for _ in range(2):
                z -= Vc @ (Vc.T @ z)
                z -= Q @ (Q.T @ z) - Q[:, j] * (Q[:, j] @ z)
            Q[:, j] = z / np.linalg.norm(z)
            R[j, :] = 0.0
    V[:, c : c + b] = Q
    G[:c, m:c] = h
    G[c : c + b, m:c] = R


def _thick_restart(V: np.ndarray, G: np.ndarray, m: int, p: int, b: int) -> tuple[np.ndarray, int]:
    """Keep the p wanted Schur vectors of H (largest |theta|; a 2 x 2 block
    is never split, so p may grow by one), with the residual block after them
    in V; returns the new coefficient matrix and basis size."""
    H, E = G[:m, :m], G[m : m + b, :m]
    T, Z = sla.schur(H, output="real", check_finite=False)
    ev = _schur_eigenvalues(T)
    pos = np.lexsort((ev.imag, ev.real, -np.abs(ev)))[:p]
    select = np.zeros(m, bool)
    select[pos] = True
    Ts, Zs, p = _reorder(T, Z, select)
    resblock = V[:, m : m + b].copy()
    V[:, :p] = V[:, :m] @ Zs[:, :p]
    V[:, p : p + b] = resblock
    Gn = np.zeros_like(G)
    Gn[:p, :p] = Ts[:p, :p]
    Gn[p : p + b, :p] = E @ Zs[:, :p]
    return Gn, p
