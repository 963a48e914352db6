"""DIR/report.md from the statistics of granstab.ensemble.summary (its
Group objects and scaling fits; the numbers are also in DIR/summary.h5),
with the plots of granstab.ensemble.plots. Every sentence about the runs is
filled from those numbers; every table entry says what it is (estimate ±
standard error, [confidence band], spread) and is rounded to two
significant digits of its error."""

from __future__ import annotations

import math
from pathlib import Path

from .bootstrap import RESAMPLES
from .onset import CONFIDENCE
from .plots import plot

REPORT = "report.md"
MISSING = "–"


def _decimals(err: float) -> int:
    """Decimal places that show `err` to two significant digits."""
    return 1 - math.floor(math.log10(err))


def _scientific(v: float) -> bool:
    return v != 0 and not 1e-2 <= abs(v) < 1e4


def number(v: float, err: float | None = None) -> str:
    """v to two significant digits of err; three significant digits when
    no error is known."""
    if v is None or not math.isfinite(v):
        return MISSING
    if err is None or not math.isfinite(err) or err <= 0:
        return f"{v:.3g}"
    places = _decimals(err)
    if _scientific(v):
        return f"{v:.{max(0, places + math.floor(math.log10(abs(v))))}e}"
    return f"{round(v, places):.{max(0, places)}f}"


def spread(v: float) -> str:
    """A spread (no error of its own): two significant digits."""
    return f"{v:.2g}" if v is not None and math.isfinite(v) else MISSING


def with_error(v: float, err: float | None) -> str:
    """'v ± err', err to two significant digits (or v alone)."""
    if v is None or not math.isfinite(v) or err is None or not math.isfinite(err) or err <= 0:
        return number(v)
    e = f"{err:.1e}" if _scientific(v) else f"{round(err, _decimals(err)):.{max(0, _decimals(err))}f}"
    return f"{number(v, err)} ± {e}"


def _band(lo: float, hi: float, err: float) -> str:
    """'[lo, hi]' rounded as the estimate; an open end is '…'."""
    show = lambda x: number(x, err) if math.isfinite(x) else "…"
    return f"[{show(lo)}, {show(hi)}]"


def _onset_cells(s: dict) -> list[str]:
    err = s["gamma_c1_survival_median_err"]
    median = with_error(s["gamma_c1_survival_median"], err)
    band = _band(s["gamma_c1_survival_median_lo"], s["gamma_c1_survival_median_hi"], err)
    quartiles = f"{number(s['gamma_c1_survival_q25'], err)}, {number(s['gamma_c1_survival_q75'], err)}"
    censored = s["runs"] - s["runs_with_birth"]
    return [f"{censored}/{s['runs']} (γ_max {number(s['gamma_max'])})", f"{median} {band}", quartiles]


def _group_rows(groups, labels) -> list[str]:
    head = (
        f"| parameters | group | runs | no birth by γ_max | γ_c1 median ± s.e. [{CONFIDENCE:.0%} band] "
        "| γ_c1 quartiles 25%, 75% | births / strain / mode ± s.e. | deaths / strain / mode ± s.e. "
        "| x real: median ± s.e. (spread) | x complex: median ± s.e. (spread) |"
    )
    rows = [head, "|" + "---|" * 10]
    for g in groups:
        s = g.stats
        exps = [
            f"{with_error(s[f'x_{k}_median'], s[f'x_{k}_median_err'])} ({spread(s[f'x_{k}_spread'])})"
            for k in ("real", "complex")
        ]
        cells = [
            labels[g.name],
            f"`{g.name}`",
            str(s["runs"]),
            *_onset_cells(s),
            with_error(s["birth_rate"], s["birth_rate_err"]),
            with_error(s["death_rate"], s["death_rate_err"]),
            *exps,
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def _scaling_lines(fits, labels_by_name) -> list[str]:
    if not fits:
        return ["No family of groups that differ only in N has a defined median γ_c1 at two N or more: no fit."]
    lines = ["| N | γ_c1 median ± s.e. | b ± s.e. | resamples with every median defined |", "|---|---|---|---|"]
    for fit in fits:
        ns = ", ".join(str(int(n)) for n in fit["n"])
        medians = "; ".join(
            with_error(m, e) for m, e in zip(fit["gamma_c1_survival_median"], fit["gamma_c1_survival_median_err"])
        )
        b = with_error(fit["exponent"], fit["exponent_err"])
        lines.append(f"| {ns} | {medians} | {b} | {fit['resamples_defined']:.0%} |")
    for fit in fits:
        if fit["left_out"]:
            left = ", ".join(labels_by_name[name] for name in fit["left_out"])
            lines += ["", f"Left out of the fit (median not defined): {left}."]
    return lines


def _intro(groups) -> list[str]:
    runs = sum(g.stats["runs"] for g in groups)
    censored = sum(g.stats["runs"] - g.stats["runs_with_birth"] for g in groups)
    return [
        f"{runs} finished runs in {len(groups)} groups (the runs of a group differ only in their seed); "
        f"{censored} of them had no birth of a complex pair by their γ_max.",
        "",
        "How to read the tables: `a ± e` is an estimate and its standard error, the standard deviation "
        f"over {RESAMPLES} bootstrap resamples of the runs of a group; `[lo, hi]` is the "
        f"{CONFIDENCE:.0%} confidence band of the Kaplan-Meier median; `(s)` is a spread of the runs' values "
        "(half the 16-84% range), not an error. γ_c1 is the strain of a run's first birth; a run without one "
        "is censored at its γ_max and counted as such (Kaplan-Meier), not left out. Numbers are rounded to "
        "two significant digits of their error; all of them are in summary.h5.",
    ]


def write_report(out, groups, fits, labels: dict) -> Path:
    """DIR/report.md (labels: group name -> its parameters, as text)."""
    path = Path(out) / REPORT
    if not groups:
        path.write_text("# Ensemble report\n\nNo finished runs yet.\n")
        return path
    lines = ["# Ensemble report", "", *_intro(groups), "", *_group_rows(groups, labels), ""]
    warned = [g.warning for g in groups if g.warning is not None]
    if warned:
        lines += ["## Warnings", "", *[f"- {w}" for w in warned], ""]
    lines += ["## Finite-size scaling of the first birth", "", *_scaling_lines(fits, labels), ""]
    lines += ["## Plots", ""]
    lines += [f"![{Path(p).stem}]({p})" for p in plot(out, groups, fits, labels)]
    path.write_text("\n".join(lines) + "\n")
    return path
