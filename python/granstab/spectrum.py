"""Spectrum of the stability matrix D = M^-1 K (SPEC §4, §6; paper §III, §V.B).

D is real and, with friction, non-symmetric: its eigenvalues lambda are real or
come in complex-conjugate pairs, and a pair lambda_r +- i lambda_i is an
oscillatory instability growing at omega_i = Im sqrt(lambda).

Everything here works on the *reduced* problem (reduce_problem): the degrees
of freedom whose row and column of K are both empty (rattlers, the free spins
of a frictionless scene) are exact zero modes and are dropped; eigenvalues and
vectors are reported in the full 3N space again. The solvers use the
similarity transform A = M^-1/2 K M^-1/2 = M^1/2 D M^-1/2 (the same
eigenvalues; right vectors u = M^-1/2 w): A is symmetric when K is, which keeps
frictionless spectra real and makes the two translations (exact zero modes of
K, both left and right, by translation invariance and Newton's third law)
orthogonal null vectors that can be deflated exactly.

Solvers:
  dense_spectrum   LAPACK eigenvalues of the whole reduced D (small N).
  eigs_near        ARPACK shift-invert: the k eigenvalues nearest a real shift.
  eigenvector      one right (and left) eigenvector by inverse iteration.
  slice_spectrum   the whole spectrum (or a band of Re lambda) by spectrum
                   slicing: many real shifts, one sparse LU each.

Sparse LU: any `factorize(A) -> object with .solve(b)` can be plugged in; the
default is SuperLU with the minimum-degree ordering of A^T + A and (nearly)
diagonal pivoting (see `superlu`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

EPS = float(np.finfo(float).eps)

#: c in the rounding term c * eps * ||D|| of complex_threshold: LAPACK's
#: backward error is a modest multiple of eps ||D|| (a low-degree polynomial of
#: the dimension in the worst case, far less in practice).
ROUNDING_CONSTANT = 100.0
#: factor between the estimated size of a spurious imaginary part and the threshold.
SAFETY = 10.0
#: sigma = 0 (singular K: translations) is moved to -ZERO_SHIFT * ||D||.
ZERO_SHIFT = 1e-8
#: a factorization reported singular is retried at sigma - SINGULAR_NUDGE * 10^a * ||D||, a = 0, 1, 2.
SINGULAR_NUDGE = 1e-8
#: relative backward error of a sparse solve above which one step of iterative refinement is added.
REFINE_ABOVE = 1e-10


class SliceIncompleteWarning(RuntimeWarning):
    """slice_spectrum could not verify that it found every eigenvalue."""


# ---------------------------------------------------------------- input checks
def _check_matrix(K) -> sp.csr_matrix:
    if sp.issparse(K):
        if np.iscomplexobj(K.data if hasattr(K, "data") else np.zeros(0)):
            raise ValueError("K: must be real")
        K = sp.csr_matrix(K, dtype=float)
    else:
        a = np.asarray(K)
        if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
            raise ValueError(f"K: expected a real matrix, got dtype {a.dtype}")
        if np.iscomplexobj(a):
            raise ValueError("K: must be real")
        if a.ndim != 2:
            raise ValueError(f"K: expected a 2-D matrix, got shape {a.shape}")
        K = sp.csr_matrix(a.astype(float))
    if K.shape[0] != K.shape[1]:
        raise ValueError(f"K: must be square, got shape {K.shape}")
    if K.shape[0] == 0:
        raise ValueError("K: empty matrix")
    if not np.all(np.isfinite(K.data)):
        bad = np.flatnonzero(~np.isfinite(K.data))[0]
        row = int(np.searchsorted(K.indptr, bad, side="right") - 1)
        raise ValueError(f"K: contains NaN or infinite entries (first in row {row})")
    return K


def _check_mass(mass_diagonal, n: int) -> np.ndarray:
    m = np.asarray(mass_diagonal)
    if not np.issubdtype(m.dtype, np.number) or np.iscomplexobj(m):
        raise ValueError(f"mass_diagonal: expected real numbers, got dtype {m.dtype}")
    m = m.astype(float)
    if m.shape != (n,):
        raise ValueError(f"mass_diagonal: expected shape ({n},) to match K, got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"mass_diagonal: contains NaN or infinite entries (first at {int(np.argmax(~np.isfinite(m)))})")
    if np.any(m <= 0):
        raise ValueError(f"mass_diagonal: must be positive (entry {int(np.argmax(m <= 0))} is {m[m <= 0][0]})")
    return m


def _check_problem(K, mass_diagonal):
    K = _check_matrix(K)
    return K, _check_mass(mass_diagonal, K.shape[0])


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value}")
    return value


def _count(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value}")
    return int(value)


def mass_vector(packing) -> np.ndarray:
    """Diagonal of M in the particle-interleaved order: (m_i, m_i, I0 m_i) (SPEC §4)."""
    m = packing.masses
    return np.column_stack([m, m, packing.model.I0 * m]).ravel()


def _is_packing(obj) -> bool:
    from .packing import Packing

    return isinstance(obj, Packing)


def force_scale(packing) -> float:
    """Typical contact force (median |F_n| of touching contacts): the scale a
    residual force is measured against in complex_threshold."""
    fn = packing.contact_table()["fn"]
    fn = fn[fn > 0]
    return float(np.median(fn)) if fn.size else 1.0


_force_scale = force_scale


def dynamical_norm1(K, mass_diagonal) -> float:
    """||M^-1 K||_1 (largest column sum), the cheap norm of D used for the
    complex-pair threshold of partial spectra."""
    return float((abs(K).T @ (1.0 / np.asarray(mass_diagonal))).max()) if K.nnz else 0.0


# --------------------------------------------------------------- the reduction
class ReducedProblem(NamedTuple):
    K: sp.csr_matrix          # K restricted to the kept DOFs
    mass: np.ndarray          # M diagonal of the kept DOFs
    kept: np.ndarray          # indices (into 3N) of the kept DOFs
    zero_modes: int           # number of DOFs dropped (each an exact zero mode)


def reduce_problem(K, mass_diagonal) -> ReducedProblem:
    """Drop every DOF whose row and column of K are both empty (no nonzero
    entry): rattlers and frictionless rotations. Each such DOF j is an exact
    eigenvector e_j of D with eigenvalue 0, decoupled from the rest, so the
    spectrum of D is that of the reduced D plus `zero_modes` zeros.
    Returns (K_reduced, mass_reduced, kept, zero_modes)."""
    K, m = _check_problem(K, mass_diagonal)
    K = K.copy()
    K.eliminate_zeros()
    n = K.shape[0]
    rows = np.diff(K.indptr) > 0
    cols = np.bincount(K.indices, minlength=n) > 0
    keep = rows | cols
    kept = np.flatnonzero(keep)
    Kr = K[kept][:, kept].tocsr() if kept.size < n else K
    return ReducedProblem(Kr, m[kept], kept, int(n - kept.size))


def _scaled(red: ReducedProblem):
    """A = S K S with S = M^-1/2 (sparse), and s = diag(S)."""
    s = 1.0 / np.sqrt(red.mass)
    A = sp.diags(s) @ red.K @ sp.diags(s)
    return A.tocsr(), s


def _bounds(A: sp.csr_matrix):
    """(2-norm bound sqrt(||A||_1 ||A||_inf), Gershgorin interval of Re lambda)."""
    absA = abs(A)
    rows = np.asarray(absA.sum(axis=1)).ravel()
    cols = np.asarray(absA.sum(axis=0)).ravel()
    d = A.diagonal()
    radius = rows - np.abs(d)
    norm = math.sqrt(float(rows.max()) * float(cols.max())) if A.nnz else 0.0
    if A.shape[0] == 0:
        return norm, 0.0, 0.0
    return norm, float(np.min(d - radius)), float(np.max(d + radius))


def _translations(red: ReducedProblem, n_full: int) -> np.ndarray:
    """Orthonormal null vectors of A from the uniform translations (x and y
    columns of the particle-interleaved order), kept only when K annihilates
    them from both sides (to rounding). Shape (n_reduced, t), t <= 2."""
    if n_full % 3 or red.K.shape[0] == 0:
        return np.zeros((red.K.shape[0], 0))
    scale = float(abs(red.K).sum(axis=1).max()) or 1.0
    out = []
    for a in (0, 1):
        t = (red.kept % 3 == a).astype(float)
        if not t.any():
            continue
        if (np.abs(red.K @ t).max() <= 1e-10 * scale and np.abs(red.K.T @ t).max() <= 1e-10 * scale):
            w = np.sqrt(red.mass) * t
            out.append(w / np.linalg.norm(w))
    return np.column_stack(out) if out else np.zeros((red.K.shape[0], 0))


# ---------------------------------------------------------------- threshold
def complex_threshold(norm_D: float, max_force: float = 0.0, force_scale: float | None = None, *,
                      accuracy: float = 0.0, safety: float = SAFETY, rounding: float = ROUNDING_CONSTANT) -> float:
    """|Im lambda| above which an eigenvalue counts as a member of a genuine
    complex pair:

        tau = safety * ||D|| * ( max(rounding * eps, accuracy) + max_force / force_scale )

    Derivation. A computed spectrum is the exact spectrum of a perturbed matrix
    D + E, and an eigenvalue moves by about kappa ||E|| (kappa its condition
    number, 1 for normal matrices): a real eigenvalue can acquire an imaginary
    part only of that size (two real eigenvalues closer than ||E|| may collide
    into a spurious pair with |Im| <~ ||E||). Two sources of E:
      (a) rounding: LAPACK's QR algorithm is backward stable, ||E|| = c eps ||D||
          with c a modest function of the dimension (`rounding`, 100); an
          iterative solver converged to a relative eigenvalue accuracy
          `accuracy` contributes accuracy * ||D|| instead when that is larger.
      (b) the residual force: the state is an equilibrium only to max|f|. The
          exact equilibrium nearby differs by a displacement that changes the
          contact forces by about max|f|, i.e. each contact's force and
          stiffness by the relative amount max|f| / F (F the typical contact
          force, e.g. the median |F_n|; Hertz stiffness ~ F^(1/3) changes even
          less). So the D of the exact equilibrium differs from ours by about
          (max_force / force_scale) ||D||.
    The sum of both is the size of a spurious |Im|; `safety` (10) covers the
    order-one factors (kappa of the modes involved, the ratio of a contact's
    stiffness change to its force change, norm estimates). Near an exceptional
    point (a pair being born, §III.C) kappa diverges and |Im| grows as the
    square root of the perturbation: there the classification of a pair with
    |Im| within about sqrt(tau ||D||) is intrinsically uncertain.

    norm_D: a bound of ||D||_2 (the solvers use sqrt(||A||_1 ||A||_inf) of the
    scaled matrix); max_force: max_i |f_i| of the state (0 to ignore);
    force_scale: the typical contact force (required when max_force > 0).
    Monotone: increasing in norm_D and max_force, decreasing in force_scale.
    """
    norm_D = _real("norm_D", norm_D)
    max_force = _real("max_force", max_force)
    accuracy = _real("accuracy", accuracy)
    safety = _real("safety", safety)
    rounding = _real("rounding", rounding)
    if norm_D < 0 or max_force < 0 or accuracy < 0 or safety <= 0 or rounding < 0:
        raise ValueError("complex_threshold: norm_D, max_force, accuracy and rounding must be >= 0, safety > 0")
    if force_scale is None:
        if max_force > 0:
            raise ValueError("force_scale: required when max_force > 0 (e.g. the median contact force)")
        relative_force = 0.0
    else:
        force_scale = _real("force_scale", force_scale)
        if force_scale <= 0:
            raise ValueError(f"force_scale: must be positive, got {force_scale}")
        relative_force = max_force / force_scale
    return safety * norm_D * (max(rounding * EPS, accuracy) + relative_force)


# ---------------------------------------------------------------- the result
@dataclass(frozen=True)
class Spectrum:
    """Eigenvalues of D (complex, sorted by Re then Im).

    threshold: |Im| above which an eigenvalue is a member of a complex pair
      (complex_threshold); method: "dense" or "slice"; band: (lo, hi), the
      interval of Re lambda in which the list is complete ((-inf, inf): the
      whole spectrum); zero_modes: exact zeros from DOFs with empty rows and
      columns (included in eigenvalues); info: solver details.
    """

    eigenvalues: np.ndarray
    threshold: float
    method: str
    band: tuple
    zero_modes: int
    info: dict = field(default_factory=dict, compare=False)

    def __len__(self) -> int:
        return int(self.eigenvalues.size)

    def pairs(self) -> np.ndarray:
        """The member with Im > threshold of each complex pair, sorted by Re."""
        lam = self.eigenvalues
        c = lam[lam.imag > self.threshold]
        return c[np.lexsort((c.imag, c.real))]

    def growth_rates(self) -> np.ndarray:
        """omega_i = Im sqrt(lambda) of each pair (same order as pairs())."""
        return np.sqrt(self.pairs().astype(complex)).imag

    @property
    def complete(self) -> bool:
        return bool(self.info.get("complete", True))


def _sorted(lam: np.ndarray) -> np.ndarray:
    lam = np.asarray(lam, dtype=complex)
    return lam[np.lexsort((lam.imag, lam.real))]


# ---------------------------------------------------------------- dense
def _unpack(packing_or_matrices, max_force, force_scale):
    if _is_packing(packing_or_matrices):
        p = packing_or_matrices
        K, m = p.stiffness_matrix(), mass_vector(p)
        if max_force is None:
            max_force = p.max_force()
        if force_scale is None:
            force_scale = _force_scale(p)
    else:
        try:
            K, m = packing_or_matrices
        except (TypeError, ValueError):
            raise ValueError("packing_or_matrices: expected a Packing or a pair (K, mass_diagonal)") from None
        max_force = 0.0 if max_force is None else max_force
    return K, m, max_force, force_scale


def dense_spectrum(packing_or_matrices, *, max_force: float | None = None, force_scale: float | None = None,
                   safety: float = SAFETY) -> Spectrum:
    """All eigenvalues of D by LAPACK (no eigenvectors): the reduced problem's
    dense A = M^-1/2 K M^-1/2 (similar to D) through scipy.linalg.eigvals,
    plus the removed exact zeros. O((3N)^3): small packings only.

    packing_or_matrices: a Packing (its max_force and median contact force set
    the threshold) or (K, mass_diagonal) (threshold from rounding only, unless
    max_force and force_scale are given)."""
    K, m, max_force, force_scale = _unpack(packing_or_matrices, max_force, force_scale)
    red = reduce_problem(K, m)
    A, _ = _scaled(red)
    norm, _, _ = _bounds(A)
    if A.shape[0]:
        a = A.toarray()
        lam = sla.eigvals(a, check_finite=False, overwrite_a=True)
    else:
        lam = np.zeros(0, complex)
    lam = np.concatenate([lam, np.zeros(red.zero_modes)])
    tau = complex_threshold(norm, max_force, force_scale, safety=safety)
    return Spectrum(_sorted(lam), tau, "dense", (-math.inf, math.inf), red.zero_modes,
                    dict(norm_bound=norm, dimension=int(K.shape[0]), reduced_dimension=int(A.shape[0]),
                         complete=True))


# ---------------------------------------------------------------- factorization
def superlu(A, diag_pivot_thresh: float = 0.0):
    """Default sparse LU: SuperLU with the minimum-degree ordering of A^T + A,
    symmetric mode and diagonal pivots. The structure of K - sigma M is
    symmetric, so this keeps the fill of a symmetric factorization (8 nnz(A)
    at 3N = 3e4 and 12 at 3e5, against 25 for COLAMD at 3e4). Row pivoting
    wrecks that ordering: plain `splu(A, permc_spec="MMD_AT_PLUS_A")`
    (threshold 1) ran for more than 14 minutes and 1.6 GB at 3N = 3e4, and
    even a threshold of 1e-6 took 17 GB at 3N = 3e5. Without pivoting the
    backward error is ~1e-12 instead of 1e-16: _ShiftInvert measures it with
    a probe and adds iterative refinement (or falls back to `superlu_pivoting`)
    when needed. Works for real and complex A."""
    return spla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=diag_pivot_thresh,
                     options=dict(SymmetricMode=True))


def superlu_pivoting(A):
    """SuperLU with COLAMD and partial pivoting: robust, 3x the fill; the
    fallback of the default when its probe shows a poor backward error."""
    return spla.splu(sp.csc_matrix(A), permc_spec="COLAMD")


FAER_FROM = 100_000
"""Reduced dimension from which real shifts are factored by faer (COLAMD)
instead of SuperLU: at 3N = 3e5 faer takes 13 s against 325 s for SuperLU in
symmetric mode; at 3e4 the two are even (benchmarks/bench_lu.py)."""


def default_factorize(n: int) -> Callable:
    """The sparse LU for an n x n shifted matrix (real shifts)."""
    if n >= FAER_FROM:
        from .linalg import factorize
        return lambda a: factorize(a, method="faer")
    return superlu


def _is_singular_error(exc: Exception) -> bool:
    return isinstance(exc, (ZeroDivisionError, FloatingPointError)) or "singular" in str(exc).lower()


class _ShiftInvert:
    """Applies (A - shift)^-1, A = S K S, through one factorization of
    C = K - shift M: (A - shift)^-1 x = M^1/2 C^-1 M^1/2 x. Optionally projects
    out the translation null space W (P = 1 - W W^T commutes with A).

    shift = 0 is moved to -ZERO_SHIFT * norm; a factorization reported
    singular (or one whose probe solve is not finite) is retried at
    shift - SINGULAR_NUDGE * 10^a * norm, a = 0, 1, 2. After factorization a
    random probe measures the backward error; above REFINE_ABOVE every solve
    gets one step of iterative refinement."""

    def __init__(self, red: ReducedProblem, shift, norm: float, factorize: Callable | None = None,
                 W: np.ndarray | None = None, seed: int = 0):
        self.K = red.K.tocsc()
        self.mass = red.mass
        self.sq = np.sqrt(red.mass)
        self.n = self.K.shape[0]
        self.W = W if W is not None and W.shape[1] else None
        self.factorize = default_factorize(self.n) if factorize is None else factorize
        scale = norm if norm > 0 else 1.0
        if shift == 0:
            shift = -ZERO_SHIFT * scale
        self.requested = shift
        rng = np.random.default_rng(seed + 7919)
        probe = rng.standard_normal(self.n)
        last = None
        for attempt in range(4):
            s = shift if attempt == 0 else shift - SINGULAR_NUDGE * 10.0 ** (attempt - 1) * scale
            C = (self.K - s * sp.diags(self.mass)).tocsc()
            try:
                with np.errstate(all="ignore"):
                    fac = self.factorize(C)
                    x = fac.solve(probe.astype(C.dtype))
                if not np.all(np.isfinite(x)):
                    raise ZeroDivisionError("factorization has a zero pivot (non-finite solve)")
            except Exception as exc:  # noqa: BLE001 - only singularity is retried
                if not _is_singular_error(exc):
                    raise
                last = exc
                continue
            self.shift, self.C, self.fac, self.attempts = s, C, fac, attempt
            anorm = float(abs(C).sum(axis=1).max())

            def backward(x_):
                r = probe - C @ x_
                return float(np.abs(r).max() / (anorm * np.abs(x_).max() + np.abs(probe).max()))

            self.backward_error = backward(x)
            self.refine = self.backward_error > REFINE_ABOVE
            if self.refine:
                refined = backward(x + fac.solve(probe - C @ x))
                if refined > 1e3 * REFINE_ABOVE and self.factorize is superlu:
                    self.fac = superlu_pivoting(C)   # tiny pivots: pivot by rows after all
                    self.backward_error = backward(self.fac.solve(probe.astype(C.dtype)))
                    self.refine = self.backward_error > REFINE_ABOVE
            self.solves = 0
            return
        raise np.linalg.LinAlgError(f"K - sigma M is singular at sigma = {shift!r} and after 3 nudges: {last}")

    def _csolve(self, b):
        x = self.fac.solve(b)
        if self.refine:
            x = x + self.fac.solve(b - self.C @ x)
        return x

    def __call__(self, X):
        """(A - shift)^-1 X, X of shape (n,) or (n, b)."""
        sq = self.sq if X.ndim == 1 else self.sq[:, None]
        if self.W is not None:
            X = X - self.W @ (self.W.T @ X)
        Y = sq * self._csolve(np.ascontiguousarray(sq * X) if X.ndim == 1 else np.asfortranarray(sq * X))
        self.solves += 1 if X.ndim == 1 else X.shape[1]
        if self.W is not None:
            Y = Y - self.W @ (self.W.T @ Y)
        return Y

    def solve_transposed(self, X):
        """(A - shift)^-T X (left vectors); needs a factorization with solve(b, trans='T')."""
        x = self.fac.solve(self.sq * X, trans="T")
        return self.sq * x


def _operator(si: _ShiftInvert, dtype) -> spla.LinearOperator:
    return spla.LinearOperator((si.n, si.n), matvec=si, matmat=si, dtype=dtype)


def _normalize_columns(U: np.ndarray) -> np.ndarray:
    """Unit 2-norm, phase: the largest-magnitude entry real and positive."""
    U = np.asarray(U, dtype=complex)
    single = U.ndim == 1
    U = U[:, None] if single else U
    idx = np.argmax(np.abs(U), axis=0)
    ph = U[idx, np.arange(U.shape[1])]
    ph = np.where(np.abs(ph) > 0, ph / np.abs(ph), 1.0)
    U = U / ph
    U = U / np.linalg.norm(U, axis=0)
    return U[:, 0] if single else U


def _full(red: ReducedProblem, n_full: int, W_red: np.ndarray) -> np.ndarray:
    """Reduced vectors (scaled space) -> unit vectors of D in the full 3N space."""
    U = np.zeros((n_full,) + W_red.shape[1:], dtype=complex)
    s = 1.0 / np.sqrt(red.mass)
    U[red.kept] = (s[:, None] * W_red) if W_red.ndim == 2 else s * W_red
    return _normalize_columns(U)


# ---------------------------------------------------------------- eigs_near
class NearResult(NamedTuple):
    eigenvalues: np.ndarray   # (k,) complex, nearest the shift first
    vectors: np.ndarray       # (3N, k) complex right eigenvectors of D, unit 2-norm
    sigma: float              # the shift actually used (0 moved below, nudged if singular)


def eigs_near(K, mass_diagonal, sigma: float, k: int = 6, factorize: Callable | None = None, tol: float = 0.0,
              seed: int = 0, *, ncv: int | None = None, maxiter: int | None = None,
              include_removed: bool = True) -> NearResult:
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
    (see _ShiftInvert). Returns (eigenvalues, vectors, sigma_used), sorted by
    distance to sigma_used."""
    K, m = _check_problem(K, mass_diagonal)
    sigma = _real("sigma", sigma)
    k = _count("k", k)
    tol = _real("tol", tol)
    if tol < 0:
        raise ValueError(f"tol: must be >= 0, got {tol}")
    n_full = K.shape[0]
    red = reduce_problem(K, m)
    W = _translations(red, n_full)
    n_free = red.K.shape[0] - W.shape[1]
    if k > n_free - 2:
        raise ValueError(f"k: {k} is too large; ARPACK can return at most {max(n_free - 2, 0)} eigenvalues of this "
                         f"{n_free}-dimensional reduced problem (use dense_spectrum for the whole spectrum)")
    A, _ = _scaled(red)
    norm, _, _ = _bounds(A)
    si = _ShiftInvert(red, sigma, norm, factorize, W, seed)
    n = si.n
    rng = np.random.default_rng(seed)
    v0 = rng.standard_normal(n)
    if W.shape[1]:
        v0 -= W @ (W.T @ v0)
    ncv = min(n_free, max(2 * k + 1, 20)) if ncv is None else _count("ncv", ncv)
    ident = spla.LinearOperator((n, n), matvec=lambda x: x, dtype=float)
    op = spla.LinearOperator((n, n), matvec=si, dtype=float)
    kwargs = dict(k=k, sigma=si.shift, OPinv=op, v0=v0, tol=tol, which="LM", ncv=ncv, maxiter=maxiter)
    try:
        lam, vec = spla.eigs(ident, **kwargs)
    except spla.ArpackNoConvergence:
        kwargs.update(ncv=min(n_free, 2 * ncv), maxiter=None if maxiter is None else 2 * maxiter)
        try:
            lam, vec = spla.eigs(ident, **kwargs)
        except spla.ArpackNoConvergence as exc:
            raise RuntimeError(f"eigs_near: ARPACK converged {len(exc.eigenvalues)} of {k} eigenvalues near "
                               f"sigma = {si.shift:.6g} (try a larger ncv or another shift)") from None
    cand_lam = [np.asarray(lam, complex)]
    cand_vec = [_full(red, n_full, vec)]
    zeros = []
    for j in range(W.shape[1]):
        zeros.append(_full(red, n_full, W[:, j])[:, None])
    if include_removed and red.zero_modes:
        removed = np.setdiff1d(np.arange(n_full), red.kept)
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


