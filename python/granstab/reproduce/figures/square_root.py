"""Fig. 4: |lambda_1 - lambda_2| against |gamma - gamma_c| at the bracketed
events of both AQS runs, and the fitted square-root exponents."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..presets import Preset
from .common import Description, fmt_pm, new_figure, read_aqs, save_figure

PAPER = (
    "|λ_r¹ − λ_r²| ∝ |γ_c − γ|^x with x ≈ 0.5 as γ approaches γ_c1 (a) or departs beyond γ_c2 (b), "
    "for events in samples with N = 500, 1000 and μ = 0.5, 10; the solid lines have slope 0.5."
)
RUNS = (("aqs_main", "o"), ("aqs_second", "^"))  # run file key, marker
PLOTTED = 4  # events drawn per run and panel (those with most probes)
NEAR_HALF = 0.1  # an exponent "near 1/2"


@dataclass(frozen=True)
class EventFit:
    """One plotted event: its run, kind, fitted exponents and its probes' |gamma - gamma_c|, |lambda_1 - lambda_2|."""

    run: str
    n: int
    mu: float
    kind: str  # "birth" or "death"
    gamma_c: float
    x_real: float
    x_real_err: float
    x_complex: float
    x_complex_err: float
    probes: int
    marker: str
    distance: np.ndarray
    gap: np.ndarray
    complex_side: np.ndarray


@dataclass(frozen=True)
class RunExponents:
    """Every fitted exponent of one AQS run, per side."""

    n: int
    mu: float
    real: tuple
    complex: tuple
    events: int


@dataclass(frozen=True)
class SquareRoot:
    runs: dict  # run key -> RunExponents
    plotted: tuple  # EventFit per run: its births, then its deaths (panel 0: births, 1: deaths)


def _event_points(probes, ev, k):
    idx = int(ev["index"][k])
    m = probes["event"] == idx
    g, dlt, c = probes["gamma"][m], probes["delta"][m], probes["complex"][m].astype(bool)
    gc = float(ev["gamma_c"][k])
    mind = 2.0 * float(ev["gamma_hi"][k] - ev["gamma_lo"][k])
    keep = (np.abs(g - gc) > mind) & (dlt > 0) & np.isfinite(dlt)
    return np.abs(g - gc)[keep], dlt[keep], c[keep]


def _plotted_events(key: str, marker: str, d, kind: int) -> list[EventFit]:
    """The PLOTTED events of `kind` with both fits and most probes, by strain."""
    ev, probes, n, mu = d["events"], d["probes"], d["scene"]["n"], d["scene"]["mu"]
    both = [
        k
        for k in range(len(ev["kind"]))
        if ev["kind"][k] == kind and np.isfinite(ev["x_real"][k]) and np.isfinite(ev["x_complex"][k])
    ]
    both.sort(key=lambda k: (-int(ev["probes"][k]), float(ev["gamma_c"][k])))
    out = []
    for k in sorted(both[:PLOTTED], key=lambda k: float(ev["gamma_c"][k])):
        x, y, c = _event_points(probes, ev, k)
        gc, xr, xre, xc, xce = (
            float(ev[c_][k]) for c_ in ("gamma_c", "x_real", "x_real_err", "x_complex", "x_complex_err")
        )
        kind_name = "birth" if kind == 0 else "death"
        out.append(EventFit(key, n, mu, kind_name, gc, xr, xre, xc, xce, int(ev["probes"][k]), marker, x, y, c))
    return out


def measure(out, preset: Preset) -> SquareRoot:
    runs, plotted = {}, []
    for key, marker in RUNS:
        d = read_aqs(out, key)
        ev = d["events"]
        if not ev:
            continue
        sides = {side: tuple(float(x) for x in ev[f"x_{side}"] if np.isfinite(x)) for side in ("real", "complex")}
        runs[key] = RunExponents(d["scene"]["n"], d["scene"]["mu"], sides["real"], sides["complex"], len(ev["kind"]))
        for kind in (0, 1):
            plotted += _plotted_events(key, marker, d, kind)
    return SquareRoot(runs, tuple(plotted))


