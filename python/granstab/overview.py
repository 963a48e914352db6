"""An AQS run at a glance (`granstab inspect RUN.h5 --plot`): shear stress,
pressure, complex pairs and the largest growth rate against the strain, with
the bracketed births and deaths of pairs marked."""

from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .bracketing import EVENT_BIRTH, EVENT_DEATH
from .storage import RunData, RunFile

PANELS = (
    ("sigma_xy", r"$\sigma_{xy}$"),
    ("pressure", r"$P$"),
    ("n_pairs", "complex pairs"),
    ("max_omega_i", r"max $\omega_i$"),
)
"""(record column, axis label) of each panel, top to bottom."""
EVENT_STYLE = {EVENT_BIRTH: ("birth", "tab:green", "-"), EVENT_DEATH: ("death", "tab:red", "--")}
"""Event kind (the run file's events/kind) -> label, colour, line style."""


def default_png(run_path) -> str:
    """RUN.h5 -> RUN.png beside it."""
    return os.path.splitext(os.fspath(run_path))[0] + ".png"


def plot_run(run_path, png=None, dpi: int = 110) -> str:
    """Draw the run file's records against gamma into `png` (default: beside
    the run file, default_png); the path written. A run file without records
    is an InvalidInput (RunFile.read names what is wrong)."""
    data = RunFile(run_path).read()
    png = default_png(run_path) if png is None else os.fspath(png)
    fig = Figure(figsize=(7.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    draw_run(axes, data)
    sc = data.scene
    fig.suptitle(f"{os.path.basename(data.path)}: N = {sc['n']}, mu = {sc['mu']}, seed = {sc['seed']}")
    fig.savefig(png, dpi=dpi)
    return png


def draw_run(axes, data: RunData) -> None:
    """The panels of plot_run on `axes` (one per PANELS row)."""
    rec, ev = data.records, data.events
    gamma = np.asarray(rec.get("gamma", []))
    for ax, (column, label) in zip(axes, PANELS):
        values = np.asarray(rec.get(column, []))
        if column == "n_pairs":
            ax.step(gamma, values, where="post", color="k", lw=1.0)
        else:
            ax.plot(gamma, values, color="k", lw=1.0)
        ax.set_ylabel(label)
    kinds = np.asarray(ev.get("kind", []), int)
    strains = np.asarray(ev.get("gamma_c", []), float)
    for kind, (name, colour, style) in EVENT_STYLE.items():
        at = strains[kinds == kind]
        for ax in axes:
            for k, g in enumerate(at):
                ax.axvline(
                    g, color=colour, ls=style, lw=0.8, alpha=0.7, label=f"{name} ({at.size})" if k == 0 else None
                )
    if kinds.size:
        axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel(r"$\gamma$")
