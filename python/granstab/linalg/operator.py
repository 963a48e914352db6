"""The one shift-invert operator of granstab: (K - sigma M)^-1 through one
checked factorization, in the frame of D = M^-1 K or of its symmetric
scaling A = M^-1/2 K M^-1/2, and as a scipy LinearOperator for `eigs`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from numpy.typing import ArrayLike

from .._arrays import positive_array, real_number
from ..errors import SingularMatrixError
from .backends import _method_and_ordering, default_factorize, factorize, metis_superlu, superlu, superlu_pivoting
from .factorization import Factorization, SparseMatrix, checked, checked_matrix

#: sigma = 0 (K is singular: translations) is moved to -ZERO_SHIFT * ||D||.
ZERO_SHIFT = 1e-8
#: a factorization reported singular is retried at sigma - SINGULAR_NUDGE * 10^a * ||D||, a = 0, 1, 2.
SINGULAR_NUDGE = 1e-8


def _is_singular_error(exc: Exception) -> bool:
    return (
        isinstance(exc, (SingularMatrixError, ZeroDivisionError, FloatingPointError)) or "singular" in str(exc).lower()
    )


def as_factorization(fac: Any, A: sp.spmatrix) -> Factorization:
    """fac as a Factorization of A: itself if it is one, else wrapped (an
    object with solve(b) and, like scipy's SuperLU, solve(b, trans="T"))."""
    if isinstance(fac, Factorization):
        return fac
    nnz = int(fac.L.nnz + fac.U.nnz) if hasattr(fac, "L") else 0
    return Factorization(
        "plugged", type(fac).__name__, A, fac, nnz, hasattr(fac, "L"), transposed=isinstance(fac, sla.SuperLU)
    )


class ShiftInvert:
    """(K - shift M)^-1 through one factorization of C = K - shift M
    (M = diag(mass)), applied in either frame of D = M^-1 K:

        dynamical(x) = (D - shift)^-1 x = C^-1 M x
        scaled(x)    = (A - shift)^-1 x = M^1/2 C^-1 M^1/2 x,  A = M^-1/2 K M^-1/2

    scaled projects out the orthonormal null vectors W of A when given
    (P = 1 - W W^T commutes with A); solve_transposed is scaled's transpose.
    `solves` counts the right-hand sides solved.

    A random probe (from `seed`) checks the factorization
    (factorization.checked): a solve that is not finite or grows by more
    than MAX_GROWTH (a shift on an eigenvalue) counts as singular; a
    backward error above REFINE_ABOVE adds one step of iterative refinement
    to every solve, and where even that is poor the default SuperLU is
    replaced by SuperLU with partial pivoting. `factorize` may return any
    object with solve(b) (and solve(b, trans="T")), e.g. scipy's SuperLU:
    it is wrapped as a Factorization (as_factorization). Unless
    `exact`, shift = 0 is moved to -ZERO_SHIFT * norm and a singular shift
    is retried at shift - SINGULAR_NUDGE * 10^a * norm, a = 0, 1, 2 (`shift`
    is the one used, `requested` the one asked, `attempts` the nudges).
    Raises SingularMatrixError when no attempt factors."""

    def __init__(
        self,
        K: sp.spmatrix,
        mass: np.ndarray,
        shift: float | complex,
        factorize: Callable | None = None,
        *,
        norm: float = 0.0,
        W: np.ndarray | None = None,
        seed: int = 0,
        exact: bool = False,
    ):
        self.K = K.tocsc()
        self.mass = mass
        self.sq = np.sqrt(mass)
        self.n = self.K.shape[0]
        self.W = W if W is not None and W.shape[1] else None
        self.factorize = default_factorize(self.n, isinstance(shift, complex)) if factorize is None else factorize
        scale = norm if norm > 0 else 1.0
        if shift == 0 and not exact:
            shift = -ZERO_SHIFT * scale
        self.requested = shift
        last = None
        for attempt in range(1 if exact else 4):
            s = shift if attempt == 0 else shift - SINGULAR_NUDGE * 10.0 ** (attempt - 1) * scale
            try:
                self._factor(s, seed)
            except Exception as exc:
                if not _is_singular_error(exc):
                    raise
                last = exc
                continue
            self.attempts = attempt
            self.solves = 0
            return
        nudged = "" if exact else " and after 3 nudges"
        raise SingularMatrixError(f"K - sigma M is singular at sigma = {shift!r}{nudged}: {last}")

    def _factor(self, s, seed: int) -> None:
        """Factor C = K - s M through the one checking policy (factorization.checked:
        SingularMatrixError when the shift sits on an eigenvalue, refinement, and
        partial pivoting where the pivots of the default are poor)."""
        C = (self.K - s * sp.diags(self.mass)).tocsc()
        fallback = superlu_pivoting if self.factorize in (superlu, metis_superlu) else None
        fac = checked(C, lambda a: as_factorization(self.factorize(a), a), fallback, seed)
        self.shift, self.C, self.fac = s, C, fac
        self.backward_error, self.refine = fac.backward_error, fac.refined

    def _csolve(self, b):
        return self.fac.solve(b)

    def dynamical(self, X: np.ndarray) -> np.ndarray:
        """(D - shift)^-1 X = C^-1 M X, X of shape (n,) or (n, b)."""
        X = np.asarray(X)
        self.solves += 1 if X.ndim == 1 else X.shape[1]
        return self._csolve(self.mass * X if X.ndim == 1 else self.mass[:, None] * X)

    def scaled(self, X: np.ndarray) -> np.ndarray:
        """(A - shift)^-1 X, X of shape (n,) or (n, b), with W projected out."""
        sq = self.sq if X.ndim == 1 else self.sq[:, None]
        if self.W is not None:
            X = X - self.W @ (self.W.T @ X)
        Y = sq * self._csolve(np.ascontiguousarray(sq * X) if X.ndim == 1 else np.asfortranarray(sq * X))
        self.solves += 1 if X.ndim == 1 else X.shape[1]
        if self.W is not None:
            Y = Y - self.W @ (self.W.T @ Y)
        return Y

    __call__ = scaled

    @property
    def transposed(self) -> bool:
        """Whether solve_transposed is available (Factorization.transposed)."""
        return self.fac.transposed

    def solve_transposed(self, X: np.ndarray) -> np.ndarray:
        """(A - shift)^-T X (left vectors); InvalidInput where the factors have no transposed solve."""
        return self.sq * self.fac.solve_transposed(self.sq * X)


class _DynamicalOperator(sla.LinearOperator):
    """ShiftInvert.dynamical as a scipy LinearOperator (OPinv of eigs)."""

    def __init__(self, si: ShiftInvert):
        super().__init__(np.float64, (si.n, si.n))
        self.shift_invert = si
        self.factorization = si.fac

    def _matvec(self, x):
        return self.shift_invert.dynamical(x)

    def _matmat(self, X):
        return self.shift_invert.dynamical(X)

    @property
    def solves(self) -> int:
        """Right-hand sides solved since the factorization (ARPACK's operator applications)."""
        return self.shift_invert.solves


def shift_invert_operator(
    K: SparseMatrix, mass_diagonal: ArrayLike, sigma: float, method: str = "faer", ordering: str | None = None
) -> sla.LinearOperator:
    """x -> (K - sigma M)^-1 M x for M = diag(mass_diagonal), which is
    (D - sigma I)^-1 x for D = M^-1 K: pass it as OPinv to
    scipy.sparse.linalg.eigs(D, sigma=sigma, OPinv=...). The factorization
    is made once, here; `.factorization` holds it and `.solves` counts the
    right-hand sides solved since (ARPACK's operator applications). It is
    ShiftInvert.dynamical at exactly sigma (no nudge); a singular
    K - sigma M raises SingularMatrixError."""
    K = checked_matrix("K", K)
    n = K.shape[0]
    m = positive_array("mass_diagonal", mass_diagonal, (n,))
    sigma = real_number("sigma", sigma)
    method, ordering = _method_and_ordering(method, ordering)
    si = ShiftInvert(K, m, sigma, lambda C: factorize(C, method, ordering), exact=True)
    return _DynamicalOperator(si)