def draw(m: SquareRoot, out) -> str:
    fig, ax = new_figure(1, 2, size=(11.0, 5.0))
    color = [0, 0]
    for e in m.plotted:
        panel = 0 if e.kind == "birth" else 1
        col = f"C{color[panel] % 10}"
        color[panel] += 1
        c = e.complex_side
        lab = f"N={e.n}, μ={e.mu:g}, γc={e.gamma_c:.5f}"
        ax[0, panel].loglog(e.distance[~c], e.gap[~c], e.marker, color=col, ms=4, label=lab)
        ax[0, panel].loglog(e.distance[c], e.gap[c], e.marker, mfc="none", color=col, ms=4)
    for panel in range(2):
        a = ax[0, panel]
        xl, yl = a.get_xlim(), a.get_ylim()
        xs = np.geomspace(xl[0], xl[1], 10)
        mid_x = math.sqrt(xl[0] * xl[1])
        for c in np.geomspace(yl[0], yl[1], 5)[1:-1]:
            a.loglog(xs, c * (xs / mid_x) ** 0.5, "-", color="k", lw=0.8, alpha=0.6)
        a.set_xlim(xl)
        a.set_ylim(yl)
        a.set_xlabel(r"$|\gamma - \gamma_c|$")
        a.set_ylabel(r"$|\lambda_1 - \lambda_2|$")
        title = "filled: real side, open: complex side (2 Im λ)"
        a.legend(fontsize=6, loc="lower right", ncol=1, title=title, title_fontsize=6)
    ax[0, 0].set_title("(a) births: approach to γ_c1 (black lines: slope 1/2)", fontsize=10)
    ax[0, 1].set_title("(b) deaths: departure beyond γ_c2", fontsize=10)
    return save_figure(fig, out, 4)


def numbers(m: SquareRoot) -> dict:
    """Per run and side: mean, median, fraction near 1/2; then the medians over all runs."""
    nums = {}
    for key, r in m.runs.items():
        for side in ("real", "complex"):
            x = np.array(getattr(r, side))
            if x.size:
                nums[f"{key}_{side}_mean"] = float(x.mean())
                nums[f"{key}_{side}_median"] = float(np.median(x))
                nums[f"{key}_{side}_within"] = float(np.mean(np.abs(x - 0.5) < NEAR_HALF))
    ar, ac = (np.array([x for r in m.runs.values() for x in getattr(r, side)]) for side in ("real", "complex"))
    nums.update(
        all_real_median=float(np.median(ar)) if ar.size else float("nan"),
        all_complex_median=float(np.median(ac)) if ac.size else float("nan"),
    )
    return nums


def describe(m: SquareRoot, preset: Preset) -> Description:
    lines = []
    for r in m.runs.values():
        parts = []
        for side in ("real", "complex"):
            x = np.array(getattr(r, side))
            if x.size:
                near = np.mean(np.abs(x - 0.5) < NEAR_HALF)
                parts.append(
                    f"{side} side x = {x.mean():.3f} (median {np.median(x):.3f}, sd {x.std():.3f}, "
                    f"{x.size} fits, {near:.0%} within 0.1 of 1/2)"
                )
        lines.append(f"N = {r.n}, μ = {r.mu:g}: {r.events} events; " + "; ".join(parts) + ".")
    lines += ["Plotted events (x ± standard error of the log-log fit):", ""]
    lines += ["| run | kind | γ_c | x (real side) | x (complex side) | probes |", "|---|---|---|---|---|---|"]
    for e in m.plotted:
        lines.append(
            f"| N={e.n}, μ={e.mu:g} | {e.kind} | {e.gamma_c:.7f} | {fmt_pm(e.x_real, e.x_real_err, 3)} | "
            f"{fmt_pm(e.x_complex, e.x_complex_err, 3)} | {e.probes} |"
        )
    diffs = []
    if any(r.n != 500 for r in m.runs.values()):
        diffs.append("Fig. 4 uses the small scenes' events instead of N = 500 and 1000.")
    every = np.array([x for r in m.runs.values() for side in ("real", "complex") for x in getattr(r, side)])
    frac = np.mean(np.abs(every - 0.5) < NEAR_HALF) if every.size else float("nan")
    if frac < 0.9:
        diffs.append(
            f"Fig. 4: {1 - frac:.0%} of the fitted exponents are more than 0.1 from 1/2; these are "
            "events where a contact opens or closes within the bracket (the eigenvalues jump "
            "instead of colliding continuously) or fits with few probes."
        )
    return Description(lines, diffs)
