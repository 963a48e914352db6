"""Every eigenvalue of D by LAPACK: O(n^3), the reference for small packings."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .problem import ProblemSource, StabilityProblem
from .result import Spectrum, _sorted
from .threshold import SAFETY


def dense_eigenvalues(problem: StabilityProblem) -> np.ndarray:
    """Eigenvalues of the reduced D (no zeros of dropped DOFs), by LAPACK
    on the dense scaled matrix A (no eigenvectors)."""
    if problem.n_reduced == 0:
        return np.zeros(0, complex)
    return sla.eigvals(problem.A.toarray(), check_finite=False, overwrite_a=True)


@dataclass(frozen=True, eq=False)
class DenseEigenpairs:
    """Every eigenvalue of the reduced D and its right eigenvector in the
    reduced scaled space (column j of `vectors` is w_j; the D-vector is
    u = S w)."""

    values: np.ndarray
    vectors: np.ndarray


def dense_eigenpairs(problem: StabilityProblem) -> DenseEigenpairs:
    """Eigenvalues of the reduced D and its right eigenvectors in the
    reduced scaled space (columns w, D-vector u = S w), by LAPACK."""
    if problem.n_reduced == 0:
        return DenseEigenpairs(np.zeros(0, complex), np.zeros((0, 0), complex))
    values, vectors = sla.eig(problem.A.toarray(), check_finite=False, overwrite_a=True)
    return DenseEigenpairs(values, vectors)


def dense_spectrum(
    packing_or_matrices: ProblemSource,
    *,
    max_force: float | None = None,
    force_scale: float | None = None,
    safety: float = SAFETY,
) -> Spectrum:
    """All eigenvalues of D by LAPACK (no eigenvectors): the reduced problem's
    dense A = M^-1/2 K M^-1/2 (similar to D) through scipy.linalg.eigvals,
    plus the removed exact zeros. O((3N)^3): small packings only.

    packing_or_matrices: a packing (its max_force and median contact force set
    the threshold), a StabilityProblem, or (K, mass_diagonal) (threshold from
    rounding only, unless max_force and force_scale are given)."""
    prob = StabilityProblem.of(
        packing_or_matrices, max_force=max_force, force_scale=force_scale, name="packing_or_matrices"
    )
    lam = np.concatenate([dense_eigenvalues(prob), np.zeros(prob.reduced.zero_modes)])
    return Spectrum(
        _sorted(lam),
        prob.threshold(safety=safety),
        "dense",
        (-math.inf, math.inf),
        prob.reduced.zero_modes,
        dict(norm_bound=prob.norm, dimension=prob.n_full, reduced_dimension=prob.n_reduced, complete=True),
    )
