"""The parameters of `granstab reproduce`: scenes, presets, file and figure
names, the relaxation every stage uses, and the estimated seconds of each
stage (to weigh the stages' time left). Nothing here computes physics."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ..model import Model
from ..packing import PAPER_ETA, PAPER_TOL

FULL_TIME_ESTIMATE = "about 2.5 hours on 2 cores"

TOL = PAPER_TOL  # equilibrium tolerance of every relaxation
PHASE_RISE = 10.0  # second instability: smoothed M stays above this many times the plateau level
RELAX = "fire"  # the stages' own relaxations (scans, kicked states)
AQS_RELAX = "tangent"  # the AQS runs' (granstab.aqs.Protocol's default)

REPORT_STAGE = "figures and report"

#: Fig. 12's cause: a contact flagged sliding is moved to the elastic side of the cap, s = 1 - ELASTIC_SIDE
ELASTIC_SIDE = 1e-9


@dataclass(frozen=True)
class SceneSpec:
    """One AQS scene and its strain grid."""

    n: int
    phi: float
    seed: int
    mu: float
    dgamma: float
    gamma_max: float
    normal: str = "hertz"
    stiffness: str = "mindlin"
    tangential: str = "smooth"

    def model(self, **changes) -> Model:
        kw: dict[str, Any] = dict(
            normal=self.normal, tangential=self.tangential, mu=self.mu, tangential_stiffness=self.stiffness
        )
        kw.update(changes)
        return Model(**kw)

    def label(self) -> str:
        law = (
            ""
            if (self.normal, self.stiffness, self.tangential) == ("hertz", "mindlin", "smooth")
            else f", {self.normal} + {self.stiffness} + {self.tangential}"
        )
        return f"N = {self.n}, phi = {self.phi}, mu = {self.mu:g}, seed = {self.seed}{law}"

    @property
    def steps(self) -> int:
        return int(round(self.gamma_max / self.dgamma))


@dataclass(frozen=True)
class Preset:
    name: str
    main: SceneSpec  # mu = 10: Figs. 3, 4, the dynamics of Figs. 5-11, law 1 of Fig. 12
    second: SceneSpec  # mu = 0.5: Figs. 1, 4
    fig2: SceneSpec  # N = 10, dense eigenvectors
    fig3_points: int = 120  # strain points across the pair's life (Fig. 3)
    kick_amplitude: float = 1e-8  # max |q'| of the kick
    record_every: float = 0.5
    t_long_factor: float = 100.0  # Newtonian run: t_long_factor / omega_i ...
    t_long_min: float = 2000.0  # ... clipped to [t_long_min, t_long_max]
    t_long_max: float = 2e5
    spectra: int = 120  # dense spectra along the Newtonian run (Fig. 8)
    damping_factors: tuple = (0.0, 0.25, 0.5, 0.75, 1.25)  # eta / eta_c (Fig. 11)
    eta_paper: float = PAPER_ETA  # the paper's eta0, run as well
    spiral_periods: float = 6.0
    frames_per_period: int = 40
    max_ratio: float = 0.05  # kicked pair: omega_i / omega_r at most this (paper: 6e-5)
    bench_n: int = 0  # > 0: measure per-step costs at this N for the full-run estimate
    laws_follow_factor: float = 40.0
    fig12_refine: int = 20  # Fig. 12(a): substeps resolving the step of its pair's birth and of its death
    kicks: int = 3  # kicked states followed for long times (Fig. 7 shows each)
    single_efolds: float = 25.0  # Fig. 8's single-pair start: followed this many 1 / omega_i ...
    t_single_max: float = 2e5  # ... at most this long
    laws_scene: SceneSpec | None = None  # Fig. 12's scene (default: the main one)
    large: SceneSpec | None = None  # a larger AQS run whose events Fig. 4 adds (the paper's N = 1000)

    @property
    def laws(self) -> SceneSpec:
        """Fig. 12: the main scene (or laws_scene) with harmonic normal force and constant k_t."""
        return dataclasses.replace(self.laws_scene or self.main, normal="harmonic", stiffness="constant")

    def record_interval(self, omega_r: float) -> float:
        """Time between records: at most 1/12 of the period pi / omega_r of M's oscillation."""
        return float(min(self.record_every, math.pi / omega_r / 12.0))

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _paper_scenes(name: str, n: int, **settings) -> Preset:
    """The paper's scenes with N = n disks: mu = 10 (main) and mu = 0.5
    (second) sheared by 1e-4 to 1e-2, and its N = 10 scan for Fig. 2."""
    return Preset(
        name=name,
        main=SceneSpec(n=n, phi=0.86, seed=0, mu=10.0, dgamma=1e-4, gamma_max=1e-2),
        second=SceneSpec(n=n, phi=0.86, seed=0, mu=0.5, dgamma=1e-4, gamma_max=1e-2),
        fig2=SceneSpec(n=10, phi=0.86, seed=3, mu=10.0, dgamma=1e-5, gamma_max=5e-3),
        fig3_points=150,
        **settings,
    )


