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
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from ..errors import InvalidInput

#: a real eigenvalue nearer a shift than this (relative to ||D||) makes its sign check inconclusive.
AMBIGUOUS = 1e-9


def _permutation_parity(p: np.ndarray) -> int:
    """0 for an even permutation, 1 for an odd one: n - (number of cycles), mod 2."""
    n = int(p.size)
    if n == 0:
        return 0
    g = sp.csr_matrix((np.ones(n), (np.arange(n), np.asarray(p))), shape=(n, n))
    cycles = connected_components(g, directed=True, connection="weak")[0]
    return (n - cycles) % 2


def _superlu_of(fac):
    """The scipy SuperLU object whose determinant equals that of the factored
    matrix (through granstab.linalg.Factorization and its symmetric METIS
    permutation, which leaves the determinant unchanged), or None."""
    for _ in range(3):
        if isinstance(fac, spla.SuperLU):
            return fac
        if hasattr(fac, "lu") and hasattr(fac, "perm"):  # linalg._StaticLU: A[p][:, p]
            fac = fac.lu
        elif hasattr(fac, "_solver"):  # linalg.Factorization
            fac = fac._solver
        else:
            return None
    return fac if isinstance(fac, spla.SuperLU) else None


def determinant_sign(factorization: Any) -> int | None:
    """sign det(C) (+1 or -1; 0 for a zero pivot) of a matrix C from its sparse
    LU: a _ShiftInvert (then C = K_r - shift M_r), a scipy SuperLU, a
    granstab.linalg.Factorization on SuperLU, or anything with a
    `determinant_sign()` method. SuperLU factors Pr C Pc = L U with L unit
    lower triangular, so sign det C = sign(perm_r) sign(perm_c) prod sign U_ii.
    None when the factorization does not expose its factors (faer)."""
    fac = getattr(factorization, "fac", factorization)
    if hasattr(fac, "determinant_sign"):
        return int(fac.determinant_sign())
    lu = _superlu_of(fac)
    if lu is None:
        return None
    d = lu.U.diagonal()
    if np.iscomplexobj(d):
        raise InvalidInput(
            f"factorization: the determinant sign is defined for real matrices only, got dtype {d.dtype}"
        )
    if not np.all(np.isfinite(d)) or np.any(d == 0):
        return 0
    odd = int(np.count_nonzero(d < 0)) + _permutation_parity(lu.perm_r) + _permutation_parity(lu.perm_c)
    return -1 if odd % 2 else 1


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
