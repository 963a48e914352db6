"""What every figure module shares: the FigureResult the report reads, the
Agg canvas (pyplot and the global backend are not touched), the readers of
the stage files, and the number formats of the report."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ...dynamics import Trajectory
from ...packing import Packing
from ...storage import RunData, open_file, read_attrs, read_state
from ..presets import FIGURES, FILES
from ..runs import model_of_run, phases, read_run

DPI = 110
#: "a sharp increase of P" (the paper's second instability, Figs. 7 and 10):
#: P over the last 20 % of the run above P(0) by more than this fraction
SHARP_RISE = 0.02
#: a rearrangement (Figs. 7 and 11): sigma_xy, smoothed over SMOOTHING_PERIODS
#: periods 2 pi / omega_r, falls by this fraction of its value at t = 0
STRESS_DROP = 0.1
SMOOTHING_PERIODS = 20


@dataclass(frozen=True)
class FigureResult:
    """One figure as the report shows it: the PNG, what the paper shows, the
    measured lines (Markdown), the numbers (summary.json) and what does not
    match the paper."""

    number: int
    title: str
    png: str
    paper: str
    measured: list = field(default_factory=list)  # Markdown lines
    numbers: dict = field(default_factory=dict)
    differences: list = field(default_factory=list)  # what does not match the paper, and why


@dataclass(frozen=True)
class Description:
    """A figure's text in the report: what this run measured (Markdown lines)
    and what does not match the paper, and why."""

    measured: list
    differences: list


def make_figure(number: int, module: ModuleType, out: str, preset) -> FigureResult:
    """Figure `number` from its module: measure, draw, describe, in turn. The
    summary's numbers are `module.numbers(m)` where the module has one, else
    the record's `numbers` (a dataclass: its fields, in order, are the summary's)."""
    m = module.measure(out, preset)
    png = module.draw(m, out)
    summary = module.numbers(m) if hasattr(module, "numbers") else m.numbers
    is_record = dataclasses.is_dataclass(summary) and not isinstance(summary, type)
    nums = dataclasses.asdict(summary) if is_record else dict(summary)
    text = module.describe(m, preset)
    return FigureResult(
        number, FIGURES[number][1], png, module.PAPER, list(text.measured), nums, list(text.differences)
    )


# ------------------------------------------------------------------ drawing
def new_figure(rows=1, cols=1, size=(7.0, 5.0), **kw):
    """A figure on its own Agg canvas and its (rows, cols) axes."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def save_figure(fig, out, number) -> str:
    """Write figure `number` into `out`; its path."""
    path = os.path.join(out, FIGURES[number][0])
    fig.savefig(path, dpi=DPI)
    return path


def vlines(ax, ts, labels=None):
    """Dashed vertical lines at the finite times of `ts`."""
    for k, t in enumerate(ts):
        if t is not None and np.isfinite(t):
            ax.axvline(t, color="k", ls="--", lw=0.9, alpha=0.8, label=None if labels is None else labels[k])


# ------------------------------------------------------------------ reading the stage files
def read_aqs(out, key) -> RunData:
    """The AQS run file FILES[key] in `out`."""
    return read_run(os.path.join(out, FILES[key]))


@dataclass(frozen=True)
class KickedState:
    """dynamics.h5: its attributes, the kicked state and the end of the long
    run as packings, the spiral frames, the late contact statistics, the
    damped runs' (eta, predicted rate, time) and the pair."""

    attrs: dict
    initial: Packing
    final: Packing
    spiral: dict  # t, positions, angles
    u: np.ndarray  # the pair's right eigenvector
    kick: np.ndarray  # the kick's direction (generalized velocities)
    late: dict  # t, z, pi, pij, pij_snapshot (empty if none)
    damping: np.ndarray
    pairs: np.ndarray
    lam: complex


def read_kicked_state(out) -> KickedState:
    """The dynamics stage's file (stages.dynamics)."""
    model = model_of_run(read_aqs(out, "aqs_main"))
    with open_file(os.path.join(out, FILES["dynamics"])) as f:
        a = read_attrs(f)
        init = Packing.from_state(read_state(f["initial"]), model)
        final = Packing.from_state(read_state(f["final"]), model)
        spiral = {k: f["spiral"][k][()] for k in f["spiral"].keys()}
        late = {k: f["late"][k][()] for k in f["late"].keys()} if "late" in f else {}
        u, kick, damping, pairs = f["u"][()], f["kick"][()], f["damping"][()], f["pairs"][()]
    return KickedState(a, init, final, spiral, u, kick, late, damping, pairs, complex(a["lam_re"], a["lam_im"]))


def late_label(late: dict, otherwise: str) -> str:
    """How the figures name the late contact statistics of the Newtonian run (`otherwise` if there are none)."""
    return f"late: {late['t'].size} states, t = {late['t'][0]:.0f}..{late['t'][-1]:.0f}" if late else otherwise


def read_trajectory(out, name) -> Trajectory:
    return Trajectory.load(os.path.join(out, name))


def plateau_phases(tr):
    """runs.phases of M(t), with the plateau level the median M between the
    plateau's start and the second instability's onset (or over 3 / omega_i
    of the fit when there is none); growth_phases' median runs to the rise."""
    ph = phases(tr.t, tr.msd)
    if np.isfinite(ph.t_plateau):
        stop = ph.t_second if np.isfinite(ph.t_second) else ph.t_plateau + 3.0 / abs(ph.growth.omega_i)
        w = (tr.t >= ph.t_plateau) & (tr.t <= stop)
        if w.any():
            ph = dataclasses.replace(ph, M_plateau=float(np.median(tr.msd[w])))
    return ph


def running_mean(t, y, width):
    """Mean of y over [t - width/2, t + width/2] (NaNs skipped)."""
    ok = np.isfinite(y)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, y, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(n[hi] - n[lo], 1)


# ------------------------------------------------------------------ numbers in the report
def fmt(x, digits=4) -> str:
    """A number for the report: fixed or scientific, `digits` significant."""
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    x = float(x)
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.{max(digits - 1 - int(math.floor(math.log10(abs(x)))), 0)}f}"
    return f"{x:.{digits - 1}e}"


def fmt_pm(x, err, digits=4) -> str:
    """x ± err for the report."""
    return f"{fmt(x, digits)} ± {fmt(err, 2)}"


def rel(a, b) -> float:
    """a / b - 1 (nan if b is 0)."""
    return float(a / b - 1.0) if b else float("nan")


def stress_drop_time(tr, omega_r: float) -> float:
    """When sigma_xy, smoothed over SMOOTHING_PERIODS periods, first falls by
    STRESS_DROP of its t = 0 value (nan: never; records without contacts skipped)."""
    smooth = running_mean(tr.t, tr.shear_stress, 2 * SMOOTHING_PERIODS * np.pi / omega_r)
    below = np.flatnonzero(smooth < (1 - STRESS_DROP) * tr.shear_stress[0])
    return float(tr.t[below[0]]) if below.size else float("nan")
