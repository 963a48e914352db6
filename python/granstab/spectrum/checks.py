"""Argument checks shared by the eigen-solvers, on granstab's one validator
family (granstab._arrays): each raises InvalidInput naming the argument and
its value."""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np
import scipy.sparse as sp

from .._arrays import count, positive_array, real_number
from ..errors import InvalidInput

#: a stiffness matrix as the solvers accept it: any scipy.sparse matrix or array, or a dense 2-D array
MatrixLike: TypeAlias = "sp.spmatrix | sp.sparray | np.ndarray"


def _check_matrix(K: MatrixLike) -> sp.csr_matrix:
    if sp.issparse(K):
        if np.iscomplexobj(K.data if hasattr(K, "data") else np.zeros(0)):
            raise InvalidInput(f"K: must be real, got dtype {K.dtype}")
        K = sp.csr_matrix(K, dtype=float)
    else:
        a = np.asarray(K)
        if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
            raise InvalidInput(f"K: expected a real matrix, got dtype {a.dtype}")
        if np.iscomplexobj(a):
            raise InvalidInput(f"K: must be real, got dtype {a.dtype}")
        if a.ndim != 2:
            raise InvalidInput(f"K: expected a 2-D matrix, got shape {a.shape}")
        K = sp.csr_matrix(a.astype(float))
    if K.shape[0] != K.shape[1]:
        raise InvalidInput(f"K: must be square, got shape {K.shape}")
    if K.shape[0] == 0:
        raise InvalidInput(f"K: empty matrix, got shape {K.shape}")
    if not np.all(np.isfinite(K.data)):
        bad = np.flatnonzero(~np.isfinite(K.data))[0]
        row = int(np.searchsorted(K.indptr, bad, side="right") - 1)
        raise InvalidInput(f"K: contains NaN or infinite entries (first in row {row}: {K.data[bad]})")
    return K


def _check_problem(K, mass_diagonal) -> tuple[sp.csr_matrix, np.ndarray]:
    K = _check_matrix(K)
    return K, positive_array("mass_diagonal", mass_diagonal, (K.shape[0],))


def _real(name: str, value) -> float:
    """A finite real number (bool refused)."""
    return real_number(name, value)


def _count(name: str, value, minimum: int = 1) -> int:
    """An integer (bool refused) of at least `minimum` (default 1)."""
    return count(name, value, minimum)


def _tolerance(value) -> float:
    """tol: a relative accuracy of the iterative solvers, in (0, 1)."""
    tol = _real("tol", value)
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
