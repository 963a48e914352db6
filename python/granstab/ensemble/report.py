"""DIR/report.md and its plots DIR/plots/*.png from the statistics of
granstab.ensemble.summary (its Group objects and scaling fits; the
numbers are also in DIR/summary.h5). Error bars and bands are the
bootstrap errors of the summary; "spread" bands are the standard
deviation over runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

REPORT = "report.md"
PLOTS = "plots"


def _label(g, varying: list[str]) -> str:
    keys = ["n", *[k for k in varying if k != "n"]]
    return ", ".join(f"{k}={g.scene.get(k, g.protocol.get(k))}" for k in keys)


def _varying(groups) -> list[str]:
    """Parameter names whose value differs between groups (seed aside)."""
    keys: dict[str, set] = {}
    for g in groups:
        for k, v in [*g.scene.items(), *g.protocol.items()]:
            if k != "seed":
                keys.setdefault(k, set()).add(str(v))
    return sorted(k for k, vals in keys.items() if len(vals) > 1)


def _fmt(v, err=None) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v:.4g}" if err is None or not math.isfinite(err) else f"{v:.4g} ± {err:.2g}"


def _band(ax, x, mean, err, label):
    line = ax.plot(x, mean, label=label)[0]
    if np.all(np.isfinite(err)):
        ax.fill_between(x, mean - err, mean + err, color=line.get_color(), alpha=0.25, lw=0)


def _histograms(ax, groups, labels, key):
    """One histogram per group of pooled[key], on bins shared by all."""
    values = {g.name: _finite(g.pooled[key]) for g in groups}
    every = np.concatenate(list(values.values()))
    if not every.size:
        return
    lo, hi = every.min(), every.max()
    if hi == lo:  # one value: a bin around it
        half = 0.05 * abs(lo) if lo else 0.5
        lo, hi = lo - half, hi + half
    bins = np.histogram_bin_edges(every, bins=min(30, max(5, every.size // 5)), range=(lo, hi))
    for name, x in values.items():
        if x.size:
            ax.hist(x, bins=bins, alpha=0.5, label=labels[name])


def _plot_onset(plt, groups, fits, labels, path):
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    _histograms(a, groups, labels, "gamma_c1")
    a.set(xlabel=r"$\gamma_{c1}$ (first birth)", ylabel="runs", title="first-birth strain")
    for fit in fits:
        b.errorbar(fit["n"], fit["gamma_c1_mean"], yerr=fit["gamma_c1_err"], fmt="o", capsize=3)
        ns = np.geomspace(fit["n"].min(), fit["n"].max(), 50)
        b.plot(
            ns, fit["prefactor"] * ns ** fit["exponent"], label=f"N^({fit['exponent']:.2f} ± {fit['exponent_err']:.2f})"
        )
    b.set(xscale="log", yscale="log", xlabel="N", ylabel=r"mean $\gamma_{c1}$", title="finite-size scaling")
    for ax in (a, b):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_curves(plt, groups, labels, path, panels):
    """panels: (curve name, y label, band: 'err' or 'std')."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4))
    for ax, (name, ylabel, band) in zip(np.atleast_1d(axes), panels):
        for g in groups:
            c = g.curves
            _band(ax, c["gamma"], c[name + "_mean"], c[f"{name}_{band}"], labels[g.name])
        ax.set(xlabel=r"$\gamma$", ylabel=ylabel)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_distributions(plt, groups, labels, path):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, (key, xlabel) in zip(
        axes, (("x_real", "exponent (real side)"), ("x_complex", "exponent (complex side)"), ("omega_i", r"$\omega_i$"))
    ):
        _histograms(ax, groups, labels, key)
        ax.set(xlabel=xlabel, ylabel="count")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _finite(x):
    x = np.asarray(x, float)
    return x[np.isfinite(x)]


def plot(out, groups, fits) -> list[str]:
    """The PNGs under DIR/plots; their names relative to DIR."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(out) / PLOTS
    d.mkdir(exist_ok=True)
    labels = {g.name: _label(g, _varying(groups)) for g in groups}
    _plot_onset(plt, groups, fits, labels, d / "onset.png")
    _plot_curves(
        plt,
        groups,
        labels,
        d / "pairs.png",
        [("pairs_per_mode", "complex pairs per mode", "err"), ("max_omega_i", r"largest $\omega_i$", "err")],
    )
    _plot_distributions(plt, groups, labels, d / "distributions.png")
    _plot_curves(
        plt,
        groups,
        labels,
        d / "stress.png",
        [
            ("sigma_xy", r"$\sigma_{xy}$ (mean, spread)", "std"),
            ("z", "z (mean ± err)", "err"),
            ("sliding_fraction", "sliding fraction (mean ± err)", "err"),
        ],
    )
    return [f"{PLOTS}/{n}" for n in ("onset.png", "pairs.png", "distributions.png", "stress.png")]


def _group_rows(groups, labels) -> list[str]:
    head = (
        "| group | parameters | runs | with a birth | mean γ_c1 | median γ_c1 | births / strain / mode "
        "| deaths / strain / mode | x real (median, ±16-84 %) | x complex (median, ±16-84 %) |"
    )
    rows = [head, "|" + "---|" * 10]
    for g in groups:
        s = g.stats
        rows.append(
            f"| `{g.name}` | {labels[g.name]} | {s['runs']} | {s['runs_with_birth']} "
            f"| {_fmt(s['gamma_c1_mean'], s['gamma_c1_err'])} | {_fmt(s['gamma_c1_median'])} "
            f"| {_fmt(s['birth_rate'], s['birth_rate_err'])} | {_fmt(s['death_rate'], s['death_rate_err'])} "
            f"| {_fmt(s['x_real_median'], s['x_real_median_err'])} (±{_fmt(s['x_real_spread'])}) "
            f"| {_fmt(s['x_complex_median'], s['x_complex_median_err'])} (±{_fmt(s['x_complex_spread'])}) |"
        )
    return rows


def write_report(out, groups, fits) -> Path:
    path = Path(out) / REPORT
    if not groups:
        path.write_text("# Ensemble report\n\nNo finished runs yet.\n")
        return path
    labels = {g.name: _label(g, _varying(groups)) for g in groups}
    lines = [
        "# Ensemble report",
        "",
        f"{sum(g.stats['runs'] for g in groups)} finished runs in {len(groups)} groups "
        "(runs of a group differ only in their seed). Errors (±) are bootstrap standard "
        "errors over the runs of a group; the numbers are in summary.h5.",
        "",
        *_group_rows(groups, labels),
        "",
        "## Finite-size scaling of the first birth",
        "",
    ]
    if fits:
        lines += ["| groups | N | mean γ_c1 | fit γ_c1 ∝ N^b: b |", "|---|---|---|---|"]
        for fit in fits:
            ns = ", ".join(str(int(n)) for n in fit["n"])
            means = ", ".join(_fmt(m, e) for m, e in zip(fit["gamma_c1_mean"], fit["gamma_c1_err"]))
            lines.append(
                f"| {', '.join(f'`{n}`' for n in fit['groups'])} | {ns} | {means} "
                f"| {_fmt(fit['exponent'], fit['exponent_err'])} |"
            )
    else:
        lines.append("No family of groups that differ only in N (with births) to fit.")
    lines += ["", "## Plots", ""]
    lines += [f"![{Path(p).stem}]({p})" for p in plot(out, groups, fits)]
    path.write_text("\n".join(lines) + "\n")
    return path
