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
(`bracket_events` may run them in parallel). A resumed run reproduces
every probe bit for bit: each depends only on `before`, on g and on the
event's own deterministic sequence of probes.

Following the pair. In a crowded spectrum (hundreds of pairs at N = 500) a
third eigenvalue is often nearer the pair's mean than one of its members,
so the pair is not "the two eigenvalues nearest the shift": each probe
iterates a block of six and keeps the two-dimensional invariant subspace
nearest the reference (`_match`), the reference being the nearest probe on
the complex side (`_Follower`).

Cost. The root-find needs about 6 probes inside the step where bisection
needs 17, but not the 2-3 the straight-line picture promises: at N = 500
Delta is linear only within ~1e-7 .. 1e-5 of gamma_c and bends, kinks or
turns over beyond, so the first probes are mostly bisection steps into that
window. A relaxation from `before` costs more FIRE iterations than one
from a nearby state, so with the fit probes an event costs about what the
earlier bisection did (benchmarks/bench_bracketing.py gives the ratios).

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
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace

import numpy as np
import scipy.sparse as sp

from ._arrays import count
from .errors import SingularMatrixError
from .linalg import superlu
from .records import Unpackable
from .rootfind import Probe, find_event, secant_root
from .spectrum import StabilityProblem, eigs_near
from .stepping import step as aqs_step
from .tracking import fit_square_root, pair_overlap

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


def _classified(gamma, mean, gap2, thr) -> Probe:
    """A Probe from the pair's mean eigenvalue and its Delta."""
    delta = math.sqrt(abs(gap2))
    if gap2 < -4.0 * thr * thr:
        return Probe(gamma, True, complex(mean, 0.5 * delta), delta, gap2)
    return Probe(gamma, False, complex(mean), delta, gap2)


def _probe_eigs(p, prob: StabilityProblem, lam_ref: complex, u_ref: np.ndarray, thr: float):
    """Fallback probe: the eigenvalues of D nearest Re lam_ref by ARPACK
    shift-invert; the pair is the complex one that overlaps u_ref best."""
    lam, vec, _ = eigs_near(prob, None, lam_ref.real, min(8, prob.n_full - 2))
    best, score = None, 0.0
    for a in range(lam.size):
        if lam[a].imag > thr:
            s_ = pair_overlap(u_ref, vec[:, a])
            if s_ > score:
                best, score = a, s_
    if best is not None and score > 0.3:
        return _classified(p.gamma, lam[best].real, -((2.0 * lam[best].imag) ** 2), thr), vec[:, best]
    real = lam[np.abs(lam.imag) <= thr].real
    if real.size < 2:
        return Probe(p.gamma, False, complex(lam_ref.real), float("nan")), u_ref
    two = real[np.argsort(np.abs(real - lam_ref.real))[:2]]
    return _classified(p.gamma, two.mean(), (two[0] - two[1]) ** 2, thr), u_ref


def _match(h_block: np.ndarray, ref: np.ndarray):
    """The pair among the Ritz values of the block: the two-dimensional
    invariant subspace of h_block (of a complex-conjugate pair, or of two
    real Ritz values) nearest the reference subspace `ref` (block
    coordinates). Each candidate is the null space of the real quadratic
    (h - w_a)(h - w_b), which stays well conditioned where the pair's two
    eigenvectors coalesce (at gamma_c) and eigenvectors would not. Returns
    its orthonormal basis C in block coordinates."""
    w = np.linalg.eigvals(h_block)
    pairs = [(2.0 * w[a].real, abs(w[a]) ** 2) for a in range(w.size) if w[a].imag > 0]
    real = sorted(w[a].real for a in range(w.size) if w[a].imag == 0)
    pairs += [(x + y, x * y) for i, x in enumerate(real) for y in real[i + 1 :]]
    eye = np.eye(h_block.shape[0])
    h2 = h_block @ h_block
    best, score = None, -1.0
    for trace, det in pairs:
        c = np.linalg.svd(h2 - trace * h_block + det * eye)[2][-2:].T
        s_ = float(np.sum((c.T @ ref) ** 2))
        if s_ > score:
            best, score = c, s_
    return best


def _solve(lu, b: np.ndarray) -> np.ndarray:
    """lu.solve by blocks of 4 columns: scipy's SuperLU solve with 6 or more
    right-hand sides was erratic and far slower per call than with 5 or
    fewer (seen with scipy 1.17; no benchmark here repeats it)."""
    return np.column_stack([lu.solve(np.asfortranarray(b[:, j : j + 4])) for j in range(0, b.shape[1], 4)])


