"""Newton relaxation with the exact stability matrix.

At a state q with generalized forces f(q), the exact K = -df/dq of the core
(the history's response included) gives the Newton step K dq = f. The step is
applied through the same kinematic history rule that K differentiates
(Packing.displace), so near equilibrium the residual falls quadratically.

Where it helps: damped dynamics (the paper's path) and FIRE spend most of
their iterations on the last decades of max|f|. Run either to a loose
tolerance (`pre_tol`, where the path, and hence the history, is already
fixed to that precision), then let Newton finish in a few solves. The
finisher moves particles by about |K^-1 f| ~ pre_tol / k_soft, so it changes
the equilibrium by that much; `benchmarks/bench_aqs.py` measures it.

K is singular (two uniform translations; rattlers and, without friction, the
free spins have empty rows). Those DOFs are dropped (spectrum.live_dofs); the translations are
regularized by a tiny multiple of M (Levenberg-Marquardt), which leaves
directions that carry force untouched to relative order `regularization`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._arrays import count, real_number
from .errors import InvalidInput, SingularMatrixError
from .linalg import metis_order, static_lu, superlu
from .spectrum import live_dofs
from .spectrum import mass_vector as mass_diagonal  # (m, m, I0 m) per particle, docs/physics.md §4

PRE_RELAXATION = "damped"
"""The relax method that takes the state to pre_tol before the Newton steps."""
NEWTON_PARAMS = ("pre", "pre_tol", "regularization", "max_halvings", "factorize")
"""newton_relax's settings that Packing.relax(method="newton") passes on;
its other parameters go to the pre-relaxation."""
MAX_HALVINGS = 200
"""The most step halvings a line search may be allowed."""


@dataclass(frozen=True)
class NewtonReport:
    converged: bool
    iterations: int  # Newton steps
    factorizations: int  # LU factorizations (chord steps reuse the last one)
    pre_iterations: int  # iterations of the pre-relaxation (FIRE / damped)
    max_force: float
    history: tuple  # max|f| after each Newton step
    seconds: float
    reason: str


def _default_factorize(a):
    return superlu(a)  # minimum degree on A^T + A, symmetric mode


class OrderedFactorize:
    """The Newton factorization of the states near one state: SuperLU with
    static pivots on one METIS order of that state's K + eps M (computed
    once, at construction). The K of a nearby state has the same
    live DOFs and nearly the same pattern, for which that order keeps the
    fill low; at N = 500 a factorization takes 4.1 ms instead of the
    minimum-degree order's 7.0 ms (one ordering: 2.7 ms). A matrix of
    another size (a DOF gained or lost) gets the default factorization."""

    def __init__(self, packing):
        k = packing.stiffness_matrix().tocsr()
        live = live_dofs(k)
        self.order = metis_order(k[live][:, live]) if live.size else np.zeros(0, int)

    def __call__(self, a):
        if a.shape[0] != self.order.size or self.order.size == 0:
            return _default_factorize(a)
        # unchecked, as the default: K + eps M is singular but for eps by design (the
        # translations), which a probe of the LU would refuse
        return static_lu(a.tocsr(), self.order)


def _remove_translation(step, masses):
    """Drop the uniform translation of the connected particles (the null space
    that the regularization blows up): it moves nothing relative to anything.
    Rattlers (no stiffness, zero step) stay where they are."""
    s = step.reshape(-1, 3)
    moving = np.any(s[:, :2] != 0.0, axis=1)
    w = masses[moving, None]
    s[moving, :2] -= (w * s[moving, :2]).sum(axis=0) / w.sum()


@dataclass(frozen=True, eq=False)
class StateFactorization:
    """The LU of K + eps M of one state on its DOFs with stiffness (`live`)."""

    lu: object
    live: np.ndarray


def factor_state(packing, regularization: float = 1e-12, factorize=None) -> StateFactorization:
    """Factorization of `packing`'s regularized K, for newton_relax(start=...).
    Raises SingularMatrixError where even the regularized K is singular."""
    lu, live, reason = _factor(packing, mass_diagonal(packing), regularization, factorize or _default_factorize)
    if lu is None:
        raise SingularMatrixError(f"K of the state: {reason}")
    return StateFactorization(lu, live)


def _factor(packing, mdiag, regularization, factorize):
    """LU of K + eps M on the DOFs that have stiffness (rows or columns)."""
    k = packing.stiffness_matrix().tocsr()
    # K as the core stores it: a rattler's stored zeros keep it in the LU
    # (regularized by eps M, a zero step), whose structure, and so its
    # rounding, is then that of every earlier run
    live = live_dofs(k)
    kr = k[live][:, live]
    eps = regularization * float(np.abs(kr.diagonal()).max() / mdiag[live].max())
    try:
        return factorize((kr + sp.diags(eps * mdiag[live])).tocsc()), live, ""
    except (RuntimeError, ValueError) as exc:
        return None, live, f"factorization failed: {exc}"


def newton_relax(
    packing,
    tol: float,
    max_iter: int = 30,
    pre: str | None = PRE_RELAXATION,
    pre_tol: float = 1e-9,
    pre_max_iter: int = 2_000_000,
    regularization: float = 1e-12,
    max_halvings: int = 30,
    factorize=None,
    start=None,
    **pre_params,
) -> NewtonReport:
    """Relax `packing` in place to max|f| < tol (Packing.relax's: PAPER_TOL
    by default): `pre` ("fire", "damped" or None) to pre_tol, then Newton steps with a backtracking line search on
    |f|_2 (Armijo). start: a `StateFactorization` of a nearby state's K (e.g. the
    state before an AQS step) for the first chord steps. Returns a
    NewtonReport; never raises on non-convergence (the caller decides), but
    reports why it stopped."""
    tol = real_number("tol", tol, positive=True)
    pre_tol = real_number("pre_tol", pre_tol, positive=True)
    max_iter = count("max_iter", max_iter)
    regularization = real_number("regularization", regularization, minimum=0.0)
    max_halvings = count("max_halvings", max_halvings, maximum=MAX_HALVINGS)
    if pre not in (None, "fire", "damped"):
        raise InvalidInput(f"pre: expected 'fire', 'damped' or None, got {pre!r}")
    newton = _Newton(packing, regularization, max_halvings, _default_factorize if factorize is None else factorize)
    if start is not None:
        newton.lu, newton.live = start.lu, start.live
    if pre is not None and packing.max_force() >= max(tol, pre_tol):
        r = packing.relax(pre, tol=max(tol, pre_tol), max_iter=pre_max_iter, check=False, **pre_params)
        newton.pre_iterations = r.iterations
    f = packing.forces().ravel()
    fmax = packing.max_force()
    for it in range(max_iter + 1):
        if fmax < tol:
            return newton.report(True, it, fmax, "converged")
        if it == max_iter:
            break
        step = newton.chord_step(f, fmax)
        if step is None:
            step, failure = newton.full_step(f)
            if failure:
                return newton.report(False, it, fmax, failure)
        packing.displace(step.reshape(-1, 3))
        f = packing.forces().ravel()
        fmax = packing.max_force()
        newton.history.append(fmax)
    return newton.report(False, max_iter, fmax, f"max_iter = {max_iter} Newton steps did not reach tol")


class _Newton:
    """The state of one newton_relax: the last factorization (reused by
    chord steps), the counters and the history of max|f|."""

    def __init__(self, packing, regularization: float, max_halvings: int, factorize):
        self.packing, self.regularization, self.max_halvings, self.factorize = (
            packing,
            regularization,
            max_halvings,
            factorize,
        )
        self.mdiag = mass_diagonal(packing)
        self.lu = self.live = None
        self.factorizations = self.pre_iterations = 0
        self.history: list[float] = []
        self.t0 = time.perf_counter()

    def report(self, converged: bool, iterations: int, fmax: float, reason: str) -> NewtonReport:
        return NewtonReport(
            converged,
            iterations,
            self.factorizations,
            self.pre_iterations,
            fmax,
            tuple(self.history),
            time.perf_counter() - self.t0,
            reason,
        )

    def _solve(self, f: np.ndarray) -> np.ndarray:
        assert self.lu is not None  # factorized by full_step before any solve
        step = np.zeros(f.size)
        step[self.live] = self.lu.solve(f[self.live])
        _remove_translation(step, self.packing.masses)
        return step

    def chord_step(self, f: np.ndarray, fmax: float) -> np.ndarray | None:
        """A step with the last factorization, while it still contracts the
        residual by 2 per step (K changes by O(|dq|)); None otherwise."""
        if self.lu is None:
            return None
        step = self._solve(f)
        trial = self.packing.trial_forces(step.reshape(-1, 3))
        return step if np.linalg.norm(trial, axis=1).max() * 2.0 < fmax else None

    def full_step(self, f: np.ndarray) -> tuple[np.ndarray, str]:
        """A Newton step with a fresh factorization and a backtracking line
        search on |f|_2 (Armijo); (step, "") or (_, why it failed)."""
        self.lu, self.live, reason = _factor(self.packing, self.mdiag, self.regularization, self.factorize)
        if self.lu is None:
            return np.zeros(0), reason
        self.factorizations += 1
        step = self._solve(f)
        if not np.all(np.isfinite(step)):
            return step, "Newton step is not finite (K singular beyond the translations?)"
        norm0 = float(np.linalg.norm(f))
        alpha = 1.0
        for _ in range(self.max_halvings + 1):
            trial = self.packing.trial_forces((alpha * step).reshape(-1, 3))
            if np.linalg.norm(trial) <= (1.0 - 1e-4 * alpha) * norm0:
                return alpha * step, ""
            alpha *= 0.5
        return step, "line search failed: no step reduces |f| (a saddle or a non-smooth law?)"
