"""Bracketing of the birth or death of a complex pair inside one AQS step
(paper §III.C, §V.B).

The function. For a strain g in the step (g0, g1], the probe state q(g) is
one AQS sub-step from the saved state `before` (strain g0) to g, relaxed:
q(g1) is the main run's state after the step and q(g0) is `before`. On q(g)
the colliding pair spans a two-dimensional invariant subspace of D (a
complex pair's Re u, Im u; the two colliding real modes), well conditioned
even where the eigenvectors are not; its 2 x 2 Rayleigh-Ritz matrix h gives
the signed squared gap

    Delta(g) = (lambda_1 - lambda_2)^2 = (h11 - h22)^2 + 4 h12 h21,

> 0 on the real side (the real splitting squared), < 0 on the complex side
(-(2 Im lambda)^2), smooth through the collision and to first order linear
in g - gamma_c (the square-root law). Each probe also classifies the pair
(complex iff |Im lambda| exceeds granstab.spectrum.complex_threshold, i.e.
Delta < -4 tau^2): the classification, not the value of Delta, decides on
which side of the event a probe lies.

The root-find is granstab.rootfind.find_event (Brent-Dekker on the
classified signed squared gap, never leaving a valid bracket).

Why every probe starts from `before`. A start nearer the probed strain
relaxes in fewer FIRE iterations, but then a probe depends on the order of
the probes before it, and frictional contacts remember the path (slip
during the relaxation truncates their history): the states of one event
sampled different branches and Delta was not one function. The earlier
dyadic sub-step tree (each probe one sub-step from the bracket's lower end)
put 20 of 387 events of an N = 500 run exactly on its dyadic points, with
exponents near 0. From `before`, Delta(g) is one function, the two step
ends need no relaxation, states are shared between the events of a step by
their strain (`StepStates`), and the events are independent of each other
(`bracket_events` may run them in worker processes). A resumed run reproduces
every probe bit for bit: each depends only on `before`, on g and on the
event's own deterministic sequence of probes.

Following the pair. In a crowded spectrum (hundreds of pairs at N = 500) a
third eigenvalue is often nearer the pair's mean than one of its members,
so the pair is not "the two eigenvalues nearest the shift": each probe
iterates a block of six and keeps the two-dimensional invariant subspace
nearest the reference (spectrum.pair.match_pair), the reference being the
nearest probe on the complex side (`_Follower`).

Cost. A probe is one relaxation from `before` (the step's "tangent" chord
steps on one LU of K(before), ~3.5 ms at N = 500; where the chords stall, as
for about half the probes of a crowded step, a fresh LU on before's METIS
order and a few more chords, ~13 ms), one LU of K - sigma M and two to
twelve block solves (spectrum.pair.PairSolver): ~17 ms early in a run,
~25 ms late (CPU seconds under load). An event
takes about 11 probes: ~6 of the root-find (Delta is linear only within
~1e-7 .. 1e-5 of gamma_c at N = 500 and bends, kinks or turns over beyond,
so the first probes are mostly bisection steps into that window), ~4 fit
probes and the census's value at the complex end. The real end is not
probed (_unprobed_end), so every event's first probe bisects the step and
the events of a step share that state. The events of a step are
independent: `EventPool` spreads them over worker processes while the AQS
run goes on with the next step's relaxation and census (granstab.aqs).
benchmarks/README.md ("bench_step.py", "bench_workers.py") has the
measurements.

Exponent fits. The root-find leaves its probes within the precision of
gamma_c and at the step ends, too near or too far for the square-root law,
so up to `fit_probes` more per side are placed at geometrically spaced
distances across FIT_WINDOW from the root (role "fit"; fewer where
root-find probes already lie there), and `summarize_event` fits only the
probes within that window (beyond it the pair's path curves: the pair meets
its own death or another mode). An event where Delta does not go to zero
at the bracket (the pair appears or vanishes through a jump of the relaxed
state, not a collision) has no square-root law: its exponents are left out
(nan).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import re
import sys
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass

import numpy as np

from ._arrays import count
from .budget import AUTO_WORKERS_FROM, AUTO_WORKERS_MAX, usable_cores
from .errors import InvalidInput, SimulationError
from .packing import Packing
from .records import Unpackable
from .rootfind import Probe, find_event, secant_root
from .spectrum import StabilityProblem, complex_threshold, force_scale, mass_vector
from .spectrum.pair import PairSolver, arpack_pair, subspace_pair
from .square_root_law import fit_square_root
from .stepping import step as aqs_step

FIT_WINDOW = (0.5, 100.0)
"""Distances |g - gamma_c| of the exponent fits, in units of the bracket
precision (5e-10 .. 1e-7 by default; the root-find's last probes usually
serve as the nearest ones, gamma_c being known far better than the
precision where Delta is linear). At N = 500 the splitting of a pair
follows the square root from the rounding floor up to 1e-7 .. 1e-5 and
then curves (the pair's own death or a neighbouring mode is that near):
over 1e-5 .. 1e-4 the median local slope of the earlier probes was 0.42 on
the complex side and 0.55 on the real side."""
JUMP_RATIO = 30.0
"""An event is a jump, not a collision, when |Delta| at the bracket ends
exceeds JUMP_RATIO times the linear law fitted on that side predicts."""


@dataclass(frozen=True)
class EventBracket(Unpackable):
    """bracket_event's result: the bracket (lo, hi], every probe (with its
    role) and the relaxed state at hi."""

    lo: float
    hi: float
    probes: list
    state: object


def _classified(gamma, mean, gap2, thr, role="root") -> Probe:
    """A Probe from the pair's mean eigenvalue and its Delta."""
    delta = math.sqrt(abs(gap2))
    if gap2 < -4.0 * thr * thr:
        return Probe(gamma, True, complex(mean, 0.5 * delta), delta, gap2, role)
    return Probe(gamma, False, complex(mean), delta, gap2, role)


