"""Argument checks shared by the eigen-solvers, on granstab's one validator
family (granstab._arrays): each raises InvalidInput naming the argument and
its value."""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np
import scipy.sparse as sp

from .._arrays import positive_array, real_number
from ..errors import InvalidInput
from ..linalg import checked_matrix

#: a stiffness matrix as the solvers accept it: any scipy.sparse matrix or array, or a dense 2-D array
MatrixLike: TypeAlias = "sp.spmatrix | sp.sparray | np.ndarray"


def _check_matrix(K: MatrixLike) -> sp.csr_matrix:
    return checked_matrix("K", K, dense=True)


def _check_problem(K, mass_diagonal) -> tuple[sp.csr_matrix, np.ndarray]:
    K = _check_matrix(K)
    return K, positive_array("mass_diagonal", mass_diagonal, (K.shape[0],))


def _tolerance(value) -> float:
    """tol: a relative accuracy of the iterative solvers, in (0, 1)."""
    tol = real_number("tol", value)
    if not 0 < tol < 1:
        raise InvalidInput(f"tol: must be in (0, 1), got {tol}")
    return tol


def _band(band) -> tuple[float, float]:
    """band: (lo, hi) of Re lambda, finite, lo < hi."""
    try:
        lo, hi = float(band[0]), float(band[1])
        if len(band) != 2:
            raise ValueError
    except (TypeError, ValueError, IndexError):
        raise InvalidInput(f"band: expected (lo, hi), got {band!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InvalidInput(f"band: expected finite lo < hi, got {band!r}")
    return lo, hi
