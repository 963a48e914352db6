"""The AQS step (docs/physics.md §6): copy, affine shear, relaxation. One
function for the main run (granstab.aqs), the probes of event bracketing
(granstab.bracketing) and replays of a stored run."""

from __future__ import annotations

import time
from dataclasses import dataclass

from .packing import Packing, RelaxResult


@dataclass(frozen=True)
class AQSStep:
    """One step: the packing it started from, the relaxed packing after it,
    the relaxation's result and the seconds spent shearing and relaxing."""

    before: Packing
    after: Packing
    relaxation: RelaxResult
    seconds_shear: float
    seconds_relax: float


def step(p: Packing, dgamma: float, relax, *, rebuild: bool = True, threads: int | None = None) -> AQSStep:
    """One AQS step from `p`, which is not changed: a copy is sheared by
    dgamma and relaxed by relax(packing) -> RelaxResult.

    rebuild: start from Packing.from_state(p.state) rather than p itself, so
    that the step is the same whether p was reached by running or read back
    from a file (what makes a resumed run identical to an uninterrupted one).
    threads: of the rebuilt packing (default: p's)."""
    before = Packing.from_state(p.state, p.model, threads=p.threads if threads is None else threads) if rebuild else p
    after = before.copy()
    t0 = time.perf_counter()
    after.shear(dgamma)
    t1 = time.perf_counter()
    r = relax(after)
    t2 = time.perf_counter()
    return AQSStep(before, after, r, t1 - t0, t2 - t1)