PRESETS = {
    "tiny": Preset(
        name="tiny",
        main=SceneSpec(n=24, phi=0.86, seed=6, mu=10.0, dgamma=2e-4, gamma_max=6e-3),
        laws_scene=SceneSpec(n=24, phi=0.86, seed=0, mu=10.0, dgamma=2e-4, gamma_max=6e-3),
        second=SceneSpec(n=16, phi=0.86, seed=1, mu=0.5, dgamma=2e-4, gamma_max=6e-3),
        fig2=SceneSpec(n=10, phi=0.86, seed=3, mu=10.0, dgamma=4e-5, gamma_max=5e-3),
        fig3_points=40,
        t_long_factor=40.0,
        t_long_min=1000.0,
        t_long_max=4000.0,
        spectra=30,
        damping_factors=(0.0, 0.5, 1.25),
        spiral_periods=4.0,
        frames_per_period=24,
        laws_follow_factor=25.0,
        t_single_max=4e4,
    ),
    "quick": _paper_scenes("quick", 64, t_long_factor=100.0, t_long_min=5000.0, t_long_max=3e4, bench_n=500),
    "full": _paper_scenes(
        "full",
        500,
        t_long_factor=200.0,
        t_long_min=2e4,
        t_long_max=2e5,
        t_single_max=1e6,
        # the paper's N = 1000 for Fig. 4, over the first 10 steps (its events, not its long strain range)
        large=SceneSpec(n=1000, phi=0.86, seed=0, mu=10.0, dgamma=1e-4, gamma_max=1e-3),
    ),
}

FILES = {
    "aqs_main": "aqs_main.h5",
    "aqs_second": "aqs_second.h5",
    "aqs_large": "aqs_large.h5",
    "scan2": "scan_fig02_n10.h5",
    "scan3": "scan_fig03_pair.h5",
    "dynamics": "dynamics.h5",
    "newton": "traj_newton.h5",
    "single": "traj_single_pair.h5",
    "laws": "laws.h5",
    "linearization": "linearization.h5",
    "harmonic": "traj_harmonic.h5",
    "spiral_xyz": "spiral.extxyz",
    "bench": "bench.json",
    "manifest": "manifest.json",
    "report": "report.md",
    "summary": "summary.json",
}

FIGURES = {
    1: ("fig01_bifurcation.png", "Birth of a complex pair"),
    2: ("fig02_scalar_products_n10.png", "Scalar products of eigenvectors, N = 10"),
    3: ("fig03_complex_pair.png", "The two colliding modes across their life"),
    4: ("fig04_square_root.png", "Square-root collisions"),
    5: ("fig05_spiral.png", "Spiral trajectories of the kicked mode"),
    6: ("fig06_growth.png", "Exponential growth of M(t) and A(t)"),
    7: ("fig07_long_time.png", "Long-time M, P and sigma_xy"),
    8: ("fig08_spectrum.png", "Spectrum along the trajectory"),
    9: ("fig09_contacts.png", "Contact numbers"),
    10: ("fig10_pressures.png", "Pressure distributions"),
    11: ("fig11_damping.png", "Damping"),
    12: ("fig12_laws.png", "Contact laws"),
}


