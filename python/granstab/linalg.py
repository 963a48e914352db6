"""Sparse LU factorizations for repeated solves of (K - sigma M) x = b:
Newton relaxation steps and shift-invert eigensolves of D = M^-1 K.

    >>> import numpy as np, scipy.sparse as sp
    >>> lu = factorize(sp.csr_matrix(np.array([[4.0, 1.0], [2.0, 3.0]])))
    >>> np.allclose(lu.solve(np.array([5.0, 5.0])), [1.0, 1.0])
    True

Two back ends: "faer" (granstab's Rust core, sequential, bit-reproducible)
and "superlu" (scipy.sparse.linalg.splu).

Large N: `factorize(A, method="superlu", ordering="metis")` orders the
pattern of A + A^T by nested dissection (METIS, through pymetis) and factors
the symmetrically permuted matrix with SuperLU in symmetric mode with static
pivoting (pivots kept on the diagonal: diag_pivot_thresh = 0). K - sigma M
of a packing is structurally symmetric, so this keeps the fill of a
symmetric factorization; partial pivoting would wreck the order. Rows with
the same pattern (the 3 DOFs of a particle) are merged into one graph node
before METIS runs, so the graph it orders is the particle contact graph;
"metis-dofs" orders the DOF graph itself (the same fill, slower to order);
`metis_order(A)` returns the order alone.
Without pivoting the backward error is not guaranteed: a random probe
measures it after the factorization (`Factorization.backward_error`); above
REFINE_ABOVE every solve gets one step of iterative refinement, and if that
is still poor the matrix is factored by faer's COLAMD with partial pivoting
instead (the returned Factorization then says method "faer").

One shift-invert operator serves the package: `ShiftInvert(K, mass, sigma)`
factors K - sigma M once (moving a singular shift unless `exact`) and
applies (D - sigma)^-1 or its symmetric scaling (A - sigma)^-1;
`shift_invert_operator` wraps it as a scipy LinearOperator for `eigs`, and
granstab.spectrum solves on it. The SuperLU defaults of the eigen-solvers
(`superlu`, `superlu_pivoting`, `metis_superlu`, `default_factorize`) live
here too.

`benchmarks/bench_lu.py` compares speed, fill and memory of every method and
ordering on jammed packings; `benchmarks/bench_large.py` runs k = 50
shift-invert eigensolves at 3N = 3e4 and 3e5 through them against scipy's
default `eigs`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeAlias

import numpy as np
import pymetis
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from numpy.typing import ArrayLike

from . import _core
from ._arrays import choice, float_array, positive_array, real_number
from .errors import InvalidInput, SingularMatrixError

#: any scipy.sparse matrix or array
SparseMatrix: TypeAlias = "sp.spmatrix | sp.sparray"

#: Fill-reducing orderings of each method; the first is the default.
#: faer: "colamd" (faer's own; supernodal kernel for large fill) or "amd" (AMD
#: on A + A^T with faer's simplicial kernel: the least fill and the fastest
#: solves up to 3N ~ 3e4, but its simplicial factorization falls far behind
#: colamd's supernodal one at 3N = 3e5: benchmarks/README.md, "bench_lu.py").
#: superlu: scipy's permc_spec (MMD_AT_PLUS_A suits structurally symmetric
#: A), or "metis" / "metis-dofs": nested dissection with static pivoting
#: (module docstring).
ORDERINGS = {
    "faer": ("colamd", "amd"),
    "superlu": ("MMD_AT_PLUS_A", "COLAMD", "MMD_ATA", "NATURAL", "metis", "metis-dofs"),
}

#: Backward error of a probe solve above which the factors get one step of
#: iterative refinement per solve (static-pivoting factors and ShiftInvert);
#: 1e3 times it after refinement sends the matrix to partial pivoting.
REFINE_ABOVE = 1e-10


class Factorization:
    """LU factors of a square sparse matrix. `solve(b)` takes b of shape (n,)
    or (n, k) and returns x of the same shape with A x = b; `nnz` counts the
    nonzeros of L and U (for faer "colamd" an upper bound: faer keeps its
    supernodal storage private; for "metis" and "metis-dofs" SuperLU's
    supernodal storage, padding included: extracting the exact count copies
    the factors; `nnz_exact` says which). For the static
    pivoting orderings ("metis", "metis-dofs") `backward_error` is the
    probe's backward error of a solve as `solve` does it (with refinement
    when `refined`); None for the others."""

    def __init__(
        self,
        method: str,
        ordering: str,
        n: int,
        solver,
        nnz: int,
        nnz_exact: bool,
        backward_error: float | None = None,
        refined: bool = False,
    ):
        self.method, self.ordering, self.n = method, ordering, n
        self.nnz, self.nnz_exact = nnz, nnz_exact
        self.backward_error, self.refined = backward_error, refined
        self._solver = solver

    def solve(self, b: ArrayLike, trans: str = "N") -> np.ndarray:
        """x with A x = b, or A^T x = b for trans="T" (SuperLU factors only:
        faer's raise InvalidInput, a TypeError, which callers take as "no
        transposed solve"). Raises SingularMatrixError when the solution is
        not finite."""
        choice("trans", trans, ("N", "T"))
        b = _right_hand_side(b, self.n)
        if self.method == "faer":
            if trans != "N":
                raise InvalidInput("trans: faer factorizations solve A x = b only")
            return self._solver.solve(b)  # the core raises SingularMatrixError itself
        x = self._solver.solve(b, trans=trans)
        if not np.all(np.isfinite(x)):
            raise SingularMatrixError("matrix: numerically singular: the solution overflowed to inf or NaN")
        return x

    def __repr__(self) -> str:
        return f"Factorization(method={self.method!r}, ordering={self.ordering!r}, n={self.n}, nnz={self.nnz})"


class _StaticLU:
    """SuperLU factors of A[p][:, p] with the pivots on the diagonal
    (symmetric mode, diag_pivot_thresh = 0, no column reordering): solves
    A x = b (or A^T x = b), with one step of iterative refinement when
    `refine` is set."""

    def __init__(self, A: sp.csr_matrix, perm: np.ndarray):
        self.A, self.perm = A, perm
        self.inv = np.empty_like(perm)
        self.inv[perm] = np.arange(perm.size)
        self.lu = _splu(A[perm][:, perm], permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
        self.refine = False

    def _solve(self, b, trans):
        # A = P^T A[p][:, p] P, so A^T x = b is A[p][:, p]^T (P x) = P b as well
        return self.lu.solve(b[self.perm], trans=trans)[self.inv]

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        x = self._solve(b, trans)
        if self.refine:
            x = x + self._solve(b - (self.A @ x if trans == "N" else self.A.T @ x), trans)
        return x

    def backward_error(self, b: np.ndarray) -> float:
        """backward_error of x = solve(b); inf if x is not finite."""
        with np.errstate(all="ignore"):
            x = self.solve(b)
            if not np.all(np.isfinite(x)):
                return np.inf
            return backward_error(self.A, x, b)


def backward_error(A: SparseMatrix, x: np.ndarray, b: np.ndarray, anorm: float | None = None) -> float:
    """max|b - A x| / (||A||_inf max|x| + max|b|): the relative backward error
    of a solution x of A x = b (anorm: ||A||_inf when already known)."""
    if anorm is None:
        anorm = float(abs(A).sum(axis=1).max())
    return float(np.abs(b - A @ x).max() / (anorm * np.abs(x).max() + np.abs(b).max()))


def _node_groups(S: sp.csr_matrix) -> np.ndarray:
    """Group index of each row of the pattern S (with its diagonal): rows
    with the same columns share a group (the 3 DOFs of a particle). Rows are
    compared by a random 64-bit hash of their columns: a collision would only
    merge two unrelated rows into one node, a poorer order but a valid one."""
    n = S.shape[0]
    weights = np.random.default_rng(12345).integers(1, 2**63, size=n, dtype=np.uint64)
    with np.errstate(over="ignore"):
        key = np.add.reduceat(weights[S.indices], S.indptr[:-1]) + np.diff(S.indptr).astype(np.uint64)
    return np.unique(key, return_inverse=True)[1].ravel()


def metis_order(A: SparseMatrix, merge_rows: bool = True) -> np.ndarray:
    """Nested-dissection order p of the pattern of A + A^T (METIS NodeND):
    A[p][:, p] has a small Cholesky-like fill. merge_rows: order the graph
    of groups of rows with identical patterns (see _node_groups) and keep
    each group together; otherwise the graph of the rows themselves."""
    return _metis_order(checked_matrix("A", A), merge_rows)


def _metis_order(A: sp.csr_matrix, merge_rows: bool) -> np.ndarray:
    n = A.shape[0]
    S = A.copy()
    S.data[:] = 1.0
    S = (S + S.T + sp.identity(n, format="csr")).tocsr()
    group = _node_groups(S) if merge_rows else np.arange(n)
    ngroups = int(group.max()) + 1
    C = sp.csr_matrix((np.ones(n), (group, np.arange(n))), shape=(ngroups, n))
    G = (C @ S @ C.T).tocsr()
    G.setdiag(0)
    G.eliminate_zeros()
    G.sort_indices()
    if G.nnz == 0:  # no edges: any order is fill-free
        node_perm = np.arange(ngroups)
    else:
        opts = pymetis.Options()
        opts.seed = 1  # METIS is deterministic for a given seed
        adjacency = pymetis.CSRAdjacency(G.indptr.astype(np.int32), G.indices.astype(np.int32))
        node_perm = np.asarray(pymetis.nested_dissection(adjacency, options=opts)[0])
    rank = np.empty(ngroups, dtype=np.int64)
    rank[node_perm] = np.arange(ngroups)
    return np.argsort(rank[group], kind="stable")


def _right_hand_side(b: ArrayLike, n: int) -> np.ndarray:
    """b of shape (n,) or (n, k) as C-contiguous finite float64."""
    try:
        columns = np.ndim(b) == 2
    except ValueError:  # ragged: float_array names it
        columns = False
    return float_array("b", b, (n, None) if columns else (n,))


def checked_matrix(name: str, A: SparseMatrix | np.ndarray, *, dense: bool = False) -> sp.csr_matrix:
    """A checked CSR copy of the square real matrix A (any scipy.sparse
    format; with `dense`, a 2-D array too): float64, canonical (sorted, no
    duplicates), finite. Raises InvalidInput naming `name` and the fault."""
    if not sp.issparse(A):
        if not dense:
            raise InvalidInput(f"{name}: expected a scipy.sparse matrix, got {type(A).__name__}")
        a = np.asarray(A)
        if a.dtype.kind not in "biuf":
            raise InvalidInput(f"{name}: expected a real matrix, got dtype {a.dtype}")
        if a.ndim != 2:
            raise InvalidInput(f"{name}: expected a 2-D matrix, got shape {a.shape}")
        A = sp.csr_matrix(a.astype(np.float64))
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise InvalidInput(f"{name}: expected a square matrix, got shape {A.shape}")
    if A.shape[0] == 0:
        raise InvalidInput(f"{name}: the matrix is empty, got shape {A.shape}")
    if not (np.issubdtype(A.dtype, np.floating) or np.issubdtype(A.dtype, np.integer)):
        raise InvalidInput(f"{name}: expected a real matrix, got dtype {A.dtype}")
    A = sp.csr_matrix(A, dtype=np.float64, copy=True)
    A.sum_duplicates()
    A.sort_indices()
    if not np.all(np.isfinite(A.data)):
        bad = int(np.flatnonzero(~np.isfinite(A.data))[0])
        row = int(np.searchsorted(A.indptr, bad, side="right") - 1)
        raise InvalidInput(f"{name}: values must be finite (found {A.data[bad]} in row {row})")
    return A


def _method_and_ordering(method, ordering) -> tuple[str, str]:
    if method not in ORDERINGS:
        raise InvalidInput(f"method: unknown {method!r} (use 'faer' or 'superlu')")
    ordering = ORDERINGS[method][0] if ordering is None else ordering
    if ordering not in ORDERINGS[method]:
        raise InvalidInput(f"ordering: {ordering!r} is not one of {method}'s {ORDERINGS[method]}")
    return method, ordering


def factorize(
    A: SparseMatrix, method: str = "faer", ordering: str | None = None, *, permutation: ArrayLike | None = None
) -> Factorization:
    """LU factors of the square sparse matrix A (any scipy.sparse format).
    method "faer" (orderings "colamd", "amd") or "superlu" (scipy permc_spec,
    default "MMD_AT_PLUS_A"; or "metis" / "metis-dofs": nested dissection
    with static pivoting, see the module docstring). permutation: with
    "metis", an order computed before (metis_order of a matrix with the
    same pattern, e.g. the previous state's: the pattern changes only with
    the contact list), so that many factorizations pay for one ordering.
    Raises SingularMatrixError for a singular matrix."""
    method, ordering = _method_and_ordering(method, ordering)
    A = checked_matrix("A", A)
    if permutation is not None:
        if not ordering.startswith("metis"):
            raise InvalidInput(
                f"permutation: only for the static-pivot orderings 'metis', 'metis-dofs', got {ordering!r}"
            )
        permutation = np.asarray(permutation)
        if permutation.shape != (A.shape[0],) or not np.array_equal(np.sort(permutation), np.arange(A.shape[0])):
            raise InvalidInput(f"permutation: expected a permutation of range({A.shape[0]})")
    return _solves_or_raise(_factorize(A, method, ordering, permutation), A)


def _factorize(A: sp.csr_matrix, method: str, ordering: str, permutation) -> Factorization:
    n = A.shape[0]
    if method == "faer":
        lu = _core.SparseLU(A.data, A.indices.astype(np.int64), A.indptr.astype(np.int64), n, ordering)
        return Factorization(method, ordering, n, lu, lu.nnz_factors, lu.nnz_exact)
    if ordering.startswith("metis"):
        return _factorize_static(A, ordering, permutation)
    lu = _splu(A, permc_spec=ordering)
    return Factorization(method, ordering, n, lu, lu.L.nnz + lu.U.nnz, True)


#: ||x|| ||A|| / ||b|| of a probe solve above which a matrix counts as singular
#: (a condition number ~1e12: as good as singular in double precision; a
#: packing's own K, with its exact zero modes, gives ~1e16).
MAX_GROWTH = 1e12
#: backward error of a probe solve above which factors count as failed.
MAX_BACKWARD_ERROR = 1e-6


def _solves_or_raise(fac: Factorization, A: sp.csr_matrix) -> Factorization:
    """fac, once a random probe b shows that its solve is finite, does not
    blow up (growth ||x|| ||A|| / ||b|| below MAX_GROWTH) and solves A x = b
    (backward error below MAX_BACKWARD_ERROR); SingularMatrixError otherwise,
    with the number of empty rows and columns (each a known null direction).
    The growth is what catches a singular K: its tiny pivots give a huge x
    that still has a tiny backward error."""
    probe = np.random.default_rng(7919).standard_normal(A.shape[0])
    with np.errstate(all="ignore"):
        try:
            x = fac._solver.solve(probe)
        except SingularMatrixError:
            x = np.full(A.shape[0], np.nan)
        finite = bool(np.all(np.isfinite(x)))
        anorm = float(abs(A).sum(axis=1).max())
        growth = float(np.abs(x).max() * anorm / np.abs(probe).max()) if finite else np.inf
        error = backward_error(A, x, probe, anorm) if finite else np.inf
    if not (growth <= MAX_GROWTH and error <= MAX_BACKWARD_ERROR):
        empty_rows = int(np.count_nonzero(np.diff(A.indptr) == 0))
        empty_cols = int(A.shape[0] - np.count_nonzero(np.bincount(A.indices, minlength=A.shape[0])))
        known = f"; {empty_rows} empty rows and {empty_cols} empty columns" if empty_rows or empty_cols else ""
        raise SingularMatrixError(
            f"matrix: numerically singular: a probe solve grows by {growth:.1e} (limit {MAX_GROWTH:g}) "
            f"with backward error {error:.1e}{known}"
        )
    return fac


def _factorize_static(A: sp.csr_matrix, ordering: str, perm: np.ndarray | None = None) -> Factorization:
    """SuperLU with a METIS order (`perm`, else computed) and static pivots,
    checked by a probe: refined when its backward error is above
    REFINE_ABOVE, replaced by faer's partial pivoting when refinement does
    not bring it below 1e3 times that."""
    perm = _metis_order(A, merge_rows=ordering == "metis") if perm is None else perm
    lu = _StaticLU(A, perm)  # SingularMatrixError for a column without any pivot
    probe = np.random.default_rng(7919).standard_normal(A.shape[0])
    error = lu.backward_error(probe)
    if error > REFINE_ABOVE:
        lu.refine = True
        error = lu.backward_error(probe)
        if error > 1e3 * REFINE_ABOVE:  # tiny pivots: pivot by rows after all
            return factorize(A, "faer", "colamd")
    return Factorization("superlu", ordering, A.shape[0], lu, lu.lu.nnz, False, backward_error=error, refined=lu.refine)


def superlu(A: SparseMatrix, diag_pivot_thresh: float = 0.0) -> sla.SuperLU:
    """Default sparse LU: SuperLU with the minimum-degree ordering of A^T + A,
    symmetric mode and diagonal pivots. The structure of K - sigma M is
    symmetric, so this keeps the fill of a symmetric factorization (8 nnz(A)
    at 3N = 3e4 and 12 at 3e5, against 25 for COLAMD at 3e4). Row pivoting
    wrecks that ordering: plain `splu(A, permc_spec="MMD_AT_PLUS_A")`
    (threshold 1) ran for more than 14 minutes and 1.6 GB at 3N = 3e4, and
    even a threshold of 1e-6 took 17 GB at 3N = 3e5. Without pivoting the
    backward error is ~1e-12 instead of 1e-16: ShiftInvert measures it with
    a probe and adds iterative refinement (or falls back to `superlu_pivoting`)
    when needed. Works for real and complex A; raises SingularMatrixError
    for an exactly singular A."""
    return _splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=diag_pivot_thresh, options=dict(SymmetricMode=True))


def superlu_pivoting(A: SparseMatrix) -> sla.SuperLU:
    """SuperLU with COLAMD and partial pivoting: robust, but COLAMD orders
    the columns alone, so it fills more than a symmetric ordering does
    (benchmarks/README.md, "bench_lu.py"); the fallback of the default when
    its probe shows a poor backward error."""
    return _splu(A, permc_spec="COLAMD")


def _splu(A: SparseMatrix, **options: Any) -> sla.SuperLU:
    """scipy's splu of A as CSC; "Factor is exactly singular" becomes SingularMatrixError."""
    try:
        return sla.splu(sp.csc_matrix(A), **options)
    except RuntimeError as exc:
        if "singular" not in str(exc).lower():
            raise
        raise SingularMatrixError(f"matrix: {exc}") from None


METIS_FROM = 10_000
"""Dimension from which real shifts are factored by SuperLU on a METIS
nested-dissection order with static pivots (factorize, ordering
"metis") instead of SuperLU's minimum degree in symmetric mode: from ~1e4
DOFs on it factors and solves faster with less fill and memory
(benchmarks/bench_lu.py, bench_large.py)."""


def metis_superlu(A: SparseMatrix) -> Factorization:
    """SuperLU on a METIS nested-dissection order with static pivots
    (factorize): less fill and faster solves than the minimum degree
    order of `superlu` on large real matrices."""
    return factorize(A, method="superlu", ordering="metis")


def default_factorize(n: int, complex_shift: bool = False) -> Callable[[SparseMatrix], Any]:
    """The sparse LU for an n x n shifted matrix (`factorize` is real only:
    complex shifts stay on SuperLU)."""
    if n >= METIS_FROM and not complex_shift:
        return metis_superlu
    return superlu


#: sigma = 0 (K is singular: translations) is moved to -ZERO_SHIFT * ||D||.
ZERO_SHIFT = 1e-8
#: a factorization reported singular is retried at sigma - SINGULAR_NUDGE * 10^a * ||D||, a = 0, 1, 2.
SINGULAR_NUDGE = 1e-8
#: a probe growth above MAX_GROWTH makes C = K - sigma M count as singular in
#: ShiftInvert too: the shift is on an eigenvalue.


def _is_singular_error(exc: Exception) -> bool:
    return (
        isinstance(exc, (SingularMatrixError, ZeroDivisionError, FloatingPointError)) or "singular" in str(exc).lower()
    )


class ShiftInvert:
    """(K - shift M)^-1 through one factorization of C = K - shift M
    (M = diag(mass)), applied in either frame of D = M^-1 K:

        dynamical(x) = (D - shift)^-1 x = C^-1 M x
        scaled(x)    = (A - shift)^-1 x = M^1/2 C^-1 M^1/2 x,  A = M^-1/2 K M^-1/2

    scaled projects out the orthonormal null vectors W of A when given
    (P = 1 - W W^T commutes with A); solve_transposed is scaled's transpose.
    `solves` counts the right-hand sides solved.

    A random probe (from `seed`) checks the factorization: a solve that is
    not finite or grows by more than MAX_GROWTH (a shift on an eigenvalue)
    counts as singular; a backward error above REFINE_ABOVE adds one step of
    iterative refinement to every solve, and where even that is poor the
    default SuperLU is replaced by SuperLU with partial pivoting. Unless
    `exact`, shift = 0 is moved to -ZERO_SHIFT * norm and a singular shift
    is retried at shift - SINGULAR_NUDGE * 10^a * norm, a = 0, 1, 2 (`shift`
    is the one used, `requested` the one asked, `attempts` the nudges).
    Raises SingularMatrixError when no attempt factors."""

    def __init__(
        self,
        K: sp.spmatrix,
        mass: np.ndarray,
        shift: float | complex,
        factorize: Callable | None = None,
        *,
        norm: float = 0.0,
        W: np.ndarray | None = None,
        seed: int = 0,
        exact: bool = False,
    ):
        self.K = K.tocsc()
        self.mass = mass
        self.sq = np.sqrt(mass)
        self.n = self.K.shape[0]
        self.W = W if W is not None and W.shape[1] else None
        self.factorize = default_factorize(self.n, isinstance(shift, complex)) if factorize is None else factorize
        scale = norm if norm > 0 else 1.0
        if shift == 0 and not exact:
            shift = -ZERO_SHIFT * scale
        self.requested = shift
        probe = np.random.default_rng(seed + 7919).standard_normal(self.n)
        last = None
        for attempt in range(1 if exact else 4):
            s = shift if attempt == 0 else shift - SINGULAR_NUDGE * 10.0 ** (attempt - 1) * scale
            try:
                self._factor(s, probe)
            except Exception as exc:
                if not _is_singular_error(exc):
                    raise
                last = exc
                continue
            self.attempts = attempt
            self.solves = 0
            return
        nudged = "" if exact else " and after 3 nudges"
        raise SingularMatrixError(f"K - sigma M is singular at sigma = {shift!r}{nudged}: {last}")

    def _factor(self, s, probe: np.ndarray) -> None:
        """Factor C = K - s M and check it with the probe (raises ZeroDivisionError when singular)."""
        C = (self.K - s * sp.diags(self.mass)).tocsc()
        with np.errstate(all="ignore"):
            fac = self.factorize(C)
            x = fac.solve(probe.astype(C.dtype))
        if not np.all(np.isfinite(x)):
            raise ZeroDivisionError("factorization has a zero pivot (non-finite solve)")
        anorm = float(abs(C).sum(axis=1).max())
        growth = float(np.abs(x).max() * anorm / np.abs(probe).max())
        if growth > MAX_GROWTH:
            # the shift sits on an eigenvalue: the operator would drown every other one in rounding
            raise ZeroDivisionError(f"nearly singular (probe growth {growth:.1e})")
        self.shift, self.C, self.fac = s, C, fac
        self.backward_error = backward_error(C, x, probe, anorm)
        self.refine = self.backward_error > REFINE_ABOVE
        if self.refine:
            refined = backward_error(C, x + fac.solve(probe - C @ x), probe, anorm)
            if refined > 1e3 * REFINE_ABOVE and self.factorize is superlu:
                self.fac = superlu_pivoting(C)  # tiny pivots: pivot by rows after all
                self.backward_error = backward_error(C, self.fac.solve(probe.astype(C.dtype)), probe, anorm)
                self.refine = self.backward_error > REFINE_ABOVE

    def _csolve(self, b):
        x = self.fac.solve(b)
        if self.refine:
            x = x + self.fac.solve(b - self.C @ x)
        return x

    def dynamical(self, X: np.ndarray) -> np.ndarray:
        """(D - shift)^-1 X = C^-1 M X, X of shape (n,) or (n, b)."""
        X = np.asarray(X)
        self.solves += 1 if X.ndim == 1 else X.shape[1]
        return self._csolve(self.mass * X if X.ndim == 1 else self.mass[:, None] * X)

    def scaled(self, X: np.ndarray) -> np.ndarray:
        """(A - shift)^-1 X, X of shape (n,) or (n, b), with W projected out."""
        sq = self.sq if X.ndim == 1 else self.sq[:, None]
        if self.W is not None:
            X = X - self.W @ (self.W.T @ X)
        Y = sq * self._csolve(np.ascontiguousarray(sq * X) if X.ndim == 1 else np.asfortranarray(sq * X))
        self.solves += 1 if X.ndim == 1 else X.shape[1]
        if self.W is not None:
            Y = Y - self.W @ (self.W.T @ Y)
        return Y

    __call__ = scaled

    def solve_transposed(self, X: np.ndarray) -> np.ndarray:
        """(A - shift)^-T X (left vectors); needs a factorization with solve(b, trans='T')."""
        x = self.fac.solve(self.sq * X, trans="T")
        return self.sq * x


class _DynamicalOperator(sla.LinearOperator):
    """ShiftInvert.dynamical as a scipy LinearOperator (OPinv of eigs)."""

    def __init__(self, si: ShiftInvert):
        super().__init__(np.float64, (si.n, si.n))
        self.shift_invert = si
        self.factorization = si.fac

    def _matvec(self, x):
        return self.shift_invert.dynamical(x)

    def _matmat(self, X):
        return self.shift_invert.dynamical(X)

    @property
    def solves(self) -> int:
        """Right-hand sides solved since the factorization (ARPACK's operator applications)."""
        return self.shift_invert.solves


def shift_invert_operator(
    K: SparseMatrix, mass_diagonal: ArrayLike, sigma: float, method: str = "faer", ordering: str | None = None
) -> sla.LinearOperator:
    """x -> (K - sigma M)^-1 M x for M = diag(mass_diagonal), which is
    (D - sigma I)^-1 x for D = M^-1 K: pass it as OPinv to
    scipy.sparse.linalg.eigs(D, sigma=sigma, OPinv=...). The factorization
    is made once, here; `.factorization` holds it and `.solves` counts the
    right-hand sides solved since (ARPACK's operator applications). It is
    ShiftInvert.dynamical at exactly sigma (no nudge); a singular
    K - sigma M raises SingularMatrixError."""
    K = checked_matrix("K", K)
    n = K.shape[0]
    m = positive_array("mass_diagonal", mass_diagonal, (n,))
    sigma = real_number("sigma", sigma)
    method, ordering = _method_and_ordering(method, ordering)
    si = ShiftInvert(K, m, sigma, lambda C: factorize(C, method, ordering), exact=True)
    return _DynamicalOperator(si)
