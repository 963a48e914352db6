"""The shift-invert operator on a ReducedProblem, in the scaled frame, as
the eigen-solvers of this package use it. The sparse LUs and the operator
itself live in granstab.linalg (one ShiftInvert for granstab)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..linalg import ShiftInvert
from .problem import ReducedProblem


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