def eigenvector(K, mass_diagonal, lam, factorize: Callable | None = None, *, tol: float = 1e-10,
                maxiter: int = 30, seed: int = 0, left: bool = True) -> EigenPair:
    """Right (and left) eigenvector of the isolated eigenvalue of D nearest lam,
    by inverse iteration with the fixed complex shift lam (one complex sparse
    LU; a real factorization when lam is real: a plugged-in `factorize` must
    accept complex matrices for complex lam, which the default SuperLU does).
    The left vector reuses the same LU (solve with trans='T'; skipped if the
    factorization has no such option).
    Stops when ||D u - lambda u|| <= tol * ||D||. lam must be closer to the
    wanted eigenvalue than to any other (take it from a spectrum: the rate of
    convergence is |lambda - lam| / |lambda' - lam| per step)."""
    K, m = _check_problem(K, mass_diagonal)
    lam = complex(lam)
    if not (math.isfinite(lam.real) and math.isfinite(lam.imag)):
        raise ValueError(f"lam: must be finite, got {lam}")
    maxiter = _count("maxiter", maxiter)
    n_full = K.shape[0]
    red = reduce_problem(K, m)
    A, _ = _scaled(red)
    norm, _, _ = _bounds(A)
    scale = norm if norm > 0 else 1.0
    if red.K.shape[0] == 0:
        raise ValueError("eigenvector: K has no nonzero entry (every eigenvalue is an exact zero)")
    shift = lam.real if lam.imag == 0 else lam
    si = _ShiftInvert(red, shift, norm, factorize, None, seed)
    dtype = complex if isinstance(si.shift, complex) else float
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(si.n).astype(dtype)
    w /= np.linalg.norm(w)
    y = None
    if left:
        y = rng.standard_normal(si.n).astype(dtype)
        y /= np.linalg.norm(y)
    value = complex(si.shift)
    res = math.inf
    it = 0
    for it in range(1, maxiter + 1):
        w = si(w)
        w /= np.linalg.norm(w)
        if y is not None:
            try:
                y = si.solve_transposed(y)
                y /= np.linalg.norm(y)
            except TypeError:
                y = None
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