def damping_file(k: int) -> str:
    """The damped run k (Fig. 11)."""
    return f"traj_damped_{k:02d}.h5"


def newton_file(k: int) -> str:
    """Long Newtonian runs: the primary one (Figs. 5-11) is traj_newton.h5."""
    return FILES["newton"] if k == 0 else f"traj_newton_alt{k}.h5"


def law_runs(preset: Preset) -> list:
    """(name, model) of the AQS scans of Fig. 12: the harmonic model with the
    smooth and the abrupt law, after the paper's law on the same scene when
    that scene is not the main AQS run's."""
    sc = preset.laws
    runs = [("harmonic_smooth", sc.model()), ("harmonic_abrupt", sc.model(tangential="abrupt"))]
    base = dataclasses.replace(sc, normal=preset.main.normal, stiffness=preset.main.stiffness)
    if base != preset.main:
        runs.insert(0, ("hertz_smooth", base.model()))
    return runs


# Seconds of each kind of work on a 2-core machine with one BLAS thread, power
# laws through the tiny, quick and full runs. They only weigh the stages for
# the overall time left; each stage's own time left is measured by its bar.
def _aqs_step_s(n):  # relaxation, census and bracketing of one AQS step
    return 0.38 * (n / 64) ** 2.2


def _relax_s(n):
    return 0.05 * (n / 500) ** 1.5


def _dense_s(dim):
    return 2e-3 + 1.5 * (dim / 1500) ** 2.2


def _eigs_near_s(n):
    return 0.01 + 0.1 * (n / 500) ** 1.2


def _follow_s(n):  # per time unit
    return 1.5e-4 + 1.2e-6 * n


def stage_estimates(preset: Preset) -> dict:
    """Estimated seconds of each stage (the stage keys of the pipeline, and "report")."""
    m, f2, lw, nb = preset.main, preset.fig2, preset.laws, preset.bench_n
    laws = len(law_runs(preset))
    kick = preset.t_long_max * _follow_s(m.n) + preset.spectra * _dense_s(3 * m.n)
    single = preset.t_single_max * _follow_s(m.n) + preset.spectra * _dense_s(3 * m.n)
    return {
        "aqs_main": m.steps * _aqs_step_s(m.n),
        "aqs_second": preset.second.steps * _aqs_step_s(preset.second.n),
        "aqs_large": preset.large.steps * _aqs_step_s(preset.large.n) if preset.large else 0.0,
        "fig2": (f2.steps + 1) * (_relax_s(f2.n) + _dense_s(3 * f2.n)),
        "fig3": m.steps / 2 * _relax_s(m.n) + (preset.fig3_points + 1) * (_relax_s(m.n) + _eigs_near_s(m.n)),
        # replay, kicked runs at their longest, and a quarter more for the spiral and damped runs
        "dynamics": m.steps * _relax_s(m.n) + 1.25 * preset.kicks * kick + single,
        "linearization": (m.steps + 1) * (_relax_s(m.n) + 2 * _dense_s(3 * m.n)),
        "laws": (lw.steps + 1) * (laws * _relax_s(lw.n) + (laws + 1) * _dense_s(3 * lw.n))
        + 2 * (preset.fig12_refine + 1) * (_relax_s(lw.n) + _dense_s(3 * lw.n)),
        "bench": 1.0 + 20 * _relax_s(nb) + _dense_s(3 * nb) + 200 * _follow_s(nb) if nb else 0.0,
        "report": 10.0 + 0.1 * m.n,
    }
