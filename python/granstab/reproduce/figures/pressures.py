"""Fig. 10: the distribution of the contact virials P_ij and the mean
particle pressure per contact number, at the kick and late in the run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import contact_pressures, pdf, pressure_by_z
from ..presets import Preset
from .common import Description, fmt, late_label, new_figure, read_kicked_state, rel, save_figure

PAPER = (
    "(a) The distribution of P_ij = r_ij·F_ij at t = 0 and after the secondary instability: the final "
    "state has a longer tail; (b) the mean P_i of the particles with z contacts is higher for all z "
    "after the nonlinear dynamics."
)


@dataclass(frozen=True)
class PressureNumbers:
    mean0: float
    mean1: float
    q99_0: float
    q99_1: float
    max0: float
    max1: float


@dataclass(frozen=True)
class Pressures:
    numbers: PressureNumbers
    p0: np.ndarray  # P_ij at t = 0
    p1: np.ndarray  # P_ij late in the run (pooled over its states)
    z0: np.ndarray  # contact numbers at t = 0 ...
    m0: np.ndarray  # ... and the mean P_i of the disks with each
    z1: np.ndarray
    m1: np.ndarray
    after_label: str


def _mean_pressure_by_z(ks) -> tuple[np.ndarray, np.ndarray]:
    """(z, mean P_i of the disks with z contacts) late in the run (or at its end)."""
    late = ks.late
    if not late:
        z1, m1, _ = pressure_by_z(ks.final)
        return z1, m1
    zl, pl = late["z"].ravel().astype(int), late["pi"].ravel()
    z1 = np.unique(zl)
    return z1, np.array([pl[zl == k].mean() for k in z1])


def measure(out, preset: Preset) -> Pressures:
    ks = read_kicked_state(out)
    late = ks.late
    p0 = contact_pressures(ks.initial)
    p1 = late["pij"] if late else contact_pressures(ks.final)
    label = late_label(late, "end of the run")
    z0, m0, _ = pressure_by_z(ks.initial)
    z1, m1 = _mean_pressure_by_z(ks)
    numbers = PressureNumbers(
        mean0=float(p0.mean()),
        mean1=float(p1.mean()),
        q99_0=float(np.quantile(p0, 0.99)),
        q99_1=float(np.quantile(p1, 0.99)),
        max0=float(p0.max()),
        max1=float(p1.max()),
    )
    return Pressures(numbers, p0, p1, z0, m0, z1, m1, label)


def draw(m: Pressures, out) -> str:
    p0, p1 = m.p0, m.p1
    lo, hi = min(p0.min(), p1.min()), max(p0.max(), p1.max())
    bins = max(8, min(40, int(np.sqrt(min(p0.size, p1.size)) * 2)))
    x0, h0 = pdf(p0, bins=bins, log=True, range=(lo, hi))
    x1, h1 = pdf(p1, bins=bins, log=True, range=(lo, hi))
    fig, ax = new_figure(1, 2, size=(11.0, 4.8))
    ax[0, 0].loglog(x0[h0 > 0], h0[h0 > 0], "o-", color="C0", ms=4, label="t = 0")
    ax[0, 0].loglog(x1[h1 > 0], h1[h1 > 0], "s-", color="C3", ms=4, label=m.after_label)
    ax[0, 0].set_xlabel(r"$P_{ij} = r_{ij}\cdot F_{ij}$")
    ax[0, 0].set_ylabel("probability density")
    ax[0, 0].set_title("(a) distribution of the contact virials P_ij", fontsize=10)
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].plot(m.z0, m.m0, "o-", color="C0", label="t = 0")
    ax[0, 1].plot(m.z1, m.m1, "s-", color="C3", label=m.after_label)
    ax[0, 1].xaxis.get_major_locator().set_params(integer=True)
    ax[0, 1].set_xlabel("contacts z of the disk")
    ax[0, 1].set_ylabel(r"mean $P_i$")
    ax[0, 1].set_title("(b) mean particle pressure per z", fontsize=10)
    ax[0, 1].ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    ax[0, 1].legend(fontsize=8)
    return save_figure(fig, out, 10)


def describe(m: Pressures, preset: Preset) -> Description:
    p0, p1 = m.p0, m.p1
    before = dict(zip(m.z0.tolist(), m.m0))
    after = dict(zip(m.z1.tolist(), m.m1))
    common = sorted(set(before) & set(after))
    higher = [z for z in common if after[z] > before[z]]
    measured = [
        f"P_ij: mean {fmt(p0.mean(), 4)} → {fmt(p1.mean(), 4)} ({rel(p1.mean(), p0.mean()):+.1%}), 99th percentile "
        f"{fmt(np.quantile(p0, 0.99), 4)} → {fmt(np.quantile(p1, 0.99), 4)}, largest {fmt(p0.max(), 4)} → "
        f"{fmt(p1.max(), 4)} ({p0.size} contacts at t = 0; {p1.size} pooled from the {m.after_label}).",
        "Mean P_i per z (before → after): "
        + "; ".join(f"z={z}: {fmt(before[z], 3)} → {fmt(after[z], 3)}" for z in common)
        + ".",
        f"Higher after for {len(higher)} of {len(common)} contact numbers.",
    ]
    diffs = []
    if len(higher) < len(common) or p1.max() <= p0.max():
        diffs.append(
            "Fig. 10: the final state's P_ij tail and mean P_i per z are not uniformly higher than before; the "
            "paper's higher pressures come with the pressure increase of its fluidized N = 500 system, which this "
            "run does not show (Fig. 7)."
        )
    return Description(measured, diffs)
