"""Preparation of jammed packings (docs/physics.md §6, paper §V.A): random positions,
frictionless relaxation to equilibrium, then friction switched on."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ._arrays import choice, count, positive_array, real_number
from .errors import ConvergenceError, InvalidInput
from .jamming import JammingReport, check_minimum, minimize_energy
from .model import Model
from .packing import FINISH_METHODS, PAPER_TOL, RELAX_METHODS, START_METHODS, Packing
from .progress import progress_bar

FIRE_PIECE = 5000
"""FIRE steps between two progress reports of a preparation."""
NEWTON_SWITCH_TOL = 1e-6
"""max|f| at which finish="newton" first hands over from `relax` to Newton
(benchmarks/bench_prepare.py measures the choice); each failed hand-over
lowers it by a decade."""
DILUTE_PHI = 0.6
"""Packing fraction at which start="compressed" places the disks at random,
far below jamming (benchmarks/bench_prepare.py measures the choice)."""
DILUTE_OVERLAP = 1e-2
"""start="compressed" compresses once the largest overlap of the dilute
state is below this fraction of the smaller radius."""
DILUTE_PIECE = 50
"""FIRE steps between two looks at the dilute state's largest overlap."""
DEFAULT_START = "compressed"
"""random_packing's start: the faster one at every N measured
(benchmarks/README.md, bench_prepare.py)."""
DEFAULT_FINISH = "auto"
"""random_packing's finisher: finish_method's choice for N."""
LATE_SWITCH_TOL = 1e-10
"""max|f| at which finish="late-newton" hands over from FIRE to Newton:
late enough that the state is in the basin of its minimum (an early
hand-over can fail, and FIRE then restarts from rest), early enough to
skip FIRE's slowest tails (benchmarks/README.md: N = 2e4, seed 1, FIRE
stalls near 1.6e-13; Newton from 1e-10 converges in 9 steps)."""
NEWTON_MIN_N = 10_000
"""finish="auto" is "late-newton" from this many disks on, "relax" below."""
NEWTON_SWITCHES = {"newton": NEWTON_SWITCH_TOL, "late-newton": LATE_SWITCH_TOL}
"""The first hand-over of each Newton finisher."""


def finish_method(n: int, relax: str = "fire", finish: str = DEFAULT_FINISH) -> str:
    """The finisher that random_packing(n, relax=relax, finish=finish)
    runs: `finish` itself, or for "auto" "late-newton" (FIRE from
    NEWTON_MIN_N disks on) or "relax"."""
    choice("finish", finish, FINISH_METHODS)
    if finish != "auto":
        return finish
    return "late-newton" if relax == "fire" and n >= NEWTON_MIN_N else "relax"


def box_side(radii: np.ndarray, phi: float) -> float:
    """Side of the square box that holds disks `radii` at packing fraction phi."""
    return float(np.sqrt(np.pi * np.sum(radii**2) / phi))


def spatial_order(xy: np.ndarray, box: float) -> np.ndarray:
    """A Morton (Z-curve) ordering of points: neighbours in space become
    neighbours in memory, which the force loops of large packings need."""
    bits = 10
    cells = np.clip((xy / box * (1 << bits)).astype(np.int64), 0, (1 << bits) - 1)

    def spread(v):
        v = v & 0x3FF
        v = (v | (v << 16)) & 0x030000FF
        v = (v | (v << 8)) & 0x0300F00F
        v = (v | (v << 4)) & 0x030C30C3
        v = (v | (v << 2)) & 0x09249249
        return v

    code = spread(cells[:, 0]) | (spread(cells[:, 1]) << 1)
    return np.argsort(code, kind="stable")


