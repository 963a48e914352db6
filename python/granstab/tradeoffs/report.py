"""The trade-off report: Markdown (one table per knob, the path dependence
in numbers), two PNG plots, the JSON it is made from, and the short table
of README.md's "Which settings should I use" (`settings_table`)."""

from __future__ import annotations

import math
import os

from .aqs_knobs import GAMMA_PAIRS
from .result import Knob, Report

FILES = {"report": "report.md", "json": "report.json", "knobs": "tradeoffs.png", "path": "path_dependence.png"}

ERRORS = {
    "gamma_c_first_birth": "|Δγ_c| of the first birth",
    "pairs_at_gamma": f"|Δ pairs| at γ = {GAMMA_PAIRS:g}",
    "sigma_xy_rel": "relative error of σ_xy",
    "gamma_c": "|Δγ_c|",
    "spectrum_rel": "max |Δλ| / max |λ|",
    "pairs": "|Δ pairs|",
    "pairs_missed": "pairs missed",
    "eigenvalue_abs": "max |Δλ| of the pairs found",
    "omega_i_rel": "relative error of the measured ω_i",
}


def number(x) -> str:
    """Counts as integers, other numbers to 3 significant digits, nan as '-'."""
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int) or (isinstance(x, float) and x.is_integer() and abs(x) < 1e6 and x != 0):
        return str(int(x))
    if isinstance(x, float) and not math.isfinite(x):
        return "-"
    return f"{x:.3g}" if x != 0 else "0"


