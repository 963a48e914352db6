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

from .backends import (
    METIS_FROM,
    ORDERINGS,
    default_factorize,
    factorize,
    faer_lu,
    metis_superlu,
    static_lu,
    superlu,
    superlu_pivoting,
)
from .factorization import (
    MAX_GROWTH,
    REFINE_ABOVE,
    Factorization,
    SparseMatrix,
    backward_error,
    checked,
    checked_matrix,
    superlu_determinant_sign,
)
from .operator import SINGULAR_NUDGE, ZERO_SHIFT, ShiftInvert, as_factorization, shift_invert_operator
from .ordering import metis_order

__all__ = [
    "MAX_GROWTH",
    "METIS_FROM",
    "ORDERINGS",
    "REFINE_ABOVE",
    "SINGULAR_NUDGE",
    "ZERO_SHIFT",
    "Factorization",
    "ShiftInvert",
    "SparseMatrix",
    "as_factorization",
    "backward_error",
    "checked",
    "checked_matrix",
    "default_factorize",
    "factorize",
    "faer_lu",
    "metis_order",
    "metis_superlu",
    "shift_invert_operator",
    "static_lu",
    "superlu",
    "superlu_determinant_sign",
    "superlu_pivoting",
]
