"""Fig. 4: |lambda_1 - lambda_2| against |gamma - gamma_c| at the bracketed
events of both AQS runs, and the fitted square-root exponents."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...bracketing import EVENT_BIRTH
from ..claims import compare
from ..presets import Preset
from .common import Description, fmt_pm, new_figure, read_aqs, save_figure

PAPER = (
    "|λ_r¹ − λ_r²| ∝ |γ_c − γ|^x with x ≈ 0.5 as γ approaches γ_c1 (a) or departs beyond γ_c2 (b), "
    "for events in samples with N = 500, 1000 and μ = 0.5, 10; the solid lines have slope 0.5."
)
RUNS = (("aqs_main", "o"), ("aqs_second", "^"), ("aqs_large", "s"))  # run file key, marker
PLOTTED = 4  # events drawn per run and panel: at evenly spaced quantiles of their mean exponent
NEAR_HALF = 0.1  # an exponent "near 1/2"
MOST = 0.9  # "nearly all" the fits near 1/2: at least this fraction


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
    probes: tuple  # per event with both fits: its probes
    outlier: tuple  # per event with both fits: either exponent more than NEAR_HALF from 1/2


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


def _both_fits(ev, kind: int | None = None) -> list[int]:
    """The events (of `kind`, or of either) with a square-root fit on both sides."""
    return [
        k
        for k in range(len(ev["kind"]))
        if (kind is None or ev["kind"][k] == kind) and np.isfinite(ev["x_real"][k]) and np.isfinite(ev["x_complex"][k])
    ]


def representative(ev, events: list[int], count: int) -> list[int]:
    """`count` of `events` at evenly spaced quantiles (1/2c, 3/2c, ...) of
    their mean exponent (x_real + x_complex) / 2: the spread of the run's
    fits, not its extremes (all of them if there are at most `count`)."""
    order = sorted(events, key=lambda k: (0.5 * (ev["x_real"][k] + ev["x_complex"][k]), float(ev["gamma_c"][k])))
    if len(order) <= count:
        return order
    return [order[int((j + 0.5) * len(order) / count)] for j in range(count)]


def _plotted_events(key: str, marker: str, d, kind: int) -> list[EventFit]:
    """PLOTTED representative events of `kind` with both fits, by strain."""
    ev, probes, n, mu = d["events"], d["probes"], d["scene"]["n"], d["scene"]["mu"]
    out = []
    for k in sorted(representative(ev, _both_fits(ev, kind), PLOTTED), key=lambda k: float(ev["gamma_c"][k])):
        x, y, c = _event_points(probes, ev, k)
        gc, xr, xre, xc, xce = (
            float(ev[c_][k]) for c_ in ("gamma_c", "x_real", "x_real_err", "x_complex", "x_complex_err")
        )
        kind_name = "birth" if kind == EVENT_BIRTH else "death"
        out.append(EventFit(key, n, mu, kind_name, gc, xr, xre, xc, xce, int(ev["probes"][k]), marker, x, y, c))
    return out


def _run_exponents(d) -> RunExponents:
    ev = d["events"]
    sides = {side: tuple(float(x) for x in ev[f"x_{side}"] if np.isfinite(x)) for side in ("real", "complex")}
    both = _both_fits(ev)
    far = tuple(bool(abs(ev["x_real"][k] - 0.5) > NEAR_HALF or abs(ev["x_complex"][k] - 0.5) > NEAR_HALF) for k in both)
    probes = tuple(int(ev["probes"][k]) for k in both)
    return RunExponents(
        d["scene"]["n"], d["scene"]["mu"], sides["real"], sides["complex"], len(ev["kind"]), probes, far
    )


def measure(out, preset: Preset) -> SquareRoot:
    runs, plotted = {}, []
    for key, marker in RUNS:
        if key == "aqs_large" and preset.large is None:
            continue
        d = read_aqs(out, key)
        if not d["events"]:
            continue
        runs[key] = _run_exponents(d)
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
    """Per run and side: mean, median, fraction near 1/2; then over all runs:
    the medians, the fraction near 1/2, the events with an exponent far from
    1/2 and the probes they and all events took."""
    nums = {}
    for key, r in m.runs.items():
        for side in ("real", "complex"):
            x = np.array(getattr(r, side))
            if x.size:
                nums[f"{key}_{side}_mean"] = float(x.mean())
                nums[f"{key}_{side}_median"] = float(np.median(x))
                nums[f"{key}_{side}_within"] = float(np.mean(np.abs(x - 0.5) < NEAR_HALF))
    ar, ac = (np.array([x for r in m.runs.values() for x in getattr(r, side)]) for side in ("real", "complex"))
    every = np.concatenate([ar, ac])
    probes = np.array([p for r in m.runs.values() for p in r.probes], dtype=float)
    far = np.array([f for r in m.runs.values() for f in r.outlier], dtype=bool)
    nums.update(
        all_real_median=float(np.median(ar)) if ar.size else float("nan"),
        all_complex_median=float(np.median(ac)) if ac.size else float("nan"),
        fits=int(every.size),
        all_within=float(np.mean(np.abs(every - 0.5) < NEAR_HALF)) if every.size else float("nan"),
        both_events=int(far.size),
        outlier_events=int(far.sum()),
        probes_median=float(np.median(probes)) if probes.size else float("nan"),
        outlier_probes_median=float(np.median(probes[far])) if far.any() else float("nan"),
    )
    return nums


def _run_line(r: RunExponents) -> str:
    parts = []
    for side in ("real", "complex"):
        x = np.array(getattr(r, side))
        if x.size:
            near = np.mean(np.abs(x - 0.5) < NEAR_HALF)
            parts.append(
                f"{side} side x = {x.mean():.3f} (median {np.median(x):.3f}, sd {x.std():.3f}, "
                f"{x.size} fits, {near:.0%} within {NEAR_HALF:g} of 1/2)"
            )
    return f"N = {r.n}, μ = {r.mu:g}: {r.events} events; " + "; ".join(parts) + "."


def _claims(nums: dict) -> list:
    lines = [
        compare(
            "all_within",
            ">=",
            "most",
            f"{{all_within:.0%}} of the {{fits:.0f}} fitted exponents lie within {NEAR_HALF:g} of 1/2 (at least "
            "{most:.0%}: the paper's square root).",
            f"Only {{all_within:.0%}} of the {{fits:.0f}} fitted exponents lie within {NEAR_HALF:g} of 1/2 (fewer "
            "than {most:.0%}).",
            all_within=nums["all_within"],
            fits=nums["fits"],
            most=MOST,
        ),
        compare(
            "outlier_events",
            "<=",
            "zero",
            f"No event with both fits has an exponent more than {NEAR_HALF:g} from 1/2.",
            f"{{outlier_events:.0f}} of the {{both_events:.0f}} events with both fits have an exponent more than "
            f"{NEAR_HALF:g} from 1/2.",
            outlier_events=nums["outlier_events"],
            both_events=nums["both_events"],
            zero=0.0,
        ),
    ]
    if nums["outlier_events"] > 0:
        lines.append(
            compare(
                "outlier_probes_median",
                ">",
                "probes_median",
                "Those events took more probes (median {outlier_probes_median:.0f}) than all events with both fits "
                "(median {probes_median:.0f}).",
                "Those events took no more probes (median {outlier_probes_median:.0f}) than all events with both "
                "fits (median {probes_median:.0f}).",
                outlier_probes_median=nums["outlier_probes_median"],
                probes_median=nums["probes_median"],
            )
        )
    return lines


def describe(m: SquareRoot, preset: Preset) -> Description:
    nums = numbers(m)
    lines: list = [_run_line(r) for r in m.runs.values()]
    lines += _claims(nums)
    quantiles = ", ".join(f"{100 * (j + 0.5) / PLOTTED:g}" for j in range(PLOTTED))
    lines += [
        f"Plotted events, per run and kind: the {PLOTTED} at the {quantiles} % quantiles of their mean exponent "
        f"(x_real + x_complex)/2 among the events with both fits (all of them if there are at most {PLOTTED}); "
        "x ± standard error of the log-log fit:",
        "",
        "| run | kind | γ_c | x (real side) | x (complex side) | probes |",
        "|---|---|---|---|---|---|",
    ]
    for e in m.plotted:
        lines.append(
            f"| N={e.n}, μ={e.mu:g} | {e.kind} | {e.gamma_c:.7f} | {fmt_pm(e.x_real, e.x_real_err, 3)} | "
            f"{fmt_pm(e.x_complex, e.x_complex_err, 3)} | {e.probes} |"
        )
    diffs = []
    sizes = sorted({r.n for r in m.runs.values()})
    if sizes != [500, 1000]:
        diffs.append(f"Fig. 4 uses the events of N = {', '.join(map(str, sizes))} instead of N = 500 and 1000.")
    return Description(lines, diffs)
