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
    (block Arnoldi with delayed classical Gram-Schmidt twice, all BLAS-3; thick restart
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
        _finish_cycle(V, G, m, b)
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
    """One block Arnoldi step in place, by block classical Gram-Schmidt with
    delayed reorthogonalization (DCGS2). On entry V[:, :m] is orthonormal and
    the current block Q = V[:, m : m + b] has had one pass. One product
    V[:, : m + b]^T [Q, op(Q)] gives Q's second-pass coefficients and
    op(Q)'s first-pass ones, one product V[:, : m + b] C corrects both: two
    sweeps of the basis with 2b columns per step instead of four with b (the
    skinny GEMMs are memory-bound, benchmarks/README.md). Q's correction
    enters G, so op(V[:, :c]) = V[:, : c + b] G[: c + b, :c] stays exact. On
    exit V[:, : m + b] is orthonormal and the new block V[:, m + b : m + 2b]
    has had one pass (_finish_cycle gives it its second)."""
    n: int = V.shape[0]
    c = m + b
    Vc = V[:, :c]
    Wk = np.empty((n, 2 * b), order="F")
    Wk[:, b:] = op(V[:, m:c])
    Wk[:, :b] = V[:, m:c]
    S = Vc.T @ Wk
    R2 = _second_pass(S[:, :b], m)
    if R2 is None:  # Q far from orthogonal (rare): reorthogonalize it explicitly
        _project_twice(V, G, m, b, Wk[:, b:], rng)
        return
    s, top, qy = S[:m, :b], S[:m, b:], S[m:c, b:]
    G[:m, :m] += s @ G[m:c, :m]  # op(V_m) in the corrected basis: old Q = Q'' R2 + V_m s
    G[m:c, :m] = R2 @ G[m:c, :m]
    bot = sla.solve_triangular(R2, qy - s.T @ top, trans="T", check_finite=False)  # Q''^T op(Q)
    u = sla.solve_triangular(R2, bot, check_finite=False)
    C = np.zeros((c, 2 * b), order="F")
    C[:m, :b], C[:m, b:], C[m:, b:] = s, top - s @ u, u
    Wk -= Vc @ C  # [Q - V_m s, op(Q) - V' [top; bot]] in the old basis
    R2inv = sla.solve_triangular(R2, np.eye(b), check_finite=False)
    V[:, m:c] = Wk[:, :b] @ R2inv
    # op(Q'') = (op(Q) - V' G' s) R2^-1: its coefficients on V' and its residual (one pass)
    G[:c, m:c] = (np.vstack([top, bot]) - G[:c, :m] @ s) @ R2inv
    _new_block(V, G, c, b, Wk[:, b:] @ R2inv, max(float(np.abs(G[:c, m:c]).max()), 1e-300), rng)


def _second_pass(Sq: np.ndarray, m: int) -> np.ndarray | None:
    """R2 upper triangular with R2^T R2 = (Q - V_m s)^T (Q - V_m s), s = V_m^T Q
    (Sq = V_c^T Q; Pythagoras, V_m orthonormal), or None when that Gram
    matrix is not safely positive definite."""
    s = Sq[:m]
    gram = Sq[m:] - s.T @ s
    try:
        R2 = sla.cholesky(0.5 * (gram + gram.T), lower=False, check_finite=False)
    except np.linalg.LinAlgError:
        return None
    d = np.abs(np.diag(R2))
    return R2 if d.min() > 0.5 * d.max() and d.min() > 0.5 else None


def _finish_cycle(V: np.ndarray, G: np.ndarray, m: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """The second pass of the block Q = V[:, m : m + b] (CGS twice, then QR:
    Q = Q'' R2 + V[:, :m] s), with G corrected so that op(V[:, :m]) =
    V[:, : m + b] G still holds; returns (s, R2)."""
    Vm, Q = V[:, :m], V[:, m : m + b]
    s = Vm.T @ Q
    Q1 = Q - Vm @ s
    s2 = Vm.T @ Q1
    Q1 -= Vm @ s2
    s += s2
    Q2, R2 = np.linalg.qr(Q1)
    G[:m, :m] += s @ G[m : m + b, :m]
    G[m : m + b, :m] = R2 @ G[m : m + b, :m]
    V[:, m : m + b] = Q2
    return s, R2


def _project_twice(V: np.ndarray, G: np.ndarray, m: int, b: int, Y: np.ndarray, rng: np.random.Generator) -> None:
    """The rare path of _arnoldi_block: Q reorthogonalized explicitly, then
    op(Q'') = (Y - op(V_m) s) R2^-1 from Y = op(Q) projected twice on V[:, : m + b]."""
    c = m + b
    s, R2 = _finish_cycle(V, G, m, b)
    Vc = V[:, :c]
    Z = (Y - Vc @ (G[:c, :m] @ s)) @ sla.solve_triangular(R2, np.eye(b), check_finite=False)
    h = Vc.T @ Z
    Z -= Vc @ h
    h2 = Vc.T @ Z
    Z -= Vc @ h2
    G[:c, m:c] = h + h2
    _new_block(V, G, c, b, Z, max(float(np.abs(G[:c, m:c]).max()), 1e-300), rng)


def _new_block(V: np.ndarray, G: np.ndarray, c: int, b: int, Y: np.ndarray, scale: float, rng) -> None:
    """QR of the projected residual Y into V[:, c : c + b] and G[c : c + b, c - b : c];
    (near) dependent columns (an invariant subspace) become fresh random
    directions orthogonal to V[:, : c + b]."""
    n: int = V.shape[0]
    Vc = V[:, :c]
    Q, R = np.linalg.qr(Y)
    small = np.abs(np.diag(R)) <= 1e-10 * max(scale, float(np.linalg.norm(Y, axis=0).max()), 1e-300)
    if small.any():  # continue with fresh random directions
        for j in np.flatnonzero(small):
            z = rng.standard_normal(n)
            for _ in range(2):
                z -= Vc @ (Vc.T @ z)
                z -= Q @ (Q.T @ z) - Q[:, j] * (Q[:, j] @ z)
            Q[:, j] = z / np.linalg.norm(z)
            R[j, :] = 0.0
    V[:, c : c + b] = Q
    G[c : c + b, c - b : c] = R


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
