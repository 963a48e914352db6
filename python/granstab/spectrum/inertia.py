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


def symmetric_inertia(prob: StabilityProblem, a: float) -> int | None:
    """Number of eigenvalues below `a` of the symmetric pencil ((K_r + K_r^T)/2,
    M_r), by Sylvester's law of inertia on an LDL^T (SuperLU in symmetric mode
    with diagonal pivots, row and column orders equal, so U = D L^T). When it
    is 0 no eigenvalue of D has Re lambda < a (Bendixson). None when SuperLU
    had to leave the diagonal (the count would not be an inertia)."""
    K = prob.reduced.K
    H = (0.5 * (K + K.T) - a * sp.diags(prob.reduced.mass)).tocsr()
    p = linalg.metis_order(H)
    try:
        lu = spla.splu(
            H[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
        )
    except RuntimeError:  # exactly singular: a is an eigenvalue of the pencil
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    d = lu.U.diagonal()
    if not np.all(np.isfinite(d)):
        return None
    return int(np.count_nonzero(d < 0))
