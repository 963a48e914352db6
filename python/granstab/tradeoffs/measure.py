"""Every knob measured on one scene in one run (granstab.tradeoffs.measure),
stage by stage with granstab.progress.Stages."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

from ..aqs import Protocol, Scene
from ..model import Model
from ..packing import PAPER_TOL, Packing
from ..progress import Stages
from ..storage import RunFile
from . import aqs_knobs as ak
from .dynamics_knobs import Pair, amplitude_knob, dt_knob
from .result import Report


@dataclass(frozen=True)
class Plan:
    """The settings measured for each knob, and the scene's size."""

    name: str
    n: int
    dgammas: tuple = (1e-3, 1e-4, 1e-5)
    methods: tuple = ("tangent", "fire", "damped", "newton")
    precisions: tuple = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
    tols: tuple = (1e-6, 1e-8, 1e-10, 1e-12, PAPER_TOL)
    dt_fractions: tuple = (0.2, 0.1, 0.05, 0.025)
    amplitudes: tuple = (1e-5, 1e-6, 1e-7, 1e-8)
    census_k: int = 20
    kick: float = 1e-8  # the amplitude of the dt knob's kicks: well inside the linear regime


QUICK = Plan("quick", n=64)
FULL = Plan(
    "full",
    n=64,
    dgammas=(1e-3, 3e-4, 1e-4, 3e-5, 1e-5),
    dt_fractions=(0.2, 0.1, 0.05, 0.025, 0.0125),
    amplitudes=(1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9),
)
SEED = 5
"""The scene's seed: at N = 64 its state at gamma = 0.003 has a pair with
omega_i ~ 3e-3 (most seeds have ~1e-4 there, and a followed run lasts
EFOLDS / omega_i)."""
MU = 10.0
"""Friction coefficient of the scene (the AQS experiment's)."""

#: planned seconds of each stage at N = 64, scaled by (N / 64)^3 for larger scenes
#: (more events to bracket, larger spectra: N = 128 took ~30 times as long)
STAGE_SECONDS = {
    "AQS runs, one per strain step": 15.0,
    "AQS runs, one per relaxation method": 20.0,
    "bracketing precision": 5.0,
    "relaxation tolerance and census method": 5.0,
    "Verlet dt": 15.0,
    "kick amplitude": 10.0,
}


def _label(x: float) -> str:
    return f"{x:.0e}"


def _final_state(data: dict) -> Packing:
    rf = RunFile(data["path"])
    return Packing.from_state(rf.state(data["checkpoint"]["state"]), Model.from_attrs(data["scene"]))


def _check_scene(data: dict, n: int, seed: int):
    """The precision knob needs a birth and the dynamics knobs a pair at the end."""
    if ak.first_birth(data)["index"] < 0 or int(data["records"]["n_pairs"][-1]) == 0:
        raise ValueError(
            f"n = {n}, seed = {seed}: the AQS run has no birth of a complex pair, or no pair left at "
            f"gamma = {ak.GAMMA_PAIRS:g}; the bracketing and dynamics knobs need both (try another seed)"
        )


def measure(plan: Plan, out: str, seed: int = SEED, stages: Stages | None = None) -> Report:
    """Run every knob of `plan` on the scene (plan.n disks, seed, mu = MU);
    the AQS run files go to out/runs. Returns the Report."""
    stages = stages if stages is not None else Stages(enabled=False)
    scale = max(1.0, (plan.n / 64) ** 3)
    stages.plan([(name, s * scale) for name, s in STAGE_SECONDS.items()])
    scene = Scene(n=plan.n, phi=Scene().phi, seed=seed, model=Model(mu=MU))
    default = Protocol()
    runs_dir = os.path.join(out, "runs")
    os.makedirs(runs_dir, exist_ok=True)
    t0 = time.perf_counter()

    def aqs(dgamma, relax):
        # one process: the costs are its CPU seconds (worker processes would not be counted)
        proto = Protocol(
            dgamma=dgamma, gamma_max=ak.GAMMA_PAIRS, relax=relax, checkpoint_seconds=1e9, bracket_workers=1
        )
        path = os.path.join(runs_dir, f"aqs_{relax}_{_label(dgamma)}.h5")
        return ak.run_aqs(scene, proto, path, stages), proto

    with stages.stage("AQS runs, one per strain step"):
        by_step = {_label(dg): aqs(dg, default.relax)[0] for dg in plan.dgammas}
    with stages.stage("AQS runs, one per relaxation method"):
        base = by_step[_label(default.dgamma)]
        by_method = {m: base if m == default.relax else aqs(default.dgamma, m)[0] for m in plan.methods}
    finest = _label(min(plan.dgammas))
    knobs = [
        ak.run_knob("dgamma", "AQS strain step dgamma", by_step, finest, "the finest"),
        ak.run_knob(
            "relax_method",
            f"relaxation method (dgamma = {default.dgamma:g}, tol = {default.tol:g})",
            by_method,
            "damped",
            "damped dynamics, the paper's protocol",
        ),
    ]
    _check_scene(base, plan.n, seed)
    paths = {
        "strain_step": ak.path_dependence(by_step, _label(default.dgamma), default.bracket_precision, "dγ"),
        "relaxation": ak.path_dependence(by_method, "damped", default.bracket_precision, "relaxation"),
    }
    base_proto = Protocol(dgamma=default.dgamma, gamma_max=ak.GAMMA_PAIRS, checkpoint_seconds=1e9, bracket_workers=1)
    with stages.stage("bracketing precision"):
        knobs.append(ak.precision_knob(base, base_proto, plan.precisions, stages))
    state = _final_state(base)
    with stages.stage("relaxation tolerance and census method"):
        knobs.append(ak.tolerance_knob(state, default.dgamma, default.relax, plan.tols))
        knobs.append(ak.census_knob(state, plan.census_k))
    pair = Pair(state)
    with stages.stage("Verlet dt"), stages.bar(len(plan.dt_fractions), unit="setting") as bar:
        knobs.append(dt_knob(pair, plan.dt_fractions, plan.kick, bar))
    with stages.stage("kick amplitude"), stages.bar(len(plan.amplitudes), unit="setting") as bar:
        knobs.append(amplitude_knob(pair, plan.amplitudes, bar))
    scene_info = {
        "n": plan.n,
        "phi": scene.phi,
        "seed": seed,
        "mu": MU,
        "gamma_pairs": ak.GAMMA_PAIRS,
        "pair_lambda": [pair.lam.real, pair.lam.imag],
        "pair_omega_i": pair.omega_i,
    }
    return Report(scene_info, knobs, paths, plan=plan.name, seconds=time.perf_counter() - t0)
