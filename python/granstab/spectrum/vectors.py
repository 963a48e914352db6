"""Eigenvectors in the full 3N space (normalized, phase fixed) and the two
products that compare them: the paper's scalar product and the Hermitian
overlap."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInput
from .problem import ReducedProblem


def _normalize_columns(U: np.ndarray) -> np.ndarray:
    """Unit 2-norm, phase: the largest-magnitude entry real and positive."""
    U = np.asarray(U, dtype=complex)
    single = U.ndim == 1
    U = U[:, None] if single else U
    idx = np.argmax(np.abs(U), axis=0)
    ph = U[idx, np.arange(U.shape[1])]
    ph = np.where(np.abs(ph) > 0, ph / np.abs(ph), 1.0)
    U = U / ph
    U = U / np.linalg.norm(U, axis=0)
    return U[:, 0] if single else U


def _full(red: ReducedProblem, n_full: int, W_red: np.ndarray) -> np.ndarray:
    """Reduced vectors (scaled space) -> unit vectors of D in the full 3N space."""
    U = np.zeros((n_full,) + W_red.shape[1:], dtype=complex)
    s = 1.0 / np.sqrt(red.mass)
    U[red.kept] = (s[:, None] * W_red) if W_red.ndim == 2 else s * W_red
    return _normalize_columns(U)


# ---------------------------------------------------------------- products
def _vector(name: str, v) -> np.ndarray:
    v = np.asarray(v)
    if v.ndim != 1:
        raise InvalidInput(f"{name}: expected a 1-D vector, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidInput(f"{name}: contains NaN or infinite entries")
    return v.astype(complex)


def _checked_pair(caller: str, u, v):
    """u, v as complex 1-D vectors of one shape, and |u| |v| > 0."""
    u, v = _vector("u", u), _vector("v", v)
    if u.shape != v.shape:
        raise InvalidInput(f"{caller}: u and v have different shapes {u.shape} and {v.shape}")
    den = np.linalg.norm(u) * np.linalg.norm(v)
    if den == 0:
        raise InvalidInput(f"{caller}: zero vector")
    return u, v, den


def scalar_product(u: ArrayLike, v: ArrayLike) -> float:
    """The paper's <u|v> = |sum_j u_j v_j| (no complex conjugate, docs/physics.md
    §6, paper §V.B) of unit vectors (divided by |u| |v|, so any normalization
    gives the same). For the two members of a complex pair (u and conj u) it
    is 1; it tends to 1 as two real modes approach their collision at gamma_c."""
    a, b, den = _checked_pair("scalar_product", u, v)
    return float(abs(np.sum(a * b)) / den)


def overlap(u: ArrayLike, v: ArrayLike) -> float:
    """|u^H v| / (|u| |v|): the Hermitian overlap, to follow one mode from strain to strain."""
    a, b, den = _checked_pair("overlap", u, v)
    return float(abs(np.vdot(a, b)) / den)
