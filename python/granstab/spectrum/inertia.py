"""The floor of a spectrum: every Re lambda of D is at least the lowest
eigenvalue of the symmetric pencil ((K + K^T) / 2, M) (Bendixson:
Re x*Kx = x*(K + K^T)/2 x), whose inertia an LDL^T factorization counts
exactly (symmetric_inertia)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import linalg
from .problem import StabilityProblem


class SymmetricFactor:
    """LDL^T of the symmetric pencil at a: (K_r + K_r^T)/2 - a M_r permuted
    symmetrically by METIS, factored by SuperLU in symmetric mode with
    diagonal pivots (row and column orders equal, so U = D L^T): its
    inertia (negative pivots) and its solves."""

    def __init__(self, prob: StabilityProblem, a: float, lu: spla.SuperLU, perm: np.ndarray):
        self.prob, self.a, self.lu, self.perm = prob, a, lu, perm

    @classmethod
    def of(cls, prob: StabilityProblem, a: float) -> SymmetricFactor | None:
        """None when the pencil is exactly singular at a or SuperLU left the
        diagonal (the count would not be an inertia)."""
        K = prob.reduced.K
        H = (0.5 * (K + K.T) - a * sp.diags(prob.reduced.mass)).tocsr()
        p = linalg.metis_order(H)
        try:
            lu = spla.splu(
                H[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
            )
        except RuntimeError:  # exactly singular: a is an eigenvalue of the pencil
            return None
        if not np.array_equal(lu.perm_r, lu.perm_c) or not np.all(np.isfinite(lu.U.diagonal())):
            return None
        return cls(prob, a, lu, p)

    def negative(self) -> int:
        """Number of eigenvalues of the pencil below a (Sylvester's law of inertia)."""
        return int(np.count_nonzero(self.lu.U.diagonal() < 0))

    def solve(self, B: np.ndarray) -> np.ndarray:
        """((K_r + K_r^T)/2 - a M_r)^-1 B, B of shape (n,) or (n, m)."""
        X = np.empty_like(B)
        X[self.perm] = self.lu.solve(np.asfortranarray(B[self.perm]))
        return X


def symmetric_inertia(prob: StabilityProblem, a: float) -> int | None:
    """Number of eigenvalues below `a` of the symmetric pencil ((K_r + K_r^T)/2,
    M_r), by Sylvester's law of inertia on an LDL^T (SymmetricFactor). When it
    is 0 no eigenvalue of D has Re lambda < a (Bendixson). None when SuperLU
    had to leave the diagonal (the count would not be an inertia)."""
    fac = SymmetricFactor.of(prob, a)
    return None if fac is None else fac.negative()
