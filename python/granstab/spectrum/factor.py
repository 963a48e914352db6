"""The sparse LU of K - sigma M and the shift-invert operator, as the
eigen-solvers of this package use them: granstab.linalg holds both (one
ShiftInvert for granstab); _ShiftInvert applies it to a ReducedProblem in
the scaled frame."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..linalg import (
    MAX_GROWTH,
    METIS_FROM,
    REFINE_ABOVE,
    SINGULAR_NUDGE,
    ZERO_SHIFT,
    ShiftInvert,
    default_factorize,
    metis_superlu,
    superlu,
    superlu_pivoting,
)
from .problem import ReducedProblem

__all__ = [
    "MAX_GROWTH",
    "METIS_FROM",
    "REFINE_ABOVE",
    "SINGULAR_NUDGE",
    "ZERO_SHIFT",
    "ShiftInvert",
    "_ShiftInvert",
    "default_factorize",
    "metis_superlu",
    "superlu",
    "superlu_pivoting",
]


class _ShiftInvert(ShiftInvert):
    """ShiftInvert of a reduced problem; calling it applies (A - shift)^-1
    (ShiftInvert.scaled) with the translations W projected out; shift = 0 is
    moved below 0 and a singular shift nudged (norm: the bound of ||D||)."""

    def __init__(
        self,
        red: ReducedProblem,
        shift,
        norm: float,
        factorize: Callable | None = None,
        W: np.ndarray | None = None,
        seed: int = 0,
    ):
        super().__init__(red.K, red.mass, shift, factorize, norm=norm, W=W, seed=seed)
