"""The back ends of granstab.linalg, each returning a Factorization: faer's
sparse LU (the Rust core: sequential, bit-reproducible), SuperLU in
symmetric mode on its minimum-degree order, SuperLU with partial pivoting,
and SuperLU with static pivots on a METIS order. `factorize` is the checked
entry point (factorization.checked); the back-end constructors below it
(`superlu`, `superlu_pivoting`, `metis_superlu`) are what the eigen-solvers
and Newton plug in."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from numpy.typing import ArrayLike

from .. import _core
from ..errors import InvalidInput, SingularMatrixError
from .factorization import Factorization, SparseMatrix, checked, checked_matrix
from .ordering import _metis_order

#: Fill-reducing orderings of each method; the first is the default.
#: faer: "colamd" (faer's own; supernodal kernel for large fill) or "amd" (AMD
#: on A + A^T with faer's simplicial kernel: the least fill and the fastest
#: solves up to 3N ~ 3e4, but its simplicial factorization falls far behind
#: colamd's supernodal one at 3N = 3e5: benchmarks/README.md, "bench_lu.py").
#: superlu: scipy's permc_spec (MMD_AT_PLUS_A suits structurally symmetric
#: A), or "metis" / "metis-dofs": nested dissection with static pivoting
#: (module docstring).
ORDERINGS = {
    "faer": tuple(_core.lu_orderings()),
    "superlu": ("MMD_AT_PLUS_A", "COLAMD", "MMD_ATA", "NATURAL", "metis", "metis-dofs"),
}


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
    """LU factors of the square sparse matrix A (any scipy.sparse format),
    checked by a probe (factorization.checked). method "faer" (orderings
    "colamd", "amd") or "superlu" (scipy permc_spec, default
    "MMD_AT_PLUS_A"; or "metis" / "metis-dofs": nested dissection with
    static pivoting, falling back to faer's partial pivoting where its
    pivots are poor). permutation: with "metis", an order computed before
    (metis_order of a matrix with the same pattern, e.g. the previous
    state's: the pattern changes only with the contact list), so that many
    factorizations pay for one ordering. Raises SingularMatrixError for a
    singular matrix."""
    method, ordering = _method_and_ordering(method, ordering)
    A = checked_matrix("A", A)
    perm = None
    if permutation is not None:
        if not ordering.startswith("metis"):
            raise InvalidInput(
                f"permutation: only for the static-pivot orderings 'metis', 'metis-dofs', got {ordering!r}"
            )
        perm = np.asarray(permutation)
        if perm.shape != (A.shape[0],) or not np.array_equal(np.sort(perm), np.arange(A.shape[0])):
            raise InvalidInput(f"permutation: expected a permutation of range({A.shape[0]})")
    if method == "faer":
        return checked(A, lambda a: faer_lu(a, ordering))
    if ordering.startswith("metis"):
        order = _metis_order(A, merge_rows=ordering == "metis") if perm is None else perm
        return checked(A, lambda a: static_lu(a, order, ordering), lambda a: faer_lu(a, "colamd"))
    return checked(A, lambda a: _superlu_factorization(a, ordering, permc_spec=ordering))


def faer_lu(A: sp.csr_matrix, ordering: str = "colamd") -> Factorization:
    """faer's sparse LU of the checked CSR matrix A (no probe)."""
    lu = _core.SparseLU(A.data, A.indices.astype(np.int64), A.indptr.astype(np.int64), A.shape[0], ordering)
    return Factorization("faer", ordering, A, lu, lu.nnz_factors, lu.nnz_exact, transposed=False)


class _StaticLU:
    """SuperLU factors of A[p][:, p] with the pivots on the diagonal
    (symmetric mode, diag_pivot_thresh = 0, no column reordering): solves
    A x = b (or A^T x = b)."""

    def __init__(self, A: sp.csr_matrix, perm: np.ndarray):
        self.A, self.perm = A, perm
        self.inv = np.empty_like(perm)
        self.inv[perm] = np.arange(perm.size)
        self.lu = _splu(A[perm][:, perm], permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        # A = P^T A[p][:, p] P, so A^T x = b is A[p][:, p]^T (P x) = P b as well
        return self.lu.solve(b[self.perm], trans=trans)[self.inv]


def static_lu(A: sp.csr_matrix, perm: np.ndarray, ordering: str = "metis") -> Factorization:
    """SuperLU with static pivots on the symmetric permutation `perm` (no probe)."""
    lu = _StaticLU(A, perm)
    return Factorization("superlu", ordering, A, lu, lu.lu.nnz, False, transposed=True)


def _superlu_factorization(A: SparseMatrix, ordering: str, **options: Any) -> Factorization:
    lu = _splu(A, **options)
    return Factorization("superlu", ordering, A, lu, lu.L.nnz + lu.U.nnz, True, transposed=True)


def superlu(A: SparseMatrix, diag_pivot_thresh: float = 0.0) -> Factorization:
    """Default sparse LU: SuperLU with the minimum-degree ordering of A^T + A,
    symmetric mode and diagonal pivots. The structure of K - sigma M is
    symmetric, so this keeps the fill of a symmetric factorization (8 nnz(A)
    at 3N = 3e4 and 12 at 3e5, against 25 for COLAMD at 3e4). Row pivoting
    wrecks that ordering: plain `splu(A, permc_spec="MMD_AT_PLUS_A")`
    (threshold 1) ran for more than 14 minutes and 1.6 GB at 3N = 3e4, and
    even a threshold of 1e-6 took 17 GB at 3N = 3e5. Without pivoting the
    backward error is ~1e-12 instead of 1e-16: ShiftInvert checks it with a
    probe (factorization.checked) and refines or falls back to
    `superlu_pivoting` when needed. Real and complex A; unchecked (no probe);
    raises SingularMatrixError for an exactly singular A."""
    options = dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=diag_pivot_thresh, options=dict(SymmetricMode=True))
    return _superlu_factorization(A, "MMD_AT_PLUS_A symmetric", **options)


def superlu_pivoting(A: SparseMatrix) -> Factorization:
    """SuperLU with COLAMD and partial pivoting: robust, but COLAMD orders
    the columns alone, so it fills more than a symmetric ordering does
    (benchmarks/README.md, "bench_lu.py"); the fallback of the static-pivot
    back ends when their probe shows a poor backward error. Real and complex A."""
    return _superlu_factorization(A, "COLAMD", permc_spec="COLAMD")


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
    (unchecked; ShiftInvert checks it): less fill and faster solves than the
    minimum degree order of `superlu` on large real matrices."""
    A = sp.csr_matrix(A)
    return static_lu(A, _metis_order(A, merge_rows=True))


def default_factorize(n: int, complex_shift: bool = False) -> Callable[[SparseMatrix], Factorization]:
    """The sparse LU for an n x n shifted matrix (the METIS order is real
    only: complex shifts stay on SuperLU's minimum degree)."""
    if n >= METIS_FROM and not complex_shift:
        return metis_superlu
    return superlu
