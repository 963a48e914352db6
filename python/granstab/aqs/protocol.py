"""What an AQS run computes: the scene (Scene) and the protocol (Protocol),
validated on construction; their attributes are what a run file stores
and what a resumed run must match."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._arrays import choice, count, flag, float_array, real_number
from ..budget import bounded_workers
from ..errors import InvalidInput
from ..model import Model
from ..packing import PAPER_TOL, RELAX_METHODS, STEP_RELAX_METHODS
from ..prepare import DEFAULT_START, finish_method

SPECTRUM_METHODS = ("dense", "slicing", "shift-invert", "none")


MAX_SEED = 2**63 - 1
"""Seeds are stored as HDF5 int64 attributes."""
STEP_ROUNDING = 1e-9
"""gamma_max / dgamma may differ from a whole number by this much (relative):
the decimal strains users type are not exact in binary."""


def whole_steps(dgamma: float, gamma_max: float) -> int:
    """The number of AQS steps, n = gamma_max / dgamma, which must be a whole
    number (to STEP_ROUNDING) of at least 1: the run ends after n steps of
    dgamma, at n dgamma = gamma_max up to the rounding of the sum. Anything
    else is an InvalidInput naming both (a run would otherwise stop short
    of gamma_max or overshoot it)."""
    ratio = gamma_max / dgamma
    n = round(ratio)
    if ratio < 1 - STEP_ROUNDING:
        raise InvalidInput(f"dgamma: {dgamma} is larger than gamma_max ({gamma_max}); the run would take no step")
    if abs(ratio - n) > STEP_ROUNDING * ratio:
        raise InvalidInput(
            f"gamma_max: {gamma_max} is not a whole number of dgamma = {dgamma} steps (ratio {ratio:.6g}); "
            f"use gamma_max = {max(n, 1) * dgamma:g} or a dgamma that divides it"
        )
    return int(n)


@dataclass(frozen=True)
class Protocol:
    """AQS options. Every speed/accuracy trade is here (benchmarks/bench_aqs.py)."""

    dgamma: float = 1e-4
    gamma_max: float = 1e-2
    relax: str = "tangent"  # stepping.STEP_RELAX_METHODS: "tangent" | "fire" | "damped" | "newton"
    tol: float = PAPER_TOL
    spectrum: str = "dense"  # "dense" | "slicing" | "shift-invert" | "none"
    k: int = 20  # eigenvalues per shift (shift-invert, slicing)
    targets: tuple = ()  # shifts for "shift-invert" (default: 0 and the tracked pairs)
    band: tuple | None = None  # Re-lambda band of the slicing census (None: all)
    bracket: bool = True
    bracket_precision: float = 1e-9
    # worker processes for the events of one step: "auto" (bracketing.event_workers) or a number; results identical for any
    bracket_workers: int | str = "auto"
    stop_after_births: int = 0  # 0: run to gamma_max
    checkpoint_seconds: float = 60.0
    min_overlap: float = 0.5

    def __post_init__(self):
        for name in ("dgamma", "gamma_max", "tol", "bracket_precision"):
            real_number(name, getattr(self, name), positive=True)
        choice("relax", self.relax, STEP_RELAX_METHODS)
        choice("spectrum", self.spectrum, SPECTRUM_METHODS)
        count("k", self.k, minimum=2)
        whole_steps(self.dgamma, self.gamma_max)
        flag("bracket", self.bracket)
        if self.bracket and self.bracket_precision >= self.dgamma:
            raise InvalidInput(
                f"bracket_precision: must be finer than dgamma ({self.dgamma}), got {self.bracket_precision}"
            )
        if self.bracket_workers != "auto":
            bounded_workers("bracket_workers", self.bracket_workers)
        count("stop_after_births", self.stop_after_births)
        real_number("checkpoint_seconds", self.checkpoint_seconds, minimum=0.0)
        real_number("min_overlap", self.min_overlap, positive=True, below=1.0)
        float_array("targets", self.targets, (None,))
        if self.band is not None:
            lo, hi = float_array("band", self.band, (2,))
            if not lo < hi:
                raise InvalidInput(f"band: expected (low, high) with low < high, got {self.band}")

    @property
    def steps(self) -> int:
        """AQS steps of the whole run (whole_steps: gamma_max is a whole number of dgamma)."""
        return whole_steps(self.dgamma, self.gamma_max)

    def attrs(self) -> dict:
        d = dataclasses.asdict(self)
        for how in ("bracket_workers", "checkpoint_seconds"):  # how the work is spread and saved, not what is computed
            d.pop(how)
        d["targets"] = np.asarray(self.targets, float)
        d["band"] = np.asarray(self.band if self.band is not None else [], float)
        return d


@dataclass(frozen=True)
class Scene:
    """The AQS run's packing: n disks at packing fraction phi from `seed`
    (granstab.random_packing with its default start and finisher, relaxed
    by `prepare_relax`) under `model`; `threads` of the force passes (not
    part of the results). Its attributes record the start and finisher."""

    n: int = 500
    phi: float = 0.88
    seed: int = 0
    model: Model = field(default_factory=Model)
    prepare_relax: str = "fire"
    threads: int = 1

    def __post_init__(self):
        count("n", self.n, minimum=2)
        real_number("phi", self.phi, positive=True, below=1.0)
        count("seed", self.seed, maximum=MAX_SEED)
        if not isinstance(self.model, Model):
            raise InvalidInput(f"model: expected granstab.Model, got {type(self.model).__name__}")
        choice("prepare_relax", self.prepare_relax, RELAX_METHODS)
        count("threads", self.threads, minimum=1)

    def attrs(self) -> dict:
        return {
            "n": self.n,
            "phi": self.phi,
            "seed": self.seed,
            "prepare_relax": self.prepare_relax,
            "prepare_start": DEFAULT_START,
            "prepare_finish": finish_method(self.n, self.prepare_relax),
            **self.model.to_attrs(),
        }
