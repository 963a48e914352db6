"""What every figure module shares: the FigureResult the report reads, the
Agg canvas (pyplot and the global backend are not touched), the readers of
the stage files, and the number formats of the report."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

import h5py
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ...dynamics import Trajectory
from ...packing import Packing
from ...storage import read_state
from ..presets import FIGURES, FILES
from ..runs import model_of_run, phases, read_run

DPI = 110


@dataclass
class FigureResult:
    number: int
    title: str
    png: str
    paper: str
    measured: list = field(default_factory=list)  # Markdown lines
    numbers: dict = field(default_factory=dict)
    differences: list = field(default_factory=list)  # what does not match the paper, and why


# ------------------------------------------------------------------ helpers
def _new(rows=1, cols=1, size=(7.0, 5.0), **kw):
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def _save(fig, out, number) -> str:
    path = os.path.join(out, FIGURES[number][0])
    fig.savefig(path, dpi=DPI)
    return path


def _run(out, key):
    return read_run(os.path.join(out, FILES[key]))


def _h5(path):
    return h5py.File(path, "r")


def _attrs(f) -> dict:
    out = {}
    for k, v in f.attrs.items():
        out[k] = v.item() if isinstance(v, np.generic) else (v.decode() if isinstance(v, bytes) else v)
    return out


def _e(x, digits=4) -> str:
    """A number for the report: fixed or scientific, `digits` significant."""
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    x = float(x)
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.{max(digits - 1 - int(math.floor(math.log10(abs(x)))), 0)}f}"
    return f"{x:.{digits - 1}e}"


def _pm(x, err, digits=4) -> str:
    return f"{_e(x, digits)} ± {_e(err, 2)}"


def _rel(a, b) -> float:
    return float(a / b - 1.0) if b else float("nan")


def _dyn(out):
    """The dynamics stage's file: attributes, states as packings, the pair."""
    d = _run(out, "aqs_main")
    model = model_of_run(d)
    with _h5(os.path.join(out, FILES["dynamics"])) as f:
        a = _attrs(f)
        init = Packing.from_state(read_state(f["initial"]), model)
        final = Packing.from_state(read_state(f["final"]), model)
        spiral = {k: f["spiral"][k][()] for k in f["spiral"].keys()}
        spiral["u"] = f["u"][()]
        spiral["late"] = {k: f["late"][k][()] for k in f["late"].keys()} if "late" in f else {}
        damping = f["damping"][()]
        pairs = f["pairs"][()]
    lam = complex(a["lam_re"], a["lam_im"])
    return a, init, final, spiral, damping, pairs, lam


def _traj(out, name):
    return Trajectory.load(os.path.join(out, name))


def _phases(tr):
    ph = phases(tr.t, tr.msd)
    # the plateau level: median M between the plateau's start and the second instability's onset (or over
    # 3 / omega_i of the fit when there is none); growth_phases' median runs to the rise
    if np.isfinite(ph.t_plateau):
        stop = ph.t_second if np.isfinite(ph.t_second) else ph.t_plateau + 3.0 / abs(ph.growth.omega_i)
        w = (tr.t >= ph.t_plateau) & (tr.t <= stop)
        if w.any():
            ph = dataclasses.replace(ph, M_plateau=float(np.median(tr.msd[w])))
    return ph


def _vlines(ax, ts, labels=None):
    for k, t in enumerate(ts):
        if t is not None and np.isfinite(t):
            ax.axvline(t, color="k", ls="--", lw=0.9, alpha=0.8, label=None if labels is None else labels[k])


def _running_mean(t, y, width):
    """Mean of y over [t - width/2, t + width/2] (NaNs skipped)."""
    ok = np.isfinite(y)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, y, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(n[hi] - n[lo], 1)
