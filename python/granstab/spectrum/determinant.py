"""The determinant-sign check of a slicing. For real K and M,
det(K - sigma M) = det(M) prod(lambda_i - sigma), and a complex pair
contributes |lambda - sigma|^2 > 0, so sign det(K - sigma M) = (-1)^(number
of REAL eigenvalues below sigma). The LU of each shift gives that sign for
free (determinant_sign); the real eigenvalues the slices found below each
shift must have its parity (parity_checks). Complex pairs escape it: for
them only the discs speak."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from ..linalg import superlu_determinant_sign

#: a real eigenvalue nearer a shift than this (relative to ||D||) makes its sign check inconclusive.
AMBIGUOUS = 1e-9


def determinant_sign(factorization: Any) -> int | None:
    """sign det(C) (+1 or -1; 0 for a zero pivot) of a matrix C from its sparse
    LU: a ShiftInvert (then C = K_r - shift M_r), a granstab.linalg
    Factorization, or a scipy SuperLU. None when the factorization does not
    expose its factors (faer)."""
    fac = getattr(factorization, "fac", factorization)
    if isinstance(fac, spla.SuperLU):
        return superlu_determinant_sign(fac)
    if hasattr(fac, "determinant_sign"):
        sign = fac.determinant_sign()
        return None if sign is None else int(sign)
    return None


def parity_checks(
    slices: Sequence[Any], lam: np.ndarray, translations: int = 0, scale: float = 1.0, bottom: bool = True
) -> list[dict]:
    """The determinant-sign checks of a slicing whose list `lam` holds every
    eigenvalue below the highest shift checked (the translations aside: they
    are exact zeros of K_r, counted below a positive shift). For each
    neighbouring pair of shifts a < b with known signs: the number of real
    eigenvalues found in (a, b) must have the parity of sign det(K_r - a M_r)
    * sign det(K_r - b M_r); the lowest shift is checked against the count
    below it (-1 to the count is the sign). Each check is a dict (a, b, found,
    sign, ok); ok is None when a real eigenvalue lies within AMBIGUOUS ||D||
    of a shift (its side is then a rounding question) or a sign is 0.
    bottom=False: `lam` starts at some Re lambda = lo below the lowest shift
    (a band), so only neighbouring shifts are compared."""
    real = np.sort(np.asarray(lam).real[np.asarray(lam).imag == 0])
    shifts = sorted((s for s in slices if s.sign is not None), key=lambda s: s.sigma)
    uniq: list[Any] = []
    for s in shifts:  # a repaired slice repeats its shift (and its sign)
        if not uniq or s.sigma != uniq[-1].sigma:
            uniq.append(s)

    def below(x):
        return int(np.searchsorted(real, x)) + (translations if x > 0 else 0)

    def unclear(x):
        return real.size > 0 and float(np.min(np.abs(real - x))) < AMBIGUOUS * scale

    signed = [(s.sigma, int(s.sign)) for s in uniq if s.sign is not None]
    out = []
    prev: tuple[float, int] | None = None
    for sigma, sign_b in signed:
        if prev is None and not bottom:
            prev = (sigma, sign_b)
            continue
        a, sign_a = (-math.inf, 1) if prev is None else prev
        found = below(sigma) - (0 if prev is None else below(a))
        sign = sign_a * sign_b
        ok = None if (sign == 0 or unclear(sigma) or (prev is not None and unclear(a))) else ((-1) ** found == sign)
        out.append(dict(a=a, b=sigma, found=found, sign=sign, ok=ok))
        prev = (sigma, sign_b)
    return out


# ------------------------------------------------------------ the k lowest