def probe_pair(p, lam_ref: complex, basis: np.ndarray, iterations: int = 12, tol: float = 1e-12, block: int = 6):
    """The pair at this state. Block subspace iteration with (D - sigma)^-1,
    sigma = Re lam_ref, from the nearest probe's pair subspace `basis` (and
    `block - 2` fixed pseudo-random vectors) converges in a few solves of one
    real LU to the `block` eigenvalues nearest sigma; the pair is the
    two-dimensional invariant subspace among them nearest `basis` (in a
    crowded spectrum a third eigenvalue is often nearer sigma than one of the
    two colliding ones: the two nearest are then the wrong pair). Its 2 x 2
    Rayleigh-Ritz matrix gives Delta. The residual must be small because
    Delta's error is of its order times the pair's scale, and near gamma_c
    Delta itself is ~ precision times its slope. Falls back to ARPACK
    (_probe_eigs) if the pair does not converge. Returns (Probe, basis as a
    complex vector u_r + i u_i)."""
    prob = StabilityProblem.of(p)  # the census's reduction and threshold
    thr, norm = prob.threshold(), prob.norm
    live, kr, m = prob.reduced.kept, prob.reduced.K, prob.reduced.mass
    sigma = lam_ref.real if abs(lam_ref.real) > 1e-9 * norm else -1e-9 * norm
    b = np.column_stack([basis.real, basis.imag])[live] if np.iscomplexobj(basis) else basis[live]
    ref, _ = np.linalg.qr(b)
    extra = np.random.default_rng(0).standard_normal((live.size, max(0, min(block, live.size) - 2)))
    x, _ = np.linalg.qr(np.column_stack([ref, extra]))
    try:
        lu = superlu((kr - sigma * sp.diags(m)).tocsc())
    except SingularMatrixError:
        return _probe_eigs(p, prob, lam_ref, basis, thr)
    res = np.inf
    for _ in range(iterations):
        x, _ = np.linalg.qr(_solve(lu, m[:, None] * x))
        dx = (kr @ x) / m[:, None]
        c = _match(x.T @ dx, x.T @ ref)
        if c is None:
            break
        h = c.T @ (x.T @ dx) @ c
        res = float(np.linalg.norm(dx @ c - x @ (c @ h)) / max(float(np.linalg.norm(h)), 1e-300))
        if res < tol:
            break
    if not res < 1e-9:
        return _probe_eigs(p, prob, lam_ref, basis, thr)
    full = np.zeros((prob.n_full, 2))
    full[live] = x @ c
    gap2 = (h[0, 0] - h[1, 1]) ** 2 + 4.0 * h[0, 1] * h[1, 0]
    return _classified(p.gamma, 0.5 * (h[0, 0] + h[1, 1]), float(gap2), thr), full[:, 0] + 1j * full[:, 1]


def bisect_event(lo: float, hi: float, left, evaluate, birth: bool, precision: float):
    """Bisect (lo, hi] for the strain where a pair appears (birth) or
    disappears (death). evaluate(left, gamma) -> (Probe, vector, state) probes
    the system at gamma starting from the state `left` at the bracket's lower
    end. Returns (lo, hi, probes, state at hi). (The path-dependent scheme of
    earlier versions; `find_event` is the one used.)"""
    probes, state_hi = [], None
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        pr, vec, state = evaluate(left, mid)
        probes.append(pr)
        if pr.complex_ == birth:  # the event is at or before mid
            hi, state_hi = mid, state
        else:
            lo, left = mid, state
    return lo, hi, probes, (state_hi if state_hi is not None else left)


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
    """One event's probes of the pair. Each new probe starts its subspace
    iteration from the complex probe nearest in strain (the census vector
    before any): complex pairs are few and unambiguous, so the pair's
    identity is carried from the census along the complex side and across
    gamma_c, where the pair's subspace is continuous. A real-side reference
    would not do: two real modes that are not the pair can be matched at the
    far end of the step (a third eigenvalue nearer than the partner), and
    every probe started from there would follow them. Deterministic."""

    def __init__(self, states: StepStates, gamma: float, lam_ref: complex, u_ref):
        self.states = states
        self.known = [(gamma, True, complex(lam_ref), u_ref)]

    def __call__(self, gamma: float, role: str = "root") -> Probe:
        pool = [k for k in self.known if k[1]] or self.known
        _, _, lam, u = min(pool, key=lambda k: (abs(k[0] - gamma), k[0]))
        pr, u_new = probe_pair(self.states.at(gamma), lam, u)
        pr = replace(pr, role=role)
        self.known.append((gamma, pr.complex_, pr.lam, u_new))
        return pr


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
    tree: StepStates | None = None,
    *,
    method: str = "brent",
    fit_probes: int = 3,
    after=None,
):
    """find_event for a packing: probes are states of `tree` (one sub-step
    from `before`, relaxed), the pair followed from (lam_ref, u_ref) given at
    the step end where it is complex (after a birth, before a death). Then
    `fit_probes` probes per side at fit_distances for the exponent fits.
    Returns (lo, hi, probes, state at hi); probes carry their role."""
    states = tree if tree is not None else StepStates(before, relax, after)
    g0, g1 = before.gamma, gamma_after
    follow = _Follower(states, g1 if birth else g0, lam_ref, u_ref)
    first, second = (g1, g0) if birth else (g0, g1)
    ends = {g: follow(g, "end") for g in (first, second)}
    lo, hi, probes, root = find_event(g0, g1, follow, birth, precision, method, ends=(ends[g0], ends[g1]))
    probes = [ends[g0], ends[g1]] + probes
    probes += _fit_probes(probes, root, g0, g1, fit_probes, precision, follow)
    return EventBracket(lo, hi, probes, states.at(hi))


def bracket_events(
    before,
    gamma_after: float,
    precision: float,
    relax,
    events,
    *,
    after=None,
    workers: int = 1,
    method: str = "brent",
    fit_probes: int = 3,
):
    """bracket_event for every event of one step, events = [(lam_ref, u_ref,
    birth), ...], sharing the step's states; `workers` threads run events
    side by side. The relaxation (Rust, the GIL released) overlaps; SuperLU
    and the small dense algebra of a probe mostly do not, so a second thread
    gains only part of a core on two free cores and nothing on a busy
    machine (benchmarks/README.md, "bench_bracketing.py"); hence the default of 1.
    Results in the order of `events`, identical for any number of workers."""
    count("workers", workers, minimum=1)
    states = StepStates(before, relax, after)
    if after is None and events:
        states.at(gamma_after)  # shared by every event: compute it once

    def one(ev):
        lam, u, birth = ev
        return bracket_event(
            before, gamma_after, precision, relax, lam, u, birth, states, method=method, fit_probes=fit_probes
        )

    if workers == 1 or len(events) < 2:
        return [one(ev) for ev in events]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, events))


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