def _row(cells) -> str:
    """A Markdown table row; pipes inside cells (|Δγ_c|) escaped."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def _value(name: str, x) -> str:
    """A measured value: strains to 10 digits (events are compared far below 1e-3), others as `number`."""
    return f"{x:.10g}" if name.startswith("gamma") and isinstance(x, float) and math.isfinite(x) else number(x)


def settings_table(report: Report) -> str:
    """README.md's table: for each knob and setting, the cost ratio to the
    knob's reference and the error it buys (the knob's primary error)."""
    rows = ["| knob | setting | cost ratio | error it buys |", "|---|---|---|---|"]
    for knob in report.knobs:
        for k, s in enumerate(knob.settings):
            ref = " (reference)" if s.label == knob.reference else ""
            err = f"{ERRORS[knob.primary]} = {number(s.errors[knob.primary])}"
            rows.append(_row([knob.title if k == 0 else "", s.label + ref, number(knob.cost_ratio(s)), err]))
    return "\n".join(rows)


def knob_table(knob: Knob) -> list[str]:
    errors = list(knob.settings[0].errors)
    values = list(knob.settings[0].values)
    head = ["setting", knob.cost_unit, "cost ratio"] + [ERRORS[e] for e in errors] + values
    lines = [_row(head), "|" + "---|" * len(head)]
    for s in knob.settings:
        cells = [s.label + (" (reference)" if s.label == knob.reference else ""), number(s.cost)]
        cells += [number(knob.cost_ratio(s))] + [number(s.errors[e]) for e in errors]
        cells += [_value(v, s.values[v]) for v in values]
        lines.append(_row(cells))
    return lines


def path_text(path: dict) -> list[str]:
    """What one path-dependence measurement found, in numbers."""
    name, ref = path["name"], path["reference"]
    out = [
        f"Every event (birth or death of a pair) of the {name} = {ref} run is matched to the event of the same "
        f"kind on the other paths whose Re λ_c is its mutual nearest and agrees within {path['lam_match']:g} "
        f"(relative); each γ_c is bracketed to {path['precision']:.0e} on its own path.",
        "",
        "| path | events (reference, path) | matched | median \\|Δγ_c\\| | max \\|Δγ_c\\| | max in steps of the "
        "finer path | max / bracket precision | worst event |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, r in path["against"].items():
        worst = (
            f"{r['worst_kind']} at γ_c = {r['worst_gamma_reference']:.9f} on the {ref} path, "
            f"{r['worst_gamma']:.9f} on the {label} path"
            if r["matched"]
            else "-"
        )
        out.append(
            f"| {name} = {label} | {r['events_reference']}, {r['events']} | {r['matched']} | {number(r['median'])} | "
            f"{number(r['max'])} | {number(r.get('max_in_steps', math.nan))} | "
            f"{number(r.get('max_in_precision', math.nan))} | {worst} |"
        )
    return out + [""]


PATH_TITLES = {"strain_step": "### Strain-step paths", "relaxation": "### Relaxation paths (at the default dγ)"}


def _markdown(report: Report) -> str:
    sc = report.scene
    lines = [
        "# granstab tradeoffs",
        "",
        f"Scene: N = {sc['n']} disks, φ = {sc['phi']}, seed {sc['seed']}, μ = {sc['mu']:g} (Hertz-Mindlin); "
        f"{report.plan} plan, measured in {report.seconds:.0f} s. Costs are CPU seconds "
        f"(one BLAS thread); a cost ratio is a setting's cost over its knob's reference setting, and every error "
        f"is measured against that reference. The dynamics knobs kick the pair λ = {sc['pair_lambda'][0]:.6g} + "
        f"{sc['pair_lambda'][1]:.4g} i of the state at γ = {sc['gamma_pairs']:g} (Im √λ = {sc['pair_omega_i']:.4g}).",
        "",
        f"![cost against error]({FILES['knobs']})",
        "",
        "## Which settings should I use",
        "",
        settings_table(report),
        "",
    ]
    for knob in report.knobs:
        note = f" {knob.note[0].upper()}{knob.note[1:]}." if knob.note else ""
        lines += [f"## {knob.title}", "", f"Reference: {knob.reference} ({knob.why}).{note}", ""]
        lines += knob_table(knob) + [""]
    lines += [
        "## Path dependence of γ_c",
        "",
        "The bracketing precision bounds γ_c on one path only: frictional AQS is path dependent (contacts slip "
        "differently on different strain steps and under different relaxations), so the same event sits at "
        "different strains on different paths, by the amounts measured here.",
        "",
    ]
    for key, path in report.paths.items():
        lines += [PATH_TITLES.get(key, f"### {key}"), ""] + path_text(path)
    lines += [f"![path dependence]({FILES['path']})", ""]
    return "\n".join(lines)


def _knob_panel(ax, knob: Knob):
    """Cost ratio against the primary error, log-log; errors of 0 (the
    reference, or settings that agree with it exactly) as triangles on a
    floor a decade under the smallest non-zero error."""
    from matplotlib.ticker import NullFormatter

    errors = [s.errors[knob.primary] for s in knob.settings]
    floor = min([e for e in errors if e > 0], default=1.0) / 10
    for s, e in zip(knob.settings, errors):
        x = knob.cost_ratio(s)
        color = "C3" if s.label == knob.reference else "C0"
        ax.plot(x, e if e > 0 else floor, "o" if e > 0 else "v", color=color)
        text = s.label if e > 0 else f"{s.label} (0)"
        ax.annotate(text, (x, e if e > 0 else floor), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_title(knob.title, fontsize=9)
    ax.set_xlabel(f"cost ratio (reference {knob.reference})", fontsize=8)
    ax.set_ylabel(ERRORS[knob.primary], fontsize=8)


def _plot_knobs(report: Report, file: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = 4
    rows = -(-len(report.knobs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.4 * rows), squeeze=False)
    for ax, knob in zip(axes.flat, report.knobs):
        _knob_panel(ax, knob)
    for ax in list(axes.flat)[len(report.knobs) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def _plot_path(report: Report, file: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for path in report.paths.values():
        for label, r in path["against"].items():
            if r["matched"]:
                text = f"{path['name']} = {label} against {path['reference']}"
                ax.semilogy(r["gamma_c"], r["delta"], "o" if path["name"] == "dγ" else "s", label=text)
    ax.axhline(next(iter(report.paths.values()))["precision"], color="k", ls=":", label="bracketing precision")
    ax.set_xlabel("γ_c on the reference path")
    ax.set_ylabel("|Δγ_c| of the same event")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def write_report(report: Report, out: str) -> str:
    """out/report.md, report.json and the two plots; returns the report's path."""
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, FILES["json"]), "w") as f:
        f.write(report.to_json())
    _plot_knobs(report, os.path.join(out, FILES["knobs"]))
    _plot_path(report, os.path.join(out, FILES["path"]))
    path = os.path.join(out, FILES["report"])
    with open(path, "w") as f:
        f.write(_markdown(report))
    return path