def random_packing(
    n: int,
    phi: float = 0.88,
    seed: int = 0,
    model: Model | None = None,
    radii=(0.5, 0.7),
    tol: float = PAPER_TOL,
    max_iter: int = 2_000_000,
    threads: int = 1,
    spatial_sort: bool = True,
    relax: str = "fire",
    finish: str = DEFAULT_FINISH,
    start: str = DEFAULT_START,
    progress=None,
) -> Packing:
    """A jammed binary packing of n disks (50:50 radii) at packing fraction phi
    (docs/physics.md §6): random positions from `seed` (`start`, below), relaxation of the
    frictionless scene to max|f| < tol (default PAPER_TOL, the paper's) by
    `relax` ("fire", "damped" or "newton"), then `model` (default: the
    paper's frictional model) with every history at zero. The same
    arguments give the same packing, bit for bit, for any `threads`.

    finish "newton" (with relax "fire"): FIRE only to NEWTON_SWITCH_TOL,
    then Newton steps on the frictionless energy
    (granstab.jamming.minimize_energy) to tol; where Newton finds no
    minimum to converge to, FIRE goes one decade further and Newton tries
    again (docs/preparation.md); "late-newton": the same from
    LATE_SWITCH_TOL; "relax": `relax` all the way; "auto" (the default):
    finish_method(n, relax). Either way the result is checked to be a
    minimum (rattlers removed, K of the backbone positive definite).
    start "compressed" (the default): uniform random positions at
    DILUTE_PHI, FIRE until no overlap is larger than DILUTE_OVERLAP of the
    smaller radius, then every position scaled with the box to phi
    (docs/preparation.md: a start with no large-scale density fluctuations
    to even out, which the relaxation at phi reaches in far fewer
    iterations); "uniform": uniform random positions at phi (how packings
    were made before "compressed" was the default).
    progress: True (a bar on stderr), a granstab.progress.Stages, or None:
    FIRE's iterations and max|f| every FIRE_PIECE steps, then one unit per
    Newton step."""
    n = count("n", n, minimum=2)
    phi = real_number("phi", phi, positive=True, below=1.0)
    seed = count("seed", seed)
    small, large = positive_array("radii", radii, (2,))
    choice("relax", relax, RELAX_METHODS)
    choice("finish", finish, FINISH_METHODS)
    choice("start", start, START_METHODS)
    model = Model() if model is None else model
    if not isinstance(model, Model):
        raise InvalidInput(f"model: expected granstab.Model (e.g. Model(normal={model!r})), got {type(model).__name__}")
    p = initial_packing(n, phi, seed, (small, large), model, threads, spatial_sort, start)
    jam(p, relax=relax, tol=tol, max_iter=max_iter, finish=finish, progress=progress)
    return p.with_model(model)


def initial_packing(
    n: int,
    phi: float,
    seed: int,
    radii,
    model: Model,
    threads: int = 1,
    spatial_sort: bool = True,
    start: str = "uniform",
) -> Packing:
    """random_packing's start: n disks, radii alternating small/large, at
    uniform random positions from `seed` (Morton-sorted), frictionless; at
    phi itself (start "uniform") or compressed to phi from a relaxed dilute
    state (start "compressed", random_packing)."""
    choice("start", start, START_METHODS)
    small, large = radii
    rng = np.random.default_rng(seed)
    r = np.where(np.arange(n) % 2 == 0, small, large)
    dilute = start == "compressed" and phi > DILUTE_PHI
    side = box_side(r, DILUTE_PHI if dilute else phi)
    xy = rng.uniform(0.0, side, size=(n, 2))
    if spatial_sort:
        order = spatial_order(xy, side)
        xy, r = xy[order], r[order]
    p = Packing(xy, r, box_side=side, model=model.frictionless(), threads=threads)
    if not dilute:
        return p
    _remove_overlaps(p, DILUTE_OVERLAP * min(small, large))
    scale = box_side(r, phi) / side
    return Packing(p.wrapped_positions() * scale, r, box_side=side * scale, model=p.model, threads=threads)


def _remove_overlaps(p: Packing, largest: float) -> None:
    """FIRE on the (unjammed) dilute packing p until no overlap exceeds
    `largest`, looked at every DILUTE_PIECE steps (the pieces take the steps
    of one run, so the state depends on the arguments only). FIRE's own
    tolerance is the rounding floor's: it never stops FIRE first, but for a
    state in equilibrium with overlaps (a jammed cluster), which ends it."""
    state = None
    while p.contact_table().delta.max(initial=0.0) > largest:
        r, state = p.fire_resume(2.0 * p.force_rounding_floor(), DILUTE_PIECE, state)
        if r.converged:
            return


