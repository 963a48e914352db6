"""The problem every solver of this package works on: D = M^-1 K of one
state, reduced (empty DOFs dropped: exact zero modes), scaled to
A = M^-1/2 K M^-1/2, with its norm bound, Gershgorin interval, translation
null vectors and the inputs of its complex-pair threshold (StabilityProblem)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeAlias, TypeGuard, cast

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from .._arrays import real_number
from ..errors import InvalidInput
from ..linalg import ShiftInvert
from .checks import MatrixLike, _check_problem
from .threshold import SAFETY, complex_threshold


class PackingLike(Protocol):
    """What the spectrum reads of a packing (duck-typed, so this package never
    imports packing)."""

    @property
    def masses(self) -> np.ndarray: ...

    @property
    def model(self) -> Any: ...

    def stiffness_matrix(self, order: str = ..., linearization: str = ...) -> Any: ...

    def max_force(self) -> float: ...

    def contact_table(self) -> Any: ...


def mass_vector(packing: PackingLike) -> np.ndarray:
    """Diagonal of M in the particle-interleaved order: (m_i, m_i, I0 m_i) (docs/physics.md)."""
    m = packing.masses
    return np.column_stack([m, m, packing.model.I0 * m]).ravel()


def _is_packing(obj: object) -> TypeGuard[PackingLike]:
    """A packing-like object (duck-typed, so this package never imports packing)."""
    return hasattr(obj, "stiffness_matrix") and hasattr(obj, "masses") and hasattr(obj, "max_force")


def force_scale(packing: PackingLike) -> float:
    """Typical contact force (median |F_n| of touching contacts): the scale a
    residual force is measured against in complex_threshold."""
    fn = packing.contact_table()["fn"]
    fn = fn[fn > 0]
    return float(np.median(fn)) if fn.size else 1.0


_force_scale = force_scale


def dynamical_norm1(K: sp.spmatrix | sp.sparray, mass_diagonal: ArrayLike) -> float:
    """||M^-1 K||_1 (largest column sum), the cheap norm of D used for the
    complex-pair threshold of partial spectra."""
    return float((abs(K).T @ (1.0 / np.asarray(mass_diagonal))).max()) if K.nnz else 0.0


# --------------------------------------------------------------- the reduction
@dataclass(frozen=True, eq=False)
class ReducedProblem:
    """D with the DOFs whose row and column of K are empty dropped (reduce_problem)."""

    K: sp.csr_matrix  # K restricted to the kept DOFs
    mass: np.ndarray  # M diagonal of the kept DOFs
    kept: np.ndarray  # indices (into 3N) of the kept DOFs
    zero_modes: int  # number of DOFs dropped (each an exact zero mode)

    def shift_invert(
        self, shift, norm: float, factorize: Callable | None = None, W: np.ndarray | None = None, seed: int = 0
    ) -> ShiftInvert:
        """granstab.linalg's ShiftInvert of this problem: calling it applies
        (A - shift)^-1 (ShiftInvert.scaled) with the translations W projected
        out; shift = 0 is moved below 0 and a singular shift nudged (norm:
        the bound of ||D||)."""
        return ShiftInvert(self.K, self.mass, shift, factorize, norm=norm, W=W, seed=seed)


def live_dofs(K: sp.csr_matrix) -> np.ndarray:
    """The DOFs whose row or column of the CSR matrix K holds an entry, in
    order. The others (rattlers, frictionless rotations) are decoupled: each
    is an exact eigenvector e_j of D with eigenvalue 0 and carries no force.
    Stored zeros count as entries: eliminate them first to drop their DOFs."""
    n = K.shape[0]
    return np.flatnonzero((np.diff(K.indptr) > 0) | (np.bincount(K.indices, minlength=n) > 0))


def reduce_problem(K: MatrixLike, mass_diagonal: ArrayLike) -> ReducedProblem:
    """Drop every DOF of K without a nonzero entry (live_dofs after the
    stored zeros are eliminated), so the spectrum of D is that of the
    reduced D plus `zero_modes` zeros.
    Returns (K_reduced, mass_reduced, kept, zero_modes)."""
    K, m = _check_problem(K, mass_diagonal)
    K = K.copy()
    K.eliminate_zeros()
    n = K.shape[0]
    kept = live_dofs(K)
    Kr = K[kept][:, kept].tocsr() if kept.size < n else K
    return ReducedProblem(Kr, m[kept], kept, int(n - kept.size))


def _scaled(red: ReducedProblem):
    """A = S K S with S = M^-1/2 (sparse), and s = diag(S)."""
    s = 1.0 / np.sqrt(red.mass)
    A = sp.diags(s) @ red.K @ sp.diags(s)
    return A.tocsr(), s


def _bounds(A: sp.csr_matrix):
    """(2-norm bound sqrt(||A||_1 ||A||_inf), Gershgorin interval of Re lambda)."""
    absA = abs(A)
    rows = np.asarray(absA.sum(axis=1)).ravel()
    cols = np.asarray(absA.sum(axis=0)).ravel()
    d = A.diagonal()
    radius = rows - np.abs(d)
    norm = math.sqrt(float(rows.max()) * float(cols.max())) if A.nnz else 0.0
    if A.shape[0] == 0:
        return norm, 0.0, 0.0
    return norm, float(np.min(d - radius)), float(np.max(d + radius))


def _translations(red: ReducedProblem, n_full: int) -> np.ndarray:
    """Orthonormal null vectors of A from the uniform translations (x and y
    columns of the particle-interleaved order), kept only when K annihilates
    them from both sides (to rounding). Shape (n_reduced, t), t <= 2."""
    if n_full % 3 or red.K.shape[0] == 0:
        return np.zeros((red.K.shape[0], 0))
    scale = float(abs(red.K).sum(axis=1).max()) or 1.0
    out = []
    for a in (0, 1):
        t = (red.kept % 3 == a).astype(float)
        if not t.any():
            continue
        if np.abs(red.K @ t).max() <= 1e-10 * scale and np.abs(red.K.T @ t).max() <= 1e-10 * scale:
            w = np.sqrt(red.mass) * t
            out.append(w / np.linalg.norm(w))
    return np.column_stack(out) if out else np.zeros((red.K.shape[0], 0))


# ------------------------------------------------------------ the problem
@dataclass(frozen=True, eq=False)
class StabilityProblem:
    """D = M^-1 K of one state, prepared once for every eigen-solve of it:
    the reduced problem, its scaling A = S K_r S (S = M_r^-1/2), a bound of
    ||D||_2 and the Gershgorin interval of Re lambda (both from A), the
    translation null vectors, and what the complex-pair threshold needs (the
    state's residual force and typical contact force).

    Build it with `StabilityProblem.of(packing)` or `.of((K, mass_diagonal))`;
    every solver of this package accepts one in place of a packing."""

    K: sp.csr_matrix  # the full 3N x 3N stiffness matrix
    mass: np.ndarray  # diag M, full
    reduced: ReducedProblem
    A: sp.csr_matrix  # the scaled reduced matrix, similar to the reduced D
    scale: np.ndarray  # diag S
    norm: float  # sqrt(||A||_1 ||A||_inf) >= ||D||_2 (similarity aside)
    gershgorin: tuple[float, float]  # (lo, hi) containing Re lambda of every eigenvalue
    translations: np.ndarray  # (n_reduced, t) orthonormal null vectors of A, t <= 2
    max_force: float = 0.0  # max_i |f_i| of the state (0: ignore)
    force_scale: float | None = None  # median contact force (required when max_force > 0)

    @classmethod
    def of(
        cls,
        source: ProblemSource | MatrixLike,
        mass_diagonal: ArrayLike | None = None,
        *,
        max_force: float | None = None,
        force_scale: float | None = None,
        name: str = "source",
        linearization: str | None = None,
    ) -> StabilityProblem:
        """From a StabilityProblem (returned as is), a packing, a pair
        (K, mass_diagonal) or K with mass_diagonal. `name` is the caller's
        name of `source`, for the error message. linearization: of a
        packing's K, "exact" (default) or "paper" (Packing.stiffness_matrix);
        only with a packing."""
        if linearization is not None and not _is_packing(source):
            raise InvalidInput(f"linearization: only meaningful for a packing, got {type(source).__name__}")
        if isinstance(source, StabilityProblem):
            if mass_diagonal is not None:
                raise InvalidInput("mass_diagonal: must be None when a StabilityProblem is given")
            return source
        raw_K: Any
        raw_m: Any
        if _is_packing(source):
            if mass_diagonal is not None:
                raise InvalidInput("mass_diagonal: must be None when a packing is given")
            raw_K = source.stiffness_matrix(linearization=linearization or "exact")
            raw_m = mass_vector(source)
            max_force = source.max_force() if max_force is None else max_force
            force_scale = _force_scale(source) if force_scale is None else force_scale
        elif mass_diagonal is None:
            try:
                raw_K, raw_m = cast(Any, source)
            except (TypeError, ValueError):
                raise InvalidInput(
                    f"{name}: expected a packing, a StabilityProblem or a pair (K, mass_diagonal), "
                    f"got {type(source).__name__}"
                ) from None
        else:
            raw_K, raw_m = source, mass_diagonal
        K, m = _check_problem(raw_K, raw_m)
        max_force = 0.0 if max_force is None else real_number("max_force", max_force)
        red = reduce_problem(K, m)
        A, s = _scaled(red)
        norm, lo, hi = _bounds(A)
        W = _translations(red, K.shape[0])
        return cls(K, m, red, A, s, norm, (lo, hi), W, max_force, force_scale)

    @property
    def n_full(self) -> int:
        return int(self.K.shape[0])

    @property
    def n_reduced(self) -> int:
        return int(self.reduced.K.shape[0])

    @property
    def n_free(self) -> int:
        """Dimension left once the translations are deflated."""
        return self.n_reduced - int(self.translations.shape[1])

    def near_limit(self, block: int = 0) -> int:
        """The most eigenvalues one shift-invert solve gives: ARPACK (eigs_near,
        block = 0) two fewer than the free dimension, a Krylov-Schur of
        `block` vectors per step `block` fewer again."""
        return max(self.n_free - 2 - block, 0)

    @property
    def exact_zeros(self) -> int:
        """Zero eigenvalues known exactly: dropped DOFs and deflated translations."""
        return int(self.reduced.zero_modes + self.translations.shape[1])

    def pair_height_bound(self) -> float:
        """A bound of max |Im lambda| (Bendixson: |Im lambda| <= ||(A - A^T) / 2||_2):
        the smaller of the skew part's 1-norm (rigorous) and 1.05 x its
        2-norm by Lanczos (the margin covers the iteration's error, which is
        far smaller)."""
        S = 0.5 * (self.A - self.A.T).tocsr()
        S.eliminate_zeros()
        if S.nnz == 0:
            return 0.0
        one = float(abs(S).sum(axis=0).max())
        if min(S.shape) < 3:
            return one
        v0 = np.random.default_rng(0).standard_normal(S.shape[0])
        two = float(spla.svds(S, k=1, v0=v0, tol=1e-8, return_singular_vectors=False)[0])
        return min(one, 1.05 * two)

    def threshold(self, accuracy: float = 0.0, safety: float = SAFETY) -> float:
        """The complex-pair threshold of this state for a solver of relative
        eigenvalue accuracy `accuracy` (threshold.complex_threshold)."""
        return complex_threshold(self.norm, self.max_force, self.force_scale, accuracy=accuracy, safety=safety)


#: what every solver of this package accepts as its problem: a StabilityProblem,
#: a packing, or a pair (K, mass_diagonal)
ProblemSource: TypeAlias = "StabilityProblem | PackingLike | tuple[MatrixLike, ArrayLike]"
