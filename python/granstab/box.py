"""Box: the Lees-Edwards box of a packing (docs/physics.md §2), a square
periodic cell of side L (`box_side`, the name of the side everywhere) whose second lattice vector is tilted by the shear
strain. Every number comes from the core (granstab._core): the strain
reduced modulo 1 (half away from zero), the minimum image and the wrap, so
Python and Rust never disagree on which image is nearest."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from ._arrays import float_array, real_number, renamed, renamed_property
from .state import image_counts


@dataclass(frozen=True, init=False)
class Box:
    """Side L (box_side) and shear strain gamma (any real: the lattice of
    gamma and gamma +- 1 is the same). The keyword L= is the side's old
    name, accepted for one version."""

    box_side: float
    gamma: float = 0.0

    def __init__(self, box_side: float | None = None, gamma: float = 0.0, *, L: float | None = None):
        box_side = renamed("box_side", box_side, "L", L, "Box")
        object.__setattr__(self, "box_side", real_number("box_side", box_side, positive=True))
        object.__setattr__(self, "gamma", real_number("gamma", gamma))

    L = renamed_property("Box", "L", "box_side")

    @property
    def reduced_gamma(self) -> float:
        """gamma - k, k the integer nearest gamma (ties away from zero), in [-1/2, 1/2]."""
        return _core.reduced_gamma(self.gamma)

    @property
    def lattice(self) -> np.ndarray:
        """Rows a1 = (L, 0) and a2 = (g L, L), g the reduced strain."""
        return np.array([[self.box_side, 0.0], [self.reduced_gamma * self.box_side, self.box_side]])

    def min_image(self, d) -> np.ndarray:
        """The nearest periodic images of the differences d (n, 2) (or one (2,))."""
        d = np.asarray(d)
        one = d.ndim == 1
        rows = float_array("d", d.reshape(1, -1) if one else d, (None, 2))
        out = _core.min_image(rows, self.box_side, self.gamma)
        return out[0] if one else out

    def wrap(self, positions) -> tuple[np.ndarray, np.ndarray]:
        """(wrapped, images): positions (n, 2) mapped into [0, L)^2, and the
        int64 image counts (nx, ny) with positions = wrapped + nx a1 + ny a2."""
        return _core.wrap(float_array("positions", positions, (None, 2)), self.box_side, self.gamma)

    def unwrap(self, wrapped, images) -> np.ndarray:
        """The inverse of wrap."""
        w = float_array("wrapped", wrapped, (None, 2))
        return _core.unwrap(w, image_counts(images, w.shape[0]), self.box_side, self.gamma)
