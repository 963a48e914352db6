from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import linalg
from ..errors import SingularMatrixError
from .problem import ReducedProblem

ZERO_SHIFT = 1e-8
#: a factorization reported singular is retried at sigma - SINGULAR_NUDGE * 10^a * ||D||, a = 0, 1, 2.
SINGULAR_NUDGE = 1e-8
#: ||C^-1 b|| ||C|| / ||b|| of a random probe b above which C = K - sigma M counts
#: as singular (a condition number ~1e12: the shift is on an eigenvalue).
MAX_GROWTH = 1e12
#: relative backward error of a sparse solve above which one step of iterative refinement is added.
REFINE_ABOVE = 1e-10


# ---------------------------------------------------------------- factorization
def superlu(A, diag_pivot_thresh: float = 0.0):
    """Default sparse LU: SuperLU with the minimum-degree ordering of A^T + A,
    symmetric mode and diagonal pivots. The structure of K - sigma M is
    symmetric, so this keeps the fill of a symmetric factorization (8 nnz(A)
    at 3N = 3e4 and 12 at 3e5, against 25 for COLAMD at 3e4). Row pivoting
    wrecks that ordering: plain `splu(A, permc_spec="MMD_AT_PLUS_A")`
    (threshold 1) ran for more than 14 minutes and 1.6 GB at 3N = 3e4, and
    even a threshold of 1e-6 took 17 GB at 3N = 3e5. Without pivoting the
    backward error is ~1e-12 instead of 1e-16: _ShiftInvert measures it with
    a probe and adds iterative refinement (or falls back to `superlu_pivoting`)
    when needed. Works for real and complex A."""
    return spla.splu(
        sp.csc_matrix(A),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=diag_pivot_thresh,
        options=dict(SymmetricMode=True),
    )


def superlu_pivoting(A):
    """SuperLU with COLAMD and partial pivoting: robust, 3x the fill; the
    fallback of the default when its probe shows a poor backward error."""
    return spla.splu(sp.csc_matrix(A), permc_spec="COLAMD")


METIS_FROM = 10_000
"""Dimension from which real shifts are factored by SuperLU on a METIS
nested-dissection order with static pivots (granstab.linalg, ordering
"metis") instead of SuperLU's minimum degree in symmetric mode: from ~1e4
DOFs on it factors and solves faster with less fill and memory
(benchmarks/bench_lu.py, bench_large.py)."""


def metis_superlu(A) -> linalg.Factorization:
    """SuperLU on a METIS nested-dissection order with static pivots
    (granstab.linalg): less fill and faster solves than the minimum degree
    order of `superlu` on large real matrices."""
    return linalg.factorize(A, method="superlu", ordering="metis")


def default_factorize(n: int, complex_shift: bool = False) -> Callable:
    """The sparse LU for an n x n shifted matrix (granstab.linalg is real only:
    complex shifts stay on SuperLU)."""
    if n >= METIS_FROM and not complex_shift:
        return metis_superlu
    return superlu


def _is_singular_error(exc: Exception) -> bool:
    return isinstance(exc, (ZeroDivisionError, FloatingPointError)) or "singular" in str(exc).lower()


class _ShiftInvert:
    """Applies (A - shift)^-1, A = S K S, through one factorization of
    C = K - shift M: (A - shift)^-1 x = M^1/2 C^-1 M^1/2 x. Optionally projects
    out the translation null space W (P = 1 - W W^T commutes with A).

    shift = 0 is moved to -ZERO_SHIFT * norm; a factorization reported
    singular (or one whose probe solve is not finite, or grows by more than
    MAX_GROWTH: a shift on an eigenvalue) is retried at
    shift - SINGULAR_NUDGE * 10^a * norm, a = 0, 1, 2. After factorization a
    random probe measures the backward error; above REFINE_ABOVE every solve
    gets one step of iterative refinement."""

    def __init__(
        self,
        red: ReducedProblem,
        shift,
        norm: float,
        factorize: Callable | None = None,
        W: np.ndarray | None = None,
        seed: int = 0,
    ):
        self.K = red.K.tocsc()
        self.mass = red.mass
        self.sq = np.sqrt(red.mass)
        self.n = self.K.shape[0]
        self.W = W if W is not None and W.shape[1] else None
        self.factorize = default_factorize(self.n, isinstance(shift, complex)) if factorize is None else factorize
        scale = norm if norm > 0 else 1.0
        if shift == 0:
            shift = -ZERO_SHIFT * scale
        self.requested = shift
        rng = np.random.default_rng(seed + 7919)
        probe = rng.standard_normal(self.n)
        last = None
        for attempt in range(4):
            s = shift if attempt == 0 else shift - SINGULAR_NUDGE * 10.0 ** (attempt - 1) * scale
            C = (self.K - s * sp.diags(self.mass)).tocsc()
            try:
                with np.errstate(all="ignore"):
                    fac = self.factorize(C)
                    x = fac.solve(probe.astype(C.dtype))
                if not np.all(np.isfinite(x)):
                    raise ZeroDivisionError("factorization has a zero pivot (non-finite solve)")
                growth = float(np.abs(x).max() * abs(C).sum(axis=1).max() / np.abs(probe).max())
                if growth > MAX_GROWTH:
                    # the shift sits on an eigenvalue: the operator would drown every other one in rounding
                    raise ZeroDivisionError(f"nearly singular (probe growth {growth:.1e})")
            except Exception as exc:
                if not _is_singular_error(exc):
                    raise
                last = exc
                continue
            self.shift, self.C, self.fac, self.attempts = s, C, fac, attempt
            anorm = float(abs(C).sum(axis=1).max())

            def backward(x_, C=C, anorm=anorm):
                r = probe - C @ x_
                return float(np.abs(r).max() / (anorm * np.abs(x_).max() + np.abs(probe).max()))

            self.backward_error = backward(x)
            self.refine = self.backward_error > REFINE_ABOVE
            if self.refine:
                refined = backward(x + fac.solve(probe - C @ x))
                if refined > 1e3 * REFINE_ABOVE and self.factorize is superlu:
                    self.fac = superlu_pivoting(C)  # tiny pivots: pivot by rows after all
                    self.backward_error = backward(self.fac.solve(probe.astype(C.dtype)))
                    self.refine = self.backward_error > REFINE_ABOVE
            self.solves = 0
            return
        raise SingularMatrixError(f"K - sigma M is singular at sigma = {shift!r} and after 3 nudges: {last}")

    def _csolve(self, b):
        x = self.fac.solve(b)
        if self.refine:
            x = x + self.fac.solve(b - self.C @ x)
        return x

    def __call__(self, X):
        """(A - shift)^-1 X, X of shape (n,) or (n, b)."""
        sq = self.sq if X.ndim == 1 else self.sq[:, None]
        if self.W is not None:
            X = X - self.W @ (self.W.T @ X)
        Y = sq * self._csolve(np.ascontiguousarray(sq * X) if X.ndim == 1 else np.asfortranarray(sq * X))
        self.solves += 1 if X.ndim == 1 else X.shape[1]
        if self.W is not None:
            Y = Y - self.W @ (self.W.T @ Y)
        return Y

    def solve_transposed(self, X):
        """(A - shift)^-T X (left vectors); needs a factorization with solve(b, trans='T')."""
        x = self.fac.solve(self.sq * X, trans="T")
        return self.sq * x


def _operator(si: _ShiftInvert, dtype) -> spla.LinearOperator:
    return spla.LinearOperator((si.n, si.n), matvec=si, matmat=si, dtype=dtype)
