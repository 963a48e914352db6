"""The factorization contract of granstab.linalg: every back end returns a
`Factorization` (solve, solve_transposed where the factors allow it, nnz,
method, determinant_sign), and one policy checks each new factorization
with a random probe (`checked`): singular when the solve is not finite or
grows by more than MAX_GROWTH, refined when its backward error is above
REFINE_ABOVE, replaced by a partial-pivoting factorization when refinement
does not help."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeAlias

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from numpy.typing import ArrayLike
from scipy.sparse.csgraph import connected_components

from .._arrays import float_array
from ..errors import InvalidInput, SingularMatrixError

#: any scipy.sparse matrix or array
SparseMatrix: TypeAlias = "sp.spmatrix | sp.sparray"

#: Backward error of a probe solve above which the factors get one step of
#: iterative refinement per solve (static-pivoting factors and ShiftInvert);
#: 1e3 times it after refinement sends the matrix to partial pivoting.
REFINE_ABOVE = 1e-10


#: ||x|| ||A|| / ||b|| of a probe solve above which a matrix counts as singular
#: (a condition number ~1e12: as good as singular in double precision, and a
#: shift-invert shift sitting on an eigenvalue; a packing's own K, with its
#: exact zero modes, gives ~1e16).
MAX_GROWTH = 1e12


class Factorization:
    """LU factors of a square sparse matrix A, the one type every back end
    returns. `solve(b)` takes b of shape (n,) or (n, k) and returns x with
    A x = b; `solve_transposed(b)` solves A^T x = b where `transposed` (the
    SuperLU factors; faer's solve A x = b only). `nnz` counts the nonzeros of
    L and U (`nnz_exact` says whether it is exact or an upper bound of
    supernodal storage); `backward_error` is the probe's (None before
    `checked`), `refined` whether every solve gets one step of iterative
    refinement. Raises SingularMatrixError when a solution is not finite."""

    def __init__(
        self, method: str, ordering: str, A: sp.spmatrix, solver: Any, nnz: int, nnz_exact: bool, transposed: bool
    ):
        self.method, self.ordering = method, ordering
        self.A = A
        self.n = int(A.shape[0])
        self.dtype = np.dtype(complex) if np.iscomplexobj(A.data if sp.issparse(A) else A) else np.dtype(float)
        self.nnz, self.nnz_exact, self.transposed = nnz, nnz_exact, transposed
        self.backward_error: float | None = None
        self.refined = False
        self._solver = solver

    def _rhs(self, b: ArrayLike) -> np.ndarray:
        if self.dtype.kind == "c":  # complex shifts; real factors take real right-hand sides only
            b = np.asarray(b, complex)
            if b.shape[:1] != (self.n,) or b.ndim > 2:
                raise InvalidInput(f"b: expected shape ({self.n},) or ({self.n}, k), got {b.shape}")
            return b
        try:
            columns = np.ndim(b) == 2
        except ValueError:  # ragged: float_array names it
            columns = False
        return float_array("b", b, (self.n, None) if columns else (self.n,))

    def _raw(self, b: np.ndarray, trans: str) -> np.ndarray:
        x = self._solver.solve(b) if trans == "N" else self._solver.solve(b, trans="T")
        if not np.all(np.isfinite(x)):
            raise SingularMatrixError("matrix: numerically singular: the solution overflowed to inf or NaN")
        return x

    def _solve(self, b: np.ndarray, trans: str) -> np.ndarray:
        x = self._raw(b, trans)
        if self.refined:
            r = b - (self.A @ x if trans == "N" else self.A.T @ x)
            x = x + self._raw(r, trans)
        return x

    def solve(self, b: ArrayLike) -> np.ndarray:
        """x with A x = b, b of shape (n,) or (n, k)."""
        return self._solve(self._rhs(b), "N")

    def solve_transposed(self, b: ArrayLike) -> np.ndarray:
        """x with A^T x = b (left vectors); InvalidInput where the factors have no transposed solve."""
        if not self.transposed:
            raise InvalidInput(f"solve_transposed: {self.method} {self.ordering} factorizations solve A x = b only")
        return self._solve(self._rhs(b), "T")

    def determinant_sign(self) -> int | None:
        """sign det(A) (+1, -1; 0 for a zero pivot) from SuperLU factors; None
        where the factors do not expose it (faer)."""
        lu = getattr(self._solver, "lu", self._solver)
        return superlu_determinant_sign(lu) if isinstance(lu, sla.SuperLU) else None

    def __repr__(self) -> str:
        return f"Factorization(method={self.method!r}, ordering={self.ordering!r}, n={self.n}, nnz={self.nnz})"


def _permutation_parity(p: np.ndarray) -> int:
    """0 for an even permutation, 1 for an odd one: n - (number of cycles), mod 2."""
    n = int(p.size)
    if n == 0:
        return 0
    g = sp.csr_matrix((np.ones(n), (np.arange(n), np.asarray(p))), shape=(n, n))
    cycles = connected_components(g, directed=True, connection="weak")[0]
    return (n - cycles) % 2


def superlu_determinant_sign(lu: sla.SuperLU) -> int:
    """sign det C of SuperLU factors Pr C Pc = L U (L unit lower triangular):
    sign(perm_r) sign(perm_c) prod sign U_ii; 0 for a zero or non-finite
    pivot. A symmetric permutation of C (the static-pivot orders) leaves it
    unchanged. Real factors only."""
    d = lu.U.diagonal()
    if np.iscomplexobj(d):
        raise InvalidInput(
            f"factorization: the determinant sign is defined for real matrices only, got dtype {d.dtype}"
        )
    if not np.all(np.isfinite(d)) or np.any(d == 0):
        return 0
    odd = int(np.count_nonzero(d < 0)) + _permutation_parity(lu.perm_r) + _permutation_parity(lu.perm_c)
    return -1 if odd % 2 else 1


def backward_error(A: SparseMatrix, x: np.ndarray, b: np.ndarray, anorm: float | None = None) -> float:
    """max|b - A x| / (||A||_inf max|x| + max|b|): the relative backward error
    of a solution x of A x = b (anorm: ||A||_inf when already known)."""
    if anorm is None:
        anorm = float(abs(A).sum(axis=1).max())
    return float(np.abs(b - A @ x).max() / (anorm * np.abs(x).max() + np.abs(b).max()))


def checked(
    A: sp.spmatrix,
    factor: Callable[[Any], Factorization],
    fallback: Callable[[Any], Factorization] | None = None,
    seed: int = 0,
) -> Factorization:
    """factor(A), checked by a random probe b (from `seed`): SingularMatrixError
    (with the number of empty rows and columns, each a known null direction)
    when its x = A^-1 b is not finite or grows by more than MAX_GROWTH (a tiny
    backward error proves nothing there: a singular K factors into tiny
    pivots whose huge x has one); one step of iterative refinement on every
    solve when the backward error is above REFINE_ABOVE; and where even that
    leaves it above 1e3 REFINE_ABOVE (tiny pivots of a static-pivot order),
    fallback(A) (partial pivoting), checked the same way."""
    fac = factor(A)
    probe = np.random.default_rng(seed + 7919).standard_normal(fac.n).astype(fac.dtype)
    with np.errstate(all="ignore"):
        try:
            x = fac._raw(probe, "N")
        except SingularMatrixError:
            x = np.full(fac.n, np.nan)
        anorm = float(abs(fac.A).sum(axis=1).max())
        finite = bool(np.all(np.isfinite(x)))
        growth = float(np.abs(x).max() * anorm / np.abs(probe).max()) if finite else np.inf
    if not growth <= MAX_GROWTH:
        raise SingularMatrixError(
            f"matrix: numerically singular: a probe solve grows by {growth:.1e} (limit {MAX_GROWTH:g}){_empty(fac.A)}"
        )
    fac.backward_error = backward_error(fac.A, x, probe, anorm)
    if fac.backward_error > REFINE_ABOVE:
        fac.refined = True
        fac.backward_error = backward_error(fac.A, fac._solve(probe, "N"), probe, anorm)
        if fac.backward_error > 1e3 * REFINE_ABOVE and fallback is not None:
            return checked(A, fallback, None, seed)
    return fac


def _empty(A: sp.spmatrix) -> str:
    A = sp.csr_matrix(A)
    rows = int(np.count_nonzero(np.diff(A.indptr) == 0))
    cols = int(A.shape[0] - np.count_nonzero(np.bincount(A.indices, minlength=A.shape[0])))
    return f"; {rows} empty rows and {cols} empty columns" if rows or cols else ""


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
