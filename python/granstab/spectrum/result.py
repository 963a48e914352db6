from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


# ---------------------------------------------------------------- the result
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
    band: tuple
    zero_modes: int
    info: dict = field(default_factory=dict, compare=False)

    def __len__(self) -> int:
        return int(self.eigenvalues.size)

    def pairs(self) -> np.ndarray:
        """The member with Im > threshold of each complex pair, sorted by Re."""
        lam = self.eigenvalues
        c = lam[lam.imag > self.threshold]
        return c[np.lexsort((c.imag, c.real))]

    def growth_rates(self) -> np.ndarray:
        """omega_i = Im sqrt(lambda) of each pair (same order as pairs())."""
        return np.sqrt(self.pairs().astype(complex)).imag

    @property
    def complete(self) -> bool:
        return bool(self.info.get("complete", True))


def _sorted(lam: np.ndarray) -> np.ndarray:
    lam = np.asarray(lam, dtype=complex)
    return lam[np.lexsort((lam.imag, lam.real))]
