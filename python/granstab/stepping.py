"""The AQS step (docs/physics.md §6): copy, affine shear, relaxation. One
function for the main run (granstab.aqs), the probes of event bracketing
(granstab.bracketing) and replays of a stored run.

The relaxation of a step is a `Relaxation` bound to the state before the
step: "fire", "damped" and "newton" relax the sheared copy on their own;
"tangent" follows the linear response of the state before the step (its
first Newton step is the tangent predictor dq = K^-1 f of the affine state,
the next ones reuse that LU) and is what makes a bracketing probe cheap: the
K of the state before the step is factored once per step and serves the
main step and every probe inside it alike, so they stay one function of
the strain (TangentRelax).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from ._arrays import choice, count, real_number
from .errors import SingularMatrixError
from .newton import OrderedFactorize, StateFactorization, factor_state, newton_relax
from .packing import STEP_RELAX_METHODS, Packing, RelaxResult


class TangentRelax:
    """Relaxation of states sheared from `before` along its linear response.

    Newton's chord steps with the LU of K(before) (regularized): on the
    affine state the first is the tangent predictor dq = K^-1 f, the
    non-affine response of `before` to the strain; the next ones correct the
    O(dgamma^2) rest, a fresh factorization with a line search taking over
    where the chords stop halving the residual (a contact born, broken or
    sliding). One LU per AQS step serves the main step and every bracketing
    probe inside it, and the relaxed state is a smooth function of the
    strain between contact changes. If Newton does not reach tol in
    `max_iter` steps (no equilibrium near the predictor: a plastic event),
    FIRE goes on from where it stopped (FIRE alone where K(before) has
    nothing to factor: no contacts). Deterministic: the same `before` and
    strain give the same state, bit for bit."""

    def __init__(self, before, tol: float, max_iter: int = 40):
        self.tol = real_number("tol", tol, positive=True)
        self.relaxation = Relaxation("tangent", self.tol)  # what rebinds it to a copy of `before` (worker processes)
        self.max_iter = count("max_iter", max_iter, minimum=1)
        self.factorize = OrderedFactorize(before)  # every LU of the step on before's METIS order
        try:
            self.start: StateFactorization | None = factor_state(before, factorize=self.factorize)
        except SingularMatrixError:  # no stiffness to factor (no contacts): FIRE does it all
            self.start = None

    def __call__(self, packing):
        iterations = 0
        if self.start is not None:
            rep = newton_relax(
                packing, tol=self.tol, max_iter=self.max_iter, pre=None, start=self.start, factorize=self.factorize
            )
            if rep.converged:
                return RelaxResult(True, rep.iterations, rep.max_force, float("nan"), "tangent")
            iterations = rep.iterations
        r = packing.relax("fire", tol=self.tol)  # ConvergenceError if FIRE runs out of budget too
        return RelaxResult(True, iterations + r.iterations, r.max_force, r.dt, "tangent")


@dataclass(frozen=True)
class Relaxation:
    """How each AQS step is relaxed: `method` (STEP_RELAX_METHODS) to
    max|f| < tol. bind(before) gives the callable that relaxes a packing
    sheared from `before` in place."""

    method: str
    tol: float

    def __post_init__(self):
        choice("method", self.method, STEP_RELAX_METHODS)
        real_number("tol", self.tol, positive=True)

    def bind(self, before: Packing) -> Callable[[Packing], RelaxResult]:
        """The relaxation of packings sheared from `before`; the result's
        `relaxation` attribute is this Relaxation (so that a worker process
        can bind it to its own copy of `before`)."""
        if self.method == "tangent":
            return TangentRelax(before, self.tol)
        return _OwnRelaxation(self)


class _OwnRelaxation:
    """A relaxation that needs nothing of the state before the step."""

    def __init__(self, relaxation: Relaxation):
        self.relaxation = relaxation

    def __call__(self, packing) -> RelaxResult:
        return packing.relax(self.relaxation.method, tol=self.relaxation.tol)


@dataclass(frozen=True)
class AQSStep:
    """One step: the packing it started from, the relaxed packing after it,
    the relaxation's result, the seconds spent shearing and relaxing, and
    the relaxation bound to `before` (which relaxes any sub-step of it)."""

    before: Packing
    after: Packing
    relaxation: RelaxResult
    seconds_shear: float
    seconds_relax: float
    relax: Callable[[Packing], RelaxResult]


def step(
    p: Packing, dgamma: float, relax: Relaxation | Callable, *, rebuild: bool = True, threads: int | None = None
) -> AQSStep:
    """One AQS step from `p`, which is not changed: a copy is sheared by
    dgamma and relaxed by `relax` (a Relaxation, bound to the state before
    the step, or a callable relax(packing) -> RelaxResult).

    rebuild: start from Packing.from_state(p.state) rather than p itself, so
    that the step is the same whether p was reached by running or read back
    from a file (what makes a resumed run identical to an uninterrupted one).
    threads: of the rebuilt packing (default: p's)."""
    before = Packing.from_state(p.state, p.model, threads=p.threads if threads is None else threads) if rebuild else p
    after = before.copy()
    t0 = time.perf_counter()
    after.shear(dgamma)
    t1 = time.perf_counter()
    bound = relax.bind(before) if isinstance(relax, Relaxation) else relax
    r = bound(after)
    t2 = time.perf_counter()
    return AQSStep(before, after, r, t1 - t0, t2 - t1, bound)
