"""DIR/plots/*.png of an ensemble's statistics (granstab.ensemble.summary's
Group objects and scaling fits): the survival of gamma_c1 per group and the
finite-size fit of its median, pairs, distributions, stress. Error bars and
bands are the summary's bootstrap errors unless labelled otherwise
("spread": the standard deviation over runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .onset import CONFIDENCE

PLOTS = "plots"
FILES = ("survival.png", "pairs.png", "distributions.png", "stress.png")


def _finite(x):
    x = np.asarray(x, float)
    return x[np.isfinite(x)]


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


def _survival_curves(ax, groups, labels):
    """Kaplan-Meier S(gamma) per group from gamma = 0, its band, and the
    strain where the runs without a birth stopped (censored)."""
    for g in groups:
        km = g.survival
        x = np.concatenate([[0.0], km.strain])
        line = ax.step(x, np.concatenate([[1.0], km.survival]), where="post", label=labels[g.name])[0]
        color = line.get_color()
        low, high = np.concatenate([[1.0], km.low]), np.concatenate([[1.0], km.high])
        ax.fill_between(x, low, high, step="post", color=color, alpha=0.2, lw=0)
        censored = g.pooled["gamma_c1"]
        if np.any(~np.isfinite(censored)):
            ax.axvline(g.stats["gamma_max"], color=color, ls=":", lw=1)
    ax.axhline(0.5, color="0.5", lw=0.8, ls="--")
    ax.set(
        xlabel=r"$\gamma$",
        ylabel=r"$P(\gamma_{c1} > \gamma)$",
        ylim=(0, 1.02),
        title=f"survival of the first birth (Kaplan-Meier, {CONFIDENCE:.0%} band)",
    )


def _scaling(ax, fits):
    for fit in fits:
        ax.errorbar(
            fit["n"], fit["gamma_c1_survival_median"], yerr=fit["gamma_c1_survival_median_err"], fmt="o", capsize=3
        )
        ns = np.geomspace(fit["n"].min(), fit["n"].max(), 50)
        b, err = fit["exponent"], fit["exponent_err"]
        ax.plot(ns, fit["prefactor"] * ns**b, label=f"b = {b:.2f} ± {err:.2f}")
    ns = sorted({int(n) for fit in fits for n in fit["n"]})
    ax.set_xscale("log")
    ax.set_xticks(ns, [str(n) for n in ns])
    ax.minorticks_off()
    ax.set(
        yscale="log",
        xlabel="N",
        ylabel=r"median $\gamma_{c1}$ ± s.e.",
        title=r"finite-size scaling $\gamma_{c1} \propto N^b$",
    )


def _plot_survival(plt, groups, fits, labels, path):
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    _survival_curves(a, groups, labels)
    _scaling(b, fits)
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


def plot(out, groups, fits, labels: dict) -> list[str]:
    """The PNGs under DIR/plots (labels: group name -> legend text); their
    names relative to DIR."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(out) / PLOTS
    d.mkdir(exist_ok=True)
    survival, pairs, distributions, stress = (d / f for f in FILES)
    _plot_survival(plt, groups, fits, labels, survival)
    _plot_curves(
        plt,
        groups,
        labels,
        pairs,
        [
            ("pairs_per_mode", "complex pairs per mode (mean ± s.e.)", "err"),
            ("max_omega_i", r"largest $\omega_i$ (mean ± s.e.)", "err"),
        ],
    )
    _plot_distributions(plt, groups, labels, distributions)
    _plot_curves(
        plt,
        groups,
        labels,
        stress,
        [
            ("sigma_xy", r"$\sigma_{xy}$ (mean ± spread)", "std"),
            ("z", "z (mean ± s.e.)", "err"),
            ("sliding_fraction", "sliding fraction (mean ± s.e.)", "err"),
        ],
    )
    return [f"{PLOTS}/{f}" for f in FILES]
