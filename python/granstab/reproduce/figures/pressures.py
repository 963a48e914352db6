"""Fig. 10: the distribution of the contact virials P_ij and the mean
particle pressure per contact number, at the kick and late in the run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import contact_pressures, pdf, pressure_by_z
from ..claims import compare
from ..presets import FILES, Preset
from .common import (
    SHARP_RISE,
    Description,
    fmt,
    late_label,
    new_figure,
    read_kicked_state,
    read_trajectory,
    rel,
    save_figure,
)

PAPER = (
    "(a) The distribution of P_ij = r_ij·F_ij at t = 0 and after the secondary instability: the final "
    "state has a longer tail; (b) the mean P_i of the particles with z contacts is higher for all z "
    "after the nonlinear dynamics."
)
TAIL_RISE = 0.1  # "a longer tail": the 99th percentile of P_ij higher by more than this fraction
HIGHER = 0.01  # the mean P_i of a contact number "higher after": by more than this fraction


@dataclass(frozen=True)
class PressureNumbers:
    mean0: float
    mean1: float
    q99_0: float
    q99_1: float
    max0: float
    max1: float
    higher: int  # contact numbers z (seen before and after) whose mean P_i is more than HIGHER higher after
    common: int  # contact numbers seen before and after
    P0: float  # the pressure of the Newtonian run at t = 0 ...
    P_end: float  # ... and over its last 20 %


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
    before, after = dict(zip(z0.tolist(), m0)), dict(zip(z1.tolist(), m1))
    common = sorted(set(before) & set(after))
    pressure = read_trajectory(out, FILES["newton"]).pressure
    numbers = PressureNumbers(
        mean0=float(p0.mean()),
        mean1=float(p1.mean()),
        q99_0=float(np.quantile(p0, 0.99)),
        q99_1=float(np.quantile(p1, 0.99)),
        max0=float(p0.max()),
        max1=float(p1.max()),
        higher=sum(after[z] > (1 + HIGHER) * before[z] for z in common),
        common=len(common),
        P0=float(pressure[0]),
        P_end=float(np.nanmean(pressure[int(0.8 * pressure.size) :])),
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
    n = m.numbers
    before, after = dict(zip(m.z0.tolist(), m.m0)), dict(zip(m.z1.tolist(), m.m1))
    common = sorted(set(before) & set(after))
    measured = [
        f"P_ij: mean {fmt(n.mean0, 4)} → {fmt(n.mean1, 4)} ({rel(n.mean1, n.mean0):+.1%}), largest {fmt(n.max0, 4)} → "
        f"{fmt(n.max1, 4)} ({m.p0.size} contacts at t = 0; {m.p1.size} pooled from the {m.after_label}).",
        compare(
            "tail_rise",
            ">",
            "tail_rise_min",
            "Its 99th percentile rises by {tail_rise:+.1%}, {q99_0:.4g} → {q99_1:.4g}, more than "
            "{tail_rise_min:.0%}: a longer tail, as in the paper.",
            "Its 99th percentile changes by {tail_rise:+.1%}, {q99_0:.4g} → {q99_1:.4g}, not more than "
            "{tail_rise_min:+.0%}: no longer tail (the paper: longer).",
            tail_rise=rel(n.q99_1, n.q99_0),
            tail_rise_min=TAIL_RISE,
            q99_0=n.q99_0,
            q99_1=n.q99_1,
        ),
        "Mean P_i per z (before → after): "
        + "; ".join(f"z={z}: {fmt(before[z], 3)} → {fmt(after[z], 3)}" for z in common)
        + ".",
        compare(
            "higher",
            ">=",
            "common",
            f"Higher after by more than {HIGHER:.0%} for all {{common:.0f}} contact numbers, as in the paper.",
            f"Higher after by more than {HIGHER:.0%} for {{higher:.0f}} of {{common:.0f}} contact numbers (the "
            "paper: for all).",
            higher=n.higher,
            common=n.common,
        ),
        compare(
            "P_rise",
            ">",
            "sharp_rise",
            "The pressure of the Newtonian run rises by {P_rise:+.1%} ({P0:.4g} at t = 0 → {P_end:.4g} over the "
            "last 20 %), more than {sharp_rise:.0%}, as with the paper's higher pressures.",
            "The pressure of the Newtonian run changes by {P_rise:+.1%} ({P0:.4g} at t = 0 → {P_end:.4g} over the "
            "last 20 %), not more than {sharp_rise:.0%} (the paper's higher pressures come with a sharp rise of P).",
            P_rise=rel(n.P_end, n.P0),
            sharp_rise=SHARP_RISE,
            P0=n.P0,
            P_end=n.P_end,
        ),
    ]
    return Description(measured, [])