@dataclass(frozen=True)
class JamReport:
    """What a preparation's relaxation did: iterations of `relax` (all
    calls), the Newton finisher's reports (one per hand-over) and the result."""

    relax_iterations: int
    newton: tuple[JammingReport, ...]
    max_force: float
    minimum: str = ""  # granstab.jamming.check_minimum of the result: "" for a true minimum

    @property
    def newton_steps(self) -> int:
        return sum(r.iterations for r in self.newton)

    @property
    def factorizations(self) -> int:
        return sum(r.factorizations for r in self.newton)


def jam(
    p: Packing,
    relax: str = "fire",
    tol: float = PAPER_TOL,
    max_iter: int = 2_000_000,
    finish: str = DEFAULT_FINISH,
    progress=None,
) -> JamReport:
    """Relax the frictionless packing p in place to max|f| < tol, as
    random_packing does (its arguments of the same names), and check the
    result (granstab.jamming.check_minimum, in JamReport.minimum): a warning
    where a packing relaxed to tol <= NEWTON_SWITCH_TOL is a saddle."""
    finish = finish_method(p.n, relax, finish)
    if finish in NEWTON_SWITCHES and relax != "fire":
        raise InvalidInput(f"finish: {finish!r} takes over from relax='fire', got relax={relax!r}")
    bar = progress_bar(progress, None, f"prepare N = {p.n}", unit="stage")
    try:
        if relax != "fire":
            r = p.relax(relax, tol=tol, max_iter=max_iter)
            report = JamReport(r.iterations, (), r.max_force)
        else:
            report = _fire_then_newton(p, tol, max_iter, bar, NEWTON_SWITCHES.get(finish))
    finally:
        if bar is not None:
            bar.close()
    verdict = check_minimum(p, tol)
    if verdict.startswith("a saddle") and tol <= NEWTON_SWITCH_TOL:  # above, a state not yet in a basin is no fault
        warnings.warn(f"prepare: the packing has max|f| < {tol:.1e} but is {verdict}", stacklevel=3)
    return dataclasses.replace(report, minimum=verdict)


class _Fire:
    """FIRE from rest, run in pieces of FIRE_PIECE steps (the same steps as
    one Packing.relax("fire")), each piece reported to the progress bar."""

    def __init__(self, p: Packing, max_iter: int, bar):
        self.p, self.max_iter, self.bar = p, max_iter, bar
        self.iterations = 0
        self.state: dict | None = None
        self.restart()

    def restart(self) -> None:
        self.state = None
        self.p.set_velocities(np.zeros((self.p.n, 2)))

    def run(self, tol: float) -> None:
        while self.p.max_force() >= tol:
            if self.iterations >= self.max_iter:
                raise ConvergenceError(
                    f"prepare: FIRE stopped after {self.iterations} iterations at max|f| = "
                    f"{self.p.max_force():.3e} > tol = {tol:.1e}"
                )
            piece = min(FIRE_PIECE, self.max_iter - self.iterations)
            r, self.state = self.p.fire_resume(tol, piece, self.state)
            self.iterations += r.iterations
            if self.bar is not None:
                self.bar.update(0, postfix=f"FIRE: {self.iterations} iterations, max|f| = {r.max_force:.1e}")


def _fire_then_newton(p: Packing, tol: float, max_iter: int, bar, switch: float | None) -> JamReport:
    """FIRE to tol or, with a `switch`, to that max|f| and Newton on the
    energy from there. Where Newton takes no step (K not positive definite,
    or a step that does not lower |f|), FIRE goes on from where it was, one
    decade further, and Newton tries again; where Newton took steps but
    found no minimum, FIRE starts afresh from the state Newton left."""
    fire = _Fire(p, max_iter, bar)
    switch = tol if switch is None else switch
    reports: list[JammingReport] = []
    while True:
        fire.run(max(tol, switch))
        if p.max_force() < tol:
            break
        reports.append(minimize_energy(p, tol=tol, progress=bar))
        if reports[-1].converged:
            break
        if reports[-1].iterations > 0:
            fire.restart()
        switch /= 10.0
    p.set_velocities(np.zeros((p.n, 2)))
    return JamReport(fire.iterations, tuple(reports), p.max_force())