def _real_basis(u) -> np.ndarray:
    """(n, 2) real columns spanning a pair: (Re u, Im u) of a complex vector, or the columns given."""
    u = np.asarray(u)
    return np.column_stack([u.real, u.imag]) if u.ndim == 1 else np.asarray(u, float)


def _state_threshold(q, norm: float) -> float:
    """The complex-pair threshold of state q (its residual and force scale; the event's bound of ||D||)."""
    return complex_threshold(norm, q.max_force(), force_scale(q))


def probe_pair(p, lam_ref: complex, basis) -> tuple[Probe, np.ndarray]:
    """The pair at the state p alone (no event around it): subspace iteration
    with p's own LU from `basis` (a complex pair vector u_r + i u_i or two
    real columns), then ARPACK if that does not converge. Returns (Probe,
    the pair's basis as a complex vector b_1 + i b_2)."""
    prob = StabilityProblem.of(p)
    start = _real_basis(basis)
    est = subspace_pair(prob, lam_ref.real, start) or arpack_pair(prob, complex(lam_ref), start, prob.threshold())
    pr = _classified(p.gamma, est.mean, est.gap2, prob.threshold())
    return pr, est.basis[:, 0] + 1j * est.basis[:, 1]


# ------------------------------------------------------- states and events
class StepStates:
    """Relaxed states of one AQS step keyed by strain, each one sub-step
    from `before` (a deterministic function of its strain), shared by all
    the events of the step. `after`, if given, is the main run's state at
    the end of the step (saves its relaxation). Safe to use from threads:
    a state asked for twice at once is computed once."""

    def __init__(self, before, relax, after=None, max_particles: float = 2e8):
        self.before, self.relax = before, relax
        self.states = {before.gamma: before}
        if after is not None:
            self.states[after.gamma] = after
        self.capacity = max(2, int(max_particles // before.n))
        self._lock = threading.Lock()
        self._busy: dict[float, threading.Event] = {}
        self._problems: dict[float, StabilityProblem] = {}

    def problem(self, gamma: float) -> StabilityProblem:
        """The StabilityProblem of the state at gamma (kept: only the step's
        ends are asked for, as the events' reference states)."""
        with self._lock:
            prob = self._problems.get(gamma)
        if prob is None:
            prob = StabilityProblem.of(self.at(gamma))
            with self._lock:
                self._problems.setdefault(gamma, prob)
        return prob

    def at(self, gamma: float):
        with self._lock:
            q = self.states.get(gamma)
            wait = self._busy.get(gamma) if q is None else None
            if q is None and wait is None:
                self._busy[gamma] = threading.Event()
        if q is not None:
            return q
        if wait is not None:
            wait.wait()
            q = self.states.get(gamma)
            return q if q is not None else self.at(gamma)
        q = aqs_step(self.before, gamma - self.before.gamma, self.relax, rebuild=False).after
        with self._lock:
            if len(self.states) < self.capacity:
                self.states[gamma] = q
            self._busy.pop(gamma).set()
        return q


class _Follower:
    """One event's probes of the pair. Each new probe starts from the pair's
    subspace at the complex probe nearest in strain (the census vector
    before any): complex pairs are few and unambiguous, so the pair's
    identity is carried from the census along the complex side and across
    gamma_c, where the pair's subspace is continuous. A real-side reference
    would not do: two real modes that are not the pair can be matched at the
    far end of the step (a third eigenvalue nearer than the partner), and
    every probe started from there would follow them. The solver is
    spectrum.PairSolver (the probe's own LU on the event's one METIS order,
    from the nearest probe's block); its fallbacks a fresh block on the
    reduced problem, then ARPACK.
    Deterministic."""

    def __init__(self, states: StepStates, gamma: float, lam_ref: complex, u_ref):
        self.states = states
        # (strain, complex?, eigenvalue, the pair's basis, its converged block) of every probe so far
        self.known: list[tuple[float, bool, complex, np.ndarray, np.ndarray | None]] = [
            (gamma, True, complex(lam_ref), _real_basis(u_ref), None)
        ]
        ref = states.at(gamma)
        self.norm, self.mass = states.problem(gamma).norm, mass_vector(ref)
        self.solver = PairSolver(ref.stiffness_matrix())
        self.methods: dict[str, int] = {}

    def __call__(self, gamma: float, role: str = "root") -> Probe:
        pool = [k for k in self.known if k[1]] or self.known
        _, _, lam, start, context = min(pool, key=lambda k: (abs(k[0] - gamma), k[0]))
        q = self.states.at(gamma)
        thr = _state_threshold(q, self.norm)
        est = self.solver.solve(q.stiffness_matrix(), self.mass, lam.real, self.norm, start, context)
        if est is None:
            prob = StabilityProblem.of(q)
            est = subspace_pair(prob, lam.real, start) or arpack_pair(prob, lam, start, thr)
        self.methods[est.method] = self.methods.get(est.method, 0) + 1
        pr = _classified(gamma, est.mean, est.gap2, thr, role)
        self.known.append((gamma, pr.complex_, pr.lam, est.basis, est.context))
        return pr


def _census_end(gamma: float, lam_ref: complex) -> Probe:
    """The probe at the step end where the pair is complex, from the
    census's eigenvalue of that state (dense LAPACK or a certified sparse
    solve, as exact as a probe's own solve): no second solve of a state the
    census has just solved."""
    lam = complex(lam_ref)
    delta = 2.0 * abs(lam.imag)
    return Probe(gamma, True, lam, delta, -(delta**2), "end")


def _unprobed_end(gamma: float, birth: bool) -> Probe:
    """The step end where the pair is real, on the side the step assigns it,
    without a Delta: not probed. That probe is the costliest of an event
    (its start, the pair's block at the other end, is a whole step away) and
    buys Brent one interpolation point far outside the window where Delta
    is linear; without it the first probe bisects the step (measured with
    the census's end: benchmarks/README.md, "bench_step.py"). Not part of
    the event's probes."""
    return Probe(gamma, not birth, complex(math.nan), math.nan, math.nan, "end")


def fit_distances(n: int, precision: float) -> np.ndarray:
    """n geometrically spaced distances from gamma_c across FIT_WINDOW."""
    near, far = FIT_WINDOW[0] * precision, FIT_WINDOW[1] * precision
    return np.geomspace(near, far, n) if n > 1 else np.array([math.sqrt(near * far)])[:n]


def _fit_probes(probes, root, g0, g1, n, precision, follow):
    """Probes on each side at fit_distances, except where a probe of that
    side already lies within a factor 1.5 of the distance."""
    out = []
    for sign in (-1.0, 1.0):
        have = [abs(p.gamma - root) for p in probes if (p.gamma - root) * sign > 0]
        for s in fit_distances(n, precision):
            g = root + sign * s
            if g0 < g < g1 and not any(abs(math.log(h / s)) < math.log(1.5) for h in have if h > 0):
                out.append(follow(g, "fit"))
    return out


def bracket_event(
    before,
    gamma_after: float,
    precision: float,
    relax,
    lam_ref: complex,
    u_ref,
    birth: bool,
    states: StepStates | None = None,
    *,
    method: str = "brent",
    fit_probes: int = 3,
    after=None,
    tree: StepStates | None = None,
):
    """find_event for a packing: probes are states of `states` (one sub-step
    from `before`, relaxed), the pair followed from (lam_ref, u_ref) given at
    the step end where it is complex (after a birth, before a death: that
    end's probe is the census's, _census_end; the other end is not probed,
    _unprobed_end). Then
    `fit_probes` probes per side at fit_distances for the exponent fits.
    Returns (lo, hi, probes, state at hi); probes carry their role.
    (`tree`: the old name of `states`, accepted for one version.)"""
    if tree is not None:
        warnings.warn("bracket_event(tree=...) is deprecated: use states", DeprecationWarning, stacklevel=2)
        states = tree if states is None else states
    states = states if states is not None else StepStates(before, relax, after)
    g0, g1 = before.gamma, gamma_after
    g_complex, g_real = (g1, g0) if birth else (g0, g1)
    follow = _Follower(states, g_complex, lam_ref, u_ref)
    ends = {g_complex: _census_end(g_complex, lam_ref), g_real: _unprobed_end(g_real, birth)}
    found = find_event(g0, g1, follow, birth, precision, method, ends=(ends[g0], ends[g1]))
    probes = [ends[g_complex], *found.probes]
    probes += _fit_probes(probes, found.root, g0, g1, fit_probes, precision, follow)
    return EventBracket(found.lo, found.hi, probes, states.at(found.hi))


def bracket_events(
    before,
    gamma_after: float,
    precision: float,
    relax,
    events,
    *,
    after=None,
    workers: int = 1,
    pool: EventPool | None = None,
    method: str = "brent",
    fit_probes: int = 3,
):
    """bracket_event for every event of one step, events = [(lam_ref, u_ref,
    birth), ...], sharing the step's states. With `pool` (or `workers` > 1,
    a pool for this call alone) the events are bracketed side by side in
    worker processes, each rebuilding `before` and `after` from their states
    and binding relax.relaxation to its copy (relax: a bound
    stepping.Relaxation). Results in the order of `events`, identical for
    any number of workers: a probe depends only on `before`, its strain and
    its event's own sequence of probes."""
    count("workers", workers, minimum=1)
    if pool is None and workers > 1 and len(events) > 1:
        with EventPool(workers) as own:
            return bracket_events(
                before, gamma_after, precision, relax, events, after=after, pool=own, method=method,
                fit_probes=fit_probes,
            )  # fmt: skip
    return submit_events(
        before, gamma_after, precision, relax, events, after=after, pool=pool, method=method, fit_probes=fit_probes
    ).result()


def submit_events(
    before, gamma_after: float, precision: float, relax, events, *, after=None, pool=None, method="brent", fit_probes=3
) -> EventsInFlight:
    """bracket_events without waiting: with a pool the events go to its
    workers and the caller goes on (granstab.aqs takes the next step's
    census meanwhile); without one they are bracketed here and now.
    `.result()` gives bracket_events' list."""
    if pool is not None and events:
        return pool.submit(before, gamma_after, precision, relax, events, after, method, fit_probes)
    states = StepStates(before, relax, after)
    done = [
        bracket_event(
            before, gamma_after, precision, relax, lam, u, birth, states, method=method, fit_probes=fit_probes
        )
        for lam, u, birth in events
    ]
    return EventsInFlight(done=done)


class EventsInFlight:
    """The events of one step, bracketed or on their way (submit_events)."""

    def __init__(self, futures=(), model=None, threads: int = 1, done: list | None = None):
        self._futures, self._model, self._threads, self._done = list(futures), model, threads, done

    def result(self) -> list:
        """The EventBrackets in the order submitted (waits for the workers)."""
        if self._done is None:
            self._done = [self._bracket(f) for f in self._futures]
        return self._done

    def _bracket(self, future) -> EventBracket:
        try:
            lo, hi, probes, state = future.result()
        except BrokenProcessPool as exc:
            raise SimulationError(
                f"bracket_workers: a worker process died ({exc}); a script that brackets events in worker "
                'processes must run them under `if __name__ == "__main__":` (they are spawned and import it)'
            ) from exc
        return EventBracket(lo, hi, probes, Packing.from_state(state, self._model, threads=self._threads))


class EventPool:
    """Worker processes for the events of AQS steps (bracket_events' `pool`),
    started once for a run: the events of a step are independent, so they
    spread over cores with no other change. Each worker keeps the states of
    the step it last worked on (its `before`, `after`, relaxation and
    StepStates) and takes one event per task, which balances events of
    unequal cost. Workers are spawned (not forked: the parent may hold
    threads), with one BLAS thread each; a script that runs them needs the
    usual `if __name__ == "__main__":` guard."""

    def __init__(self, workers: int):
        self.workers = count("workers", workers, minimum=1)
        context = multiprocessing.get_context("spawn")
        self._executor = ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker)
        self._steps = 0

    def submit(self, before, gamma_after, precision, relax, events, after, method, fit_probes) -> EventsInFlight:
        relaxation = getattr(relax, "relaxation", None)
        if relaxation is None:
            raise InvalidInput("relax: worker processes need a bound stepping.Relaxation (Relaxation.bind)")
        self._steps += 1
        step = (os.getpid(), id(self), self._steps)  # names this step's states in the workers
        shared = (step, before.state, None if after is None else after.state, before.model, relaxation)
        futures = [
            self._executor.submit(_worker_event, shared, gamma_after, precision, ev, method, fit_probes)
            for ev in events
        ]
        return EventsInFlight(futures, before.model, before.threads)

    def close(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> EventPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def event_workers(workers: int | str, particles: int) -> int:
    """The worker processes for the events of an AQS step: `workers`, or
    for "auto" one per usable core (at most AUTO_WORKERS_MAX) from
    AUTO_WORKERS_FROM particles on, where spawning is safe (_spawn_safe),
    else 1. A daemonic process (a Dask worker of an ensemble, which spreads
    whole runs instead) cannot start processes: 1 there whatever was asked.
    The results are the same for any number."""
    if multiprocessing.current_process().daemon:
        return 1
    if workers != "auto":
        return int(workers)
    return min(usable_cores(), AUTO_WORKERS_MAX) if particles >= AUTO_WORKERS_FROM and _spawn_safe() else 1


def _spawn_safe() -> bool:
    """Whether a spawned worker can import the main module without running
    it again: an interactive session or `python -m` (no main file), or a
    main file with an `if __name__ == "__main__":` guard. An unguarded
    script gets no workers from "auto" (and a clear error from an explicit
    count, EventsInFlight)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is None or getattr(main, "__spec__", None) is not None:
        return True
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return _MAIN_GUARD.search(f.read()) is not None
    except OSError:
        return False


_MAIN_GUARD = re.compile(r"""if\s+__name__\s*==\s*['"]__main__['"]\s*:""")


_WORKER_STEP: dict = {}  # a worker process's current step: {step: StepStates}


def _start_worker() -> None:
    """One BLAS thread in the worker (numpy is loaded by now: the limit, not the environment, takes effect)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def _worker_event(shared, gamma_after, precision, event, method, fit_probes):
    """One event in a worker process: (lo, hi, probes, the state at hi)."""
    step, before_state, after_state, model, relaxation = shared
    states = _WORKER_STEP.get(step)
    if states is None:
        before = Packing.from_state(before_state, model)
        after = None if after_state is None else Packing.from_state(after_state, model)
        states = StepStates(before, relaxation.bind(before), after)
        _WORKER_STEP.clear()
        _WORKER_STEP[step] = states
    lam, u, birth = event
    b = bracket_event(
        states.before, gamma_after, precision, states.relax, lam, u, birth, states, method=method,
        fit_probes=fit_probes,
    )  # fmt: skip
    return b.lo, b.hi, b.probes, b.state.state


EVENT_BIRTH, EVENT_DEATH = 0, 1


def _jump(probes, lo, hi, fits) -> bool:
    """Delta does not vanish at the bracket: at both of its ends |Delta| is
    far above what the linear law fitted on that end's side predicts."""
    at = {pr.gamma: pr for pr in probes}
    ratios = []
    for g in (lo, hi):
        pr = at.get(g)
        if pr is None:
            continue
        f = fits.get("complex" if pr.complex_ else "real")
        if f is not None and math.isfinite(pr.gap2):
            scale = f.alpha * (hi - lo)
            ratios.append(abs(pr.gap2) / scale if scale > 0 else math.inf)
    return bool(ratios) and min(ratios) > JUMP_RATIO


@dataclass(frozen=True)
class EventSummary:
    """One row of the events table (summarize_event): the kind (EVENT_BIRTH
    or EVENT_DEATH), the pair's track, the AQS step and its strains, the
    bracket and its midpoint gamma_c, Re lambda at the complex probe nearest
    gamma_c (nan without one), the number of probes, and on each side
    (complex, real) the square-root fit's exponent x and gamma_c with their
    errors (nan where there is no fit, or the event is a jump)."""

    kind: int
    track: int
    step: int
    gamma_step_lo: float
    gamma_step_hi: float
    gamma_lo: float
    gamma_hi: float
    gamma_c: float
    lam_c: float
    probes: int
    x_complex: float
    x_complex_err: float
    gamma_c_fit_complex: float
    gamma_c_fit_complex_err: float
    x_real: float
    x_real_err: float
    gamma_c_fit_real: float
    gamma_c_fit_real_err: float

    def row(self) -> dict:
        """The columns as stored in a run file's events table."""
        return asdict(self)


def summarize_event(
    kind: int,
    track_id: int,
    step: int,
    lo: float,
    hi: float,
    probes: list,
    g_step: tuple,
    precision: float | None = None,
) -> EventSummary:
    """One row of the events table, with square-root fits on both sides over
    FIT_WINDOW (in units of `precision`; by default up to the farthest fit
    probe, or the bracket's width), about the secant root of Delta on the
    bracket."""
    gc = 0.5 * (lo + hi)
    birth = kind == EVENT_BIRTH
    root = secant_root(lo, hi, probes, birth) if probes and math.isfinite(probes[0].gap2) else gc
    g = np.array([pr.gamma for pr in probes])
    d = np.array([pr.delta for pr in probes])
    c = np.array([pr.complex_ for pr in probes], bool)
    fit_far = [abs(pr.gamma - root) for pr in probes if pr.role == "fit"]
    far = FIT_WINDOW[1] * precision if precision else max(fit_far, default=FIT_WINDOW[1] * (hi - lo))
    window = np.abs(g - root) <= 1.5 * far
    fits = {}
    for side, mask in (("complex", c), ("real", ~c)):
        fits[side] = fit_square_root(g[mask & window], d[mask & window], root, min_distance=0.2 * (hi - lo))
    if _jump(probes, lo, hi, fits):
        fits = {"complex": None, "real": None}
    cplx = [pr for pr in probes if pr.complex_]
    nearest = min(cplx, key=lambda pr: abs(pr.gamma - gc)) if cplx else None
    fit = {}
    for side in ("complex", "real"):
        f, nan = fits[side], float("nan")
        fit[f"x_{side}"] = f.exponent if f else nan
        fit[f"x_{side}_err"] = f.exponent_err if f else nan
        fit[f"gamma_c_fit_{side}"] = f.gamma_c if f else nan
        fit[f"gamma_c_fit_{side}_err"] = f.gamma_c_err if f else nan
    return EventSummary(
        kind=kind,
        track=track_id,
        step=step,
        gamma_step_lo=g_step[0],
        gamma_step_hi=g_step[1],
        gamma_lo=lo,
        gamma_hi=hi,
        gamma_c=gc,
        lam_c=nearest.lam.real if nearest else float("nan"),
        probes=len(probes),
        **fit,
    )