# ---------------------------------------------------------------- products
def _vector(name: str, v) -> np.ndarray:
    v = np.asarray(v)
    if v.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D vector, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: contains NaN or infinite entries")
    return v.astype(complex)


def scalar_product(u, v) -> float:
    """The paper's <u|v> = |sum_j u_j v_j| (no complex conjugate, SPEC §6, paper
    §V.B) of unit vectors (divided by |u| |v|, so any normalization gives the
    same). For the two members of a complex pair (u and conj u) it is 1; it
    tends to 1 as two real modes approach their collision at gamma_c."""
    u, v = _vector("u", u), _vector("v", v)
    if u.shape != v.shape:
        raise ValueError(f"scalar_product: u and v have different shapes {u.shape} and {v.shape}")
    den = np.linalg.norm(u) * np.linalg.norm(v)
    if den == 0:
        raise ValueError("scalar_product: zero vector")
    return float(abs(np.sum(u * v)) / den)


def overlap(u, v) -> float:
    """|u^H v| / (|u| |v|): the Hermitian overlap, to follow one mode from strain to strain."""
    u, v = _vector("u", u), _vector("v", v)
    if u.shape != v.shape:
        raise ValueError(f"overlap: u and v have different shapes {u.shape} and {v.shape}")
    den = np.linalg.norm(u) * np.linalg.norm(v)
    if den == 0:
        raise ValueError("overlap: zero vector")
    return float(abs(np.vdot(u, v)) / den)


