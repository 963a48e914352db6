"""Argument checks shared by the eigen-solvers: one family, one exception
type (ValueError naming the argument)."""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp


def _check_matrix(K) -> sp.csr_matrix:
    if sp.issparse(K):
        if np.iscomplexobj(K.data if hasattr(K, "data") else np.zeros(0)):
            raise ValueError("K: must be real")
        K = sp.csr_matrix(K, dtype=float)
    else:
        a = np.asarray(K)
        if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
            raise ValueError(f"K: expected a real matrix, got dtype {a.dtype}")
        if np.iscomplexobj(a):
            raise ValueError("K: must be real")
        if a.ndim != 2:
            raise ValueError(f"K: expected a 2-D matrix, got shape {a.shape}")
        K = sp.csr_matrix(a.astype(float))
    if K.shape[0] != K.shape[1]:
        raise ValueError(f"K: must be square, got shape {K.shape}")
    if K.shape[0] == 0:
        raise ValueError("K: empty matrix")
    if not np.all(np.isfinite(K.data)):
        bad = np.flatnonzero(~np.isfinite(K.data))[0]
        row = int(np.searchsorted(K.indptr, bad, side="right") - 1)
        raise ValueError(f"K: contains NaN or infinite entries (first in row {row})")
    return K


def _check_mass(mass_diagonal, n: int) -> np.ndarray:
    m = np.asarray(mass_diagonal)
    if not np.issubdtype(m.dtype, np.number) or np.iscomplexobj(m):
        raise ValueError(f"mass_diagonal: expected real numbers, got dtype {m.dtype}")
    m = m.astype(float)
    if m.shape != (n,):
        raise ValueError(f"mass_diagonal: expected shape ({n},) to match K, got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(
            f"mass_diagonal: contains NaN or infinite entries (first at {int(np.argmax(~np.isfinite(m)))})"
        )
    if np.any(m <= 0):
        raise ValueError(f"mass_diagonal: must be positive (entry {int(np.argmax(m <= 0))} is {m[m <= 0][0]})")
    return m


def _check_problem(K, mass_diagonal):
    K = _check_matrix(K)
    return K, _check_mass(mass_diagonal, K.shape[0])


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value}")
    return value


def _count(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value}")
    return int(value)
