"""Sparse LU factorizations for repeated solves of (K - sigma M) x = b:
Newton relaxation steps and shift-invert eigensolves of D = M^-1 K.

    >>> import numpy as np, scipy.sparse as sp
    >>> lu = factorize(sp.csr_matrix(np.array([[4.0, 1.0], [2.0, 3.0]])))
    >>> np.allclose(lu.solve(np.array([5.0, 5.0])), [1.0, 1.0])
    True

Two back ends: "faer" (granstab's Rust core, sequential, bit-reproducible)
and "superlu" (scipy.sparse.linalg.splu). `benchmarks/bench_lu.py` compares
their speed, fill and memory on jammed packings.
"""

from __future__ import annotations

import numbers

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from . import _core

#: Fill-reducing orderings of each method; the first is the default.
#: faer: "colamd" (faer's own; supernodal kernel for large fill) or "amd" (AMD
#: on A + A^T with faer's simplicial kernel: the least fill and the fastest
#: solves up to 3N ~ 3e4, but 36x slower to factor than colamd at 3N = 3e5).
#: superlu: scipy's permc_spec; MMD_AT_PLUS_A suits structurally symmetric A.
ORDERINGS = {
    "faer": ("colamd", "amd"),
    "superlu": ("MMD_AT_PLUS_A", "COLAMD", "MMD_ATA", "NATURAL"),
}


class Factorization:
    """LU factors of a square sparse matrix. `solve(b)` takes b of shape (n,)
    or (n, k) and returns x of the same shape with A x = b; `nnz` counts the
    nonzeros of L and U (for faer "colamd" an upper bound: faer keeps its
    supernodal storage private; `nnz_exact` says which)."""

    def __init__(self, method: str, ordering: str, n: int, solver, nnz: int, nnz_exact: bool):
        self.method, self.ordering, self.n = method, ordering, n
        self.nnz, self.nnz_exact = nnz, nnz_exact
        self._solver = solver

    def solve(self, b) -> np.ndarray:
        b = _right_hand_side(b, self.n)
        if self.method == "faer":
            return self._solver.solve(b)
        x = self._solver.solve(b)
        if not np.all(np.isfinite(x)):
            raise ValueError("matrix: numerically singular: the solution overflowed to inf or NaN")
        return x

    def __repr__(self) -> str:
        return f"Factorization(method={self.method!r}, ordering={self.ordering!r}, n={self.n}, nnz={self.nnz})"


def _right_hand_side(b, n: int) -> np.ndarray:
    try:
        b = np.asarray(b)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"b: expected an array of numbers ({exc})") from None
    if not (np.issubdtype(b.dtype, np.floating) or np.issubdtype(b.dtype, np.integer)):
        raise TypeError(f"b: expected real numbers, got dtype {b.dtype}")
    if b.ndim not in (1, 2) or b.shape[0] != n:
        raise ValueError(f"b: expected shape ({n},) or ({n}, k), got {b.shape}")
    b = np.ascontiguousarray(b, dtype=np.float64)
    if not np.all(np.isfinite(b)):
        raise ValueError("b: values must be finite (found NaN or inf)")
    return b


def _square_matrix(name: str, A) -> sp.csr_matrix:
    """A checked CSR copy of A: float64, canonical (sorted, no duplicates)."""
    if not sp.issparse(A):
        raise TypeError(f"{name}: expected a scipy.sparse matrix, got {type(A).__name__}")
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"{name}: expected a square matrix, got shape {A.shape}")
    if A.shape[0] == 0:
        raise ValueError(f"{name}: the matrix is empty")
    if not (np.issubdtype(A.dtype, np.floating) or np.issubdtype(A.dtype, np.integer)):
        raise TypeError(f"{name}: expected a real matrix, got dtype {A.dtype}")
    A = sp.csr_matrix(A, dtype=np.float64, copy=True)
    A.sum_duplicates()
    A.sort_indices()
    if not np.all(np.isfinite(A.data)):
        raise ValueError(f"{name}: values must be finite (found NaN or inf)")
    return A


def _method_and_ordering(method, ordering) -> tuple[str, str]:
    if method not in ORDERINGS:
        raise ValueError(f"method: unknown {method!r} (use 'faer' or 'superlu')")
    ordering = ORDERINGS[method][0] if ordering is None else ordering
    if ordering not in ORDERINGS[method]:
        raise ValueError(f"ordering: {ordering!r} is not one of {method}'s {ORDERINGS[method]}")
    return method, ordering


def factorize(A, method: str = "faer", ordering: str | None = None) -> Factorization:
    """LU factors of the square sparse matrix A (any scipy.sparse format).
    method "faer" (orderings "colamd", "amd") or "superlu" (scipy permc_spec,
    default "MMD_AT_PLUS_A"). Raises ValueError for a singular matrix."""
    method, ordering = _method_and_ordering(method, ordering)
    A = _square_matrix("A", A)
    n = A.shape[0]
    if method == "faer":
        lu = _core.SparseLU(A.data, A.indices.astype(np.int64), A.indptr.astype(np.int64), n, ordering)
        return Factorization(method, ordering, n, lu, lu.nnz_factors, lu.nnz_exact)
    try:
        lu = sla.splu(A.tocsc(), permc_spec=ordering)
    except RuntimeError as exc:  # "Factor is exactly singular"
        raise ValueError(f"matrix: {exc}") from None
    return Factorization(method, ordering, n, lu, lu.L.nnz + lu.U.nnz, True)


def shift_invert_operator(K, mass_diagonal, sigma, method: str = "faer", ordering: str | None = None) -> sla.LinearOperator:
    """x -> (K - sigma M)^-1 M x for M = diag(mass_diagonal), which is
    (D - sigma I)^-1 x for D = M^-1 K: pass it as OPinv to
    scipy.sparse.linalg.eigs(D, sigma=sigma, OPinv=...). The factorization
    is made once, here; `.factorization` holds it."""
    K = _square_matrix("K", K)
    n = K.shape[0]
    try:
        m = np.asarray(mass_diagonal, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"mass_diagonal: expected an array of numbers ({exc})") from None
    if m.shape != (n,):
        raise ValueError(f"mass_diagonal: expected shape ({n},), got {m.shape}")
    if not np.all(np.isfinite(m)) or np.any(m <= 0):
        raise ValueError("mass_diagonal: masses must be finite and positive")
    if isinstance(sigma, bool) or not isinstance(sigma, numbers.Real):
        raise TypeError(f"sigma: expected a real number, got {type(sigma).__name__}")
    sigma = float(sigma)
    if not np.isfinite(sigma):
        raise ValueError(f"sigma: must be finite, got {sigma}")
    lu = factorize(K - sigma * sp.diags(m, format="csr"), method, ordering)

    def apply(x):
        x = np.asarray(x)
        return lu.solve(m * x if x.ndim == 1 else m[:, None] * x)

    op = sla.LinearOperator((n, n), matvec=apply, matmat=apply, dtype=np.float64)
    op.factorization = lu
    return op