# ---------------------------------------------------------------- slicing
def _schur_eigenvalues(T: np.ndarray) -> np.ndarray:
    """Eigenvalue at each diagonal position of a real quasi-triangular T."""
    n = T.shape[0]
    ev = np.diag(T).astype(complex)
    i = 0
    while i < n - 1:
        if T[i + 1, i] != 0.0:
            a, b, c, d = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
            tr, det = 0.5 * (a + d), a * d - b * c
            disc = complex(tr * tr - det)
            r = np.sqrt(disc)
            ev[i], ev[i + 1] = tr + r, tr - r
            i += 2
        else:
            i += 1
    return ev


def _block_krylov_schur(op, n: int, nev: int, sigma: float, *, block: int, basis: int, tol_abs: float,
                        rng: np.random.Generator, W: np.ndarray | None = None, max_restarts: int = 60):
    """The nev eigenvalues lambda = sigma + 1/theta with the largest |theta| of
    the real operator T = op ((A - sigma)^-1), by a block Krylov-Schur method
    (block Arnoldi with classical Gram-Schmidt twice, all BLAS-3; thick restart
    by a reordered real Schur form, LAPACK trsen). A Ritz pair (theta, x)
    counts as converged when its estimated eigenvalue error
    ||T x - theta x|| / |theta|^2 <= tol_abs. Returns (lambda, converged mask,
    restarts) for every Ritz value of the final basis, nearest sigma first (the
    converged prefix often reaches well beyond nev)."""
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
            c = m + b
            Y = op(V[:, m:c])
            Vc = V[:, :c]
            y0 = np.linalg.norm(Y, axis=0)
            h = Vc.T @ Y
            Y -= Vc @ h
            ynorm = np.linalg.norm(Y, axis=0)
            if np.any(ynorm < 0.7 * y0):   # DGKS: a second pass only when cancellation was large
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
            V[:, c:c + b] = Q
            G[:c, m:c] = h
            G[c:c + b, m:c] = R
            m = c
        H = G[:m, :m]
        E = G[m:m + b, :m]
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
            return lam, conv[o], restarts
        restarts += 1
        # thick restart: keep the p wanted Schur vectors, conjugate pairs together
        p = min(m - b, nev + max((m_max - nev) // 2, b))
        T, Z = sla.schur(H, output="real", check_finite=False)
        ev = _schur_eigenvalues(T)
        pos = np.lexsort((ev.imag, ev.real, -np.abs(ev)))[:p]
        select = np.zeros(m, dtype=np.int32)
        select[pos] = 1
        i = 0
        while i < m - 1:  # never split a 2 x 2 block
            if T[i + 1, i] != 0.0:
                if select[i] or select[i + 1]:
                    select[i] = select[i + 1] = 1
                i += 2
            else:
                i += 1
        Ts, Zs, _, _, p, _, _, info = sla.lapack.dtrsen(select, T, Z, job="N")
        if info != 0:
            raise np.linalg.LinAlgError(f"Schur reordering failed (trsen info {info})")
        resblock = V[:, m:m + b].copy()
        V[:, :p] = V[:, :m] @ Zs[:, :p]
        V[:, p:p + b] = resblock
        Gn = np.zeros_like(G)
        Gn[:p, :p] = Ts[:p, :p]
        Gn[p:p + b, :p] = E @ Zs[:, :p]
        G = Gn
        m = p


class _Slice(NamedTuple):
    sigma: float
    radius: float        # every eigenvalue with |lambda - sigma| < radius is in lam
    lam: np.ndarray      # those eigenvalues
    solves: int
    restarts: int
    seconds: float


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


#: a slice with trust radius rho certifies Re lambda in [sigma - ALPHA rho, sigma + ALPHA rho]
#: (the disc is at least sqrt(1 - ALPHA^2) rho = 0.6 rho high there).
ALPHA = 0.8
#: the next shift goes GAMMA * rho beyond the first uncovered point (overlap (ALPHA - GAMMA) rho).
GAMMA = 0.65


def _next_radius(s: "_Slice") -> float:
    """Predicted trust radius of the next slice to the right: the same number
    of eigenvalues at the density of the right half of this disc (the spectrum
    of a packing is far from uniform; a good guess saves fill-in shifts)."""
    right = int(np.sum(s.lam.real > s.sigma))
    if s.lam.size < 8 or right == 0:
        return s.radius
    return float(s.radius * np.clip(0.5 * s.lam.size / right, 0.5, 2.0))


def _default_k(n_free: int) -> int:
    return int(np.clip(round(1.2 * math.sqrt(n_free)), 24, 256))


def _largest_gap_boundary(values: np.ndarray, L: float, R: float) -> float:
    """The point of [L, R] farthest from every value (values: Re lambda of
    both neighbouring slices, so an eigenvalue and its copy from the other
    slice always fall on the same side)."""
    v = np.sort(values)
    cand = [L, R]
    if v.size >= 2:
        mids = 0.5 * (v[1:] + v[:-1])
        cand.extend(mids[(mids > L) & (mids < R)])
    cand = np.array(cand)
    if v.size == 0:
        return 0.5 * (L + R)
    j = np.clip(np.searchsorted(v, cand), 1, v.size - 1) if v.size > 1 else np.zeros(cand.size, int)
    dist = np.minimum(np.abs(cand - v[j]), np.abs(cand - v[np.maximum(j - 1, 0)]))
    return float(cand[np.argmax(dist)])


def _merge(slices: list, lo: float, hi: float, match_tol: float):
    """Partition [lo, hi] of Re lambda into cells, one per slice of a chain of
    overlapping trusted intervals, with the cell boundaries in the widest gaps
    of the eigenvalues both neighbours found; take each cell's eigenvalues from
    its slice only (no duplicates, none lost to rounding at a boundary). An
    eigenvalue whose Re lies in a cell but outside its owner's disc (large
    |Im|) is taken from whichever slice found it ("orphans", deduplicated by
    value). Returns (eigenvalues, end of the covered chain, overlap mismatches)."""
    if not slices:
        return np.zeros(0, complex), lo, 0
    a = np.array([s.sigma - ALPHA * s.radius for s in slices])
    bnd = np.array([s.sigma + ALPHA * s.radius for s in slices])
    chain = []
    x = lo
    cand = np.flatnonzero(a <= x)
    if cand.size == 0:
        return np.zeros(0, complex), lo, 0
    cur = int(cand[np.argmax(bnd[cand])])
    chain.append(cur)
    while bnd[cur] < hi:
        cand = np.flatnonzero((a <= bnd[cur]) & (bnd > bnd[cur]))
        if cand.size == 0:
            break
        cur = int(cand[np.argmax(bnd[cand])])
        chain.append(cur)
    end = min(float(bnd[chain[-1]]), hi)
    cuts = [lo]
    mismatches = 0
    for i, j in zip(chain[:-1], chain[1:]):
        L, R = max(a[j], cuts[-1]), bnd[i]
        vals = np.concatenate([slices[i].lam.real, slices[j].lam.real])
        cuts.append(_largest_gap_boundary(vals, L, R))
        si, sj = slices[i], slices[j]
        in_i = si.lam[(si.lam.real >= L) & (si.lam.real <= R) & (np.abs(si.lam - sj.sigma) < sj.radius * (1 - 1e-9))]
        in_j = sj.lam[(sj.lam.real >= L) & (sj.lam.real <= R) & (np.abs(sj.lam - si.sigma) < si.radius * (1 - 1e-9))]
        mismatches += int(in_i.size != in_j.size)
    cuts.append(end)
    out = []
    owners = []
    for c, s_idx in enumerate(chain):
        lam = slices[s_idx].lam
        x0, x1 = cuts[c], cuts[c + 1]
        last = c == len(chain) - 1
        sel = (lam.real >= x0) & ((lam.real <= x1) if last else (lam.real < x1))
        out.append(lam[sel])
        owners.append((x0, x1, slices[s_idx]))
    # orphans: found by some slice, outside the disc of their cell's owner
    cut_arr = np.array(cuts)
    orphans = []
    for s in slices:
        lam = s.lam[(s.lam.real >= lo) & (s.lam.real <= end)]
        if lam.size == 0:
            continue
        cell = np.clip(np.searchsorted(cut_arr, lam.real, side="right") - 1, 0, len(chain) - 1)
        for l, c in zip(lam, cell):
            owner = owners[c][2]
            if owner is not s and abs(l - owner.sigma) >= owner.radius:
                orphans.append(l)
    kept = []
    for l in orphans:
        if all(abs(l - q) > match_tol for q in kept):
            kept.append(l)
    lam = np.concatenate(out + [np.array(kept, complex)])
    return lam, end, mismatches


def slice_spectrum(K, mass_diagonal=None, band=None, k: int | None = None, factorize: Callable | None = None, *,
                   tol: float = 1e-12, seed: int = 0, solver: str = "krylov", block: int = 1,
                   basis: int | None = None, max_force: float | None = None, force_scale: float | None = None,
                   strict: bool = False, max_slices: int = 100_000, progress: Callable | None = None) -> Spectrum:
    """Eigenvalues of D with Re lambda in `band` (default: the whole spectrum)
    by spectrum slicing with shift-invert: real shifts sigma_s, one sparse LU of
    K - sigma_s M each, the k eigenvalues nearest each shift (block
    Krylov-Schur on (A - sigma_s)^-1, solver="krylov", or ARPACK,
    solver="arpack"). Slice s is complete inside the disc |lambda - sigma_s| <
    r_s (r_s: see _trust_radius) and is trusted for Re lambda within ALPHA r_s
    of sigma_s. Shifts are placed adaptively, left to right, each GAMMA r
    beyond the first point not yet covered (r from the previous slice; a gap
    left by a smaller disc gets a shift of its own), until the trusted
    intervals overlap and cover the band. The slices are then merged without
    duplicates (_merge). The two translations are deflated exactly and added
    as zeros, as are the removed empty DOFs.

    band None: from just below 0 (the first shift sits at -ZERO_SHIFT ||D||) to
    the Gershgorin bound of Re lambda, extended below when needed; the total
    count must equal the dimension: if it does not (an eigenvalue with |Im|
    larger than every disc above its Re), slices whose discs are not much
    higher than the largest |Im| found are redone with 2k, and if the count
    is still wrong a SliceIncompleteWarning is issued (ValueError if strict)
    and info["complete"] is False.

    K may be a Packing (then mass_diagonal is None; its max_force and median
    contact force enter the threshold). tol: target accuracy of each
    eigenvalue relative to ||D|| (it also enters the threshold). k: wanted
    eigenvalues per shift (default 1.2 sqrt(dim), clipped to [24, 256]): the
    discs must stay higher than the largest |Im lambda| (about 2e-3 ||D|| in
    sheared packings, independent of N), which sets a floor on k ~ N.
    block / basis: block size and basis of the Krylov-Schur solver (default
    1 and 2k: one cycle usually converges k + 15 % eigenvalues with 2k
    solves; OpenBLAS's skinny GEMM makes blocks of 2 to 8 no cheaper than
    single vectors). progress: called with each slice (sigma, radius, lam,
    solves, restarts, seconds) as it is done."""
    if _is_packing(K):
        p = K
        if mass_diagonal is not None:
            raise ValueError("mass_diagonal: must be None when K is a Packing")
        K, mass_diagonal = p.stiffness_matrix(), mass_vector(p)
        max_force = p.max_force() if max_force is None else max_force
        force_scale = _force_scale(p) if force_scale is None else force_scale
    elif mass_diagonal is None:
        raise ValueError("mass_diagonal: required when K is a matrix")
    max_force = 0.0 if max_force is None else max_force
    K, m = _check_problem(K, mass_diagonal)
    tol = _real("tol", tol)
    if not 0 < tol < 1:
        raise ValueError(f"tol: must be in (0, 1), got {tol}")
    if solver not in ("krylov", "arpack"):
        raise ValueError(f"solver: expected 'krylov' or 'arpack', got {solver!r}")
    block = _count("block", block)
    n_full = K.shape[0]
    red = reduce_problem(K, m)
    A, _ = _scaled(red)
    norm, g_lo, g_hi = _bounds(A)
    scale = norm if norm > 0 else 1.0
    W = _translations(red, n_full)
    n_free = red.K.shape[0] - W.shape[1]
    whole = band is None
    if not whole:
        try:
            lo, hi = (float(band[0]), float(band[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"band: expected (lo, hi), got {band!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"band: expected finite lo < hi, got {band!r}")
    k = _default_k(n_free) if k is None else _count("k", k)
    if k > n_free - 2 - (block if solver == "krylov" else 0):
        raise ValueError(f"k: {k} is too large for the {n_free}-dimensional reduced problem "
                         f"(at most {max(n_free - 2 - block, 0)}); use dense_spectrum")
    tol_abs = tol * scale
    Wd = W if W.shape[1] else None
    slices: list[_Slice] = []
    stats = dict(solves=0, restarts=0, factor_s=0.0, solve_s=0.0)

    import time

    def run(sigma: float, kk: int) -> _Slice:
        if len(slices) >= max_slices:
            raise RuntimeError(f"slice_spectrum: more than max_slices = {max_slices} shifts")
        t0 = time.perf_counter()
        si = _ShiftInvert(red, sigma, norm, factorize, Wd, seed + len(slices))
        t1 = time.perf_counter()
        rng = np.random.default_rng([seed, len(slices)])
        if solver == "krylov":
            bas = min(n_free - 1, max(2 * kk, kk + 2 * block) if basis is None else basis)
            bas = max(bas, kk + block)
            lam, ok, restarts = _block_krylov_schur(si, si.n, kk, si.shift, block=block, basis=bas,
                                                    tol_abs=tol_abs, rng=rng, W=Wd)
        else:
            v0 = rng.standard_normal(si.n)
            if Wd is not None:
                v0 -= Wd @ (Wd.T @ v0)
            ident = spla.LinearOperator((si.n, si.n), matvec=lambda x: x, dtype=float)
            op = spla.LinearOperator((si.n, si.n), matvec=si, dtype=float)
            try:
                lam = spla.eigs(ident, k=kk, sigma=si.shift, OPinv=op, v0=v0, tol=tol,
                                ncv=min(n_free - 1, 2 * kk + 1), return_eigenvectors=False)
                ok = np.ones(lam.size, bool)
            except spla.ArpackNoConvergence as exc:
                lam = np.asarray(exc.eigenvalues)
                ok = np.ones(lam.size, bool)
            restarts = 0
            lam = np.asarray(lam, complex)
        rho, inside = _trust_radius(np.asarray(lam, complex), si.shift, np.asarray(ok, bool))
        t2 = time.perf_counter()
        s = _Slice(float(si.shift), rho, inside, si.solves, restarts, t2 - t0)
        stats["solves"] += si.solves
        stats["restarts"] += restarts
        stats["factor_s"] += t1 - t0
        stats["solve_s"] += t2 - t1
        slices.append(s)
        if progress is not None:
            progress(s)
        if rho <= 1e-14 * scale:
            raise RuntimeError(f"slice_spectrum: no converged disc at sigma = {si.shift:.6g} (k = {kk} too small "
                               "for a cluster, or the solver did not converge)")
        return s

    def uncovered(lo_: float, hi_: float):
        ivs = sorted((s.sigma - ALPHA * s.radius, s.sigma + ALPHA * s.radius) for s in slices)
        x = lo_
        for a_, b_ in ivs:
            if a_ > x:
                return (x, min(a_, hi_)) if x < hi_ else None
            x = max(x, b_)
        return (x, hi_) if x < hi_ else None

    expected = n_full - W.shape[1] - red.zero_modes   # eigenvalues the slices must find
    match_tol = max(1e3 * tol_abs, 1e-9 * scale)
    k_cur = k
    if whole:
        s0 = run(0.0, k_cur)
        lo, hi = s0.sigma - ALPHA * s0.radius, g_hi
    rho_est = _next_radius(slices[-1]) if slices else None
    extended = False
    repaired = 0
    while True:
        gap = uncovered(lo, hi)
        if gap is None:
            if whole:
                lam, end, mism = _merge(slices, lo, hi, match_tol)
                if lam.size < expected and not extended and lo > g_lo:
                    lo, extended = g_lo, True      # something below the first disc: sweep down
                    continue
                if lam.size < expected and repaired < 3:
                    # redo the slices whose discs are not much higher than the largest |Im| found
                    hmax = float(np.abs(lam.imag).max()) if lam.size else 0.0
                    low = [s for s in slices if s.radius < 2.5 * hmax]
                    if low and k_cur < n_free // 2:
                        repaired += 1
                        k_cur = min(2 * k_cur, max(n_free - 2 - block, 1))
                        for s in low:
                            run(s.sigma, k_cur)
                        continue
            break
        x0, x1 = gap
        if rho_est is None:
            sig = x0
        elif x1 - x0 <= 2 * GAMMA * rho_est:
            sig = 0.5 * (x0 + x1)
        else:
            sig = x0 + GAMMA * rho_est
        s = run(sig, k_cur)
        rho_est = _next_radius(s)
        if whole and s.sigma + ALPHA * s.radius > 0.5 * (g_hi + s0.sigma):
            lam, end, mism = _merge(slices, lo, hi, match_tol)
            if lam.size == expected and uncovered(lo, end) is None:
                break
    lam, end, mism = _merge(slices, lo, hi, match_tol)
    found = int(lam.size)
    complete = True
    if whole:
        complete = found == expected
        band_out = (-math.inf, math.inf) if complete else (lo, end)
    else:
        lam = lam[(lam.real >= lo) & (lam.real <= hi)]
        band_out = (lo, hi)
        complete = end >= hi
    zeros = np.zeros(W.shape[1] + red.zero_modes)
    if not whole:
        zeros = zeros if lo <= 0.0 <= hi else zeros[:0]
    lam = np.concatenate([lam, zeros])
    info = dict(norm_bound=norm, gershgorin=(g_lo, g_hi), dimension=n_full, reduced_dimension=int(red.K.shape[0]),
                translations=int(W.shape[1]), slices=len(slices), k=k, k_final=k_cur, repaired=repaired,
                shifts=np.array([s.sigma for s in slices]), radii=np.array([s.radius for s in slices]),
                found=found, expected=expected if whole else None, complete=complete,
                overlap_mismatches=mism, solver=solver, **stats)
    if not complete:
        msg = (f"slice_spectrum: found {found} of {expected} eigenvalues" if whole
               else f"slice_spectrum: band covered only up to Re lambda = {end:.6g} < {hi:.6g}")
        if strict:
            raise ValueError(msg)
        warnings.warn(msg, SliceIncompleteWarning, stacklevel=2)
    tau = complex_threshold(norm, max_force, force_scale, accuracy=tol)
    return Spectrum(_sorted(lam), tau, "slice", band_out, red.zero_modes, info)
