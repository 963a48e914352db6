"""The records the solvers return, and the two facts every spectrum shares:
which eigenvalues are complex pairs, and their growth rates."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import overload

import numpy as np


def pairs_of(eigenvalues: np.ndarray, threshold: float) -> np.ndarray:
    """The member with Im > threshold of each complex pair, sorted by (Re, Im)."""
    lam = np.asarray(eigenvalues)
    c = lam[lam.imag > threshold]
    return c[np.lexsort((c.imag, c.real))]


@overload
def growth_rate(lam: complex) -> float: ...


@overload
def growth_rate(lam: np.ndarray | Sequence[complex]) -> np.ndarray: ...


def growth_rate(lam: complex | np.ndarray | Sequence[complex]) -> float | np.ndarray:
    """omega_i = |Im sqrt(lambda)|: the growth rate of the unstable mode of
    the pair lambda (either member; paper §III.B), 0 for a real lambda >= 0;
    a float for a scalar, an array for an array."""
    out = np.abs(np.sqrt(np.asarray(lam, dtype=complex)).imag)
    return float(out) if out.ndim == 0 else out


class _CallableArray(np.ndarray):
    """An array that can still be called like the method it replaced (one
    version): Spectrum.pairs and growth_rates were methods, as Census's are
    properties."""

    def __call__(self) -> np.ndarray:
        warnings.warn(
            "Spectrum.pairs and Spectrum.growth_rates are properties (as Census's): drop the ()",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.view(np.ndarray)


@dataclass(frozen=True)
class Spectrum:
    """Eigenvalues of D (complex, sorted by Re then Im).

    threshold: |Im| above which an eigenvalue is a member of a complex pair
      (complex_threshold); method: "dense" or "slice"; band: (lo, hi), the
      interval of Re lambda in which the list is complete ((-inf, inf): the
      whole spectrum); zero_modes: exact zeros from DOFs with empty rows and
      columns (included in eigenvalues); info: solver details.
    """

    eigenvalues: np.ndarray
    threshold: float
    method: str
    band: tuple[float, float]
    zero_modes: int
    info: dict = field(default_factory=dict, compare=False)

    def __len__(self) -> int:
        return int(self.eigenvalues.size)

    @property
    def pairs(self) -> np.ndarray:
        """The member with Im > threshold of each complex pair, sorted by Re."""
        return pairs_of(self.eigenvalues, self.threshold).view(_CallableArray)

    @property
    def growth_rates(self) -> np.ndarray:
        """omega_i = Im sqrt(lambda) of each pair (the order of `pairs`)."""
        return growth_rate(pairs_of(self.eigenvalues, self.threshold)).view(_CallableArray)

    @property
    def complete(self) -> bool:
        return bool(self.info.get("complete", True))


def _sorted(lam: np.ndarray) -> np.ndarray:
    lam = np.asarray(lam, dtype=complex)
    return lam[np.lexsort((lam.imag, lam.real))]
