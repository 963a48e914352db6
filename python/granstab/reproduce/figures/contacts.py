"""Fig. 9: the mean contact number along the Newtonian run, the contacts at
the Coulomb threshold, and P(z_i) before and late in the run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import contact_number_distribution
from ...dynamics import Trajectory
from ..presets import FILES, Preset
from .common import (
    Description,
    fmt,
    late_label,
    new_figure,
    plateau_phases,
    read_kicked_state,
    read_trajectory,
    rel,
    running_mean,
    save_figure,
    vlines,
)

PAPER = (
    "(a) The mean contact number z drops sharply at the second instability (inset: contacts at the "
    "Coulomb threshold); (b) P(z) before and after the drop: particles with few contacts appear."
)
FEW = 2  # "few contacts": z_i at most this
SHARP_DROP = -0.05  # a relative change of z below this counts as a sharp drop


@dataclass(frozen=True)
class ContactNumbers:
    z0: float
    z_plateau: float
    z_end: float
    z_min: float
    sliding_linear: int
    sliding_max: int
    few0: float
    few1: float


@dataclass(frozen=True)
class Contacts:
    numbers: ContactNumbers
    n: int
    trajectory: Trajectory
    omega_r: float
    t_end: float
    t_second: float
    z: np.ndarray  # contact numbers 0..max
    before: np.ndarray  # P(z) at t = 0
    after: np.ndarray  # P(z) late in the run
    after_label: str


def _distributions(init, zl) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z, P(z) of the initial packing, P(z) of the contact numbers zl) on one z axis."""
    z0, f0 = contact_number_distribution(init)
    z1, f1 = contact_number_distribution(zl)
    zz = np.arange(max(z0.max(), z1.max()) + 1)
    F0, F1 = np.zeros(zz.size), np.zeros(zz.size)
    F0[z0] = f0
    F1[z1] = f1
    return zz, F0, F1


def measure(out, preset: Preset) -> Contacts:
    ks = read_kicked_state(out)
    tr = read_trajectory(out, FILES["newton"])
    ph = plateau_phases(tr)
    t, init, late = tr.t, ks.initial, ks.late
    zl = late["z"].ravel() if late else ks.final.contact_numbers()
    zz, F0, F1 = _distributions(init, zl)
    zi0 = init.contact_numbers()
    if np.isfinite(ph.t_plateau) and np.isfinite(ph.t_second):
        plat = (t >= ph.t_plateau) & (t < ph.t_second)
    else:
        plat = t >= ph.t_end
    lin = t <= ph.t_end
    tail = slice(int(0.8 * t.size), t.size)
    numbers = ContactNumbers(
        z0=float(tr.z_mean[0]),
        z_plateau=float(np.nanmean(tr.z_mean[plat])) if plat.any() else np.nan,
        z_end=float(np.nanmean(tr.z_mean[tail])),
        z_min=float(np.nanmin(tr.z_mean)),
        sliding_linear=int(np.max(tr.sliding[lin])),
        sliding_max=int(np.max(tr.sliding)),
        few0=float(np.mean(zi0 <= FEW)),
        few1=float(np.mean(zl <= FEW)),
    )
    omega_r = float(np.sqrt(ks.lam).real)
    return Contacts(
        numbers, init.n, tr, omega_r, ph.t_end, ph.t_second, zz, F0, F1, late_label(late, f"t = {t[-1]:.0f} (end)")
    )


def draw(m: Contacts, out) -> str:
    tr = m.trajectory
    t, pos = tr.t, tr.t > 0
    fig, ax = new_figure(1, 2, size=(11.0, 4.8))
    a0 = ax[0, 0]
    a0.semilogx(t[pos], tr.z_mean[pos], "-", lw=0.5, color="C0", alpha=0.5, label="z(t)")
    smooth = running_mean(t, tr.z_mean, 40 * np.pi / m.omega_r)[pos]
    a0.semilogx(t[pos], smooth, "-", lw=1.4, color="k", label="running mean over 20 periods")
    a0.legend(fontsize=7, loc="upper right")
    a0.set_xlabel("t")
    a0.set_ylabel("mean contact number z")
    a0.set_title("(a) z(t); inset: contacts at the Coulomb threshold", fontsize=10)
    vlines(a0, [m.t_end, m.t_second])
    ins = a0.inset_axes([0.1, 0.1, 0.4, 0.35])
    ins.semilogx(t[pos], tr.sliding[pos], "-", lw=0.6, color="C3")
    ins.tick_params(labelsize=6)
    ins.set_title("sliding contacts", fontsize=7)
    a1 = ax[0, 1]
    a1.bar(m.z - 0.2, m.before, width=0.4, color="C0", label="t = 0")
    a1.bar(m.z + 0.2, m.after, width=0.4, color="C3", label=m.after_label)
    a1.set_xlabel("contacts per disk z_i")
    a1.set_ylabel("P(z_i)")
    a1.set_title("(b) distribution of contact numbers, before and after", fontsize=10)
    a1.legend(fontsize=8)
    return save_figure(fig, out, 9)


def describe(m: Contacts, preset: Preset) -> Description:
    n = m.numbers
    change = rel(n.z_end, n.z0)
    measured = [
        f"z = {fmt(n.z0, 4)} at t = 0, {fmt(n.z_plateau, 4)} on average over the plateau, "
        f"{fmt(n.z_end, 4)} on average over the last 20 % ({change:+.1%}; single records range "
        f"down to {fmt(n.z_min, 4)}: one contact changes z by {2 / m.n:.3f}).",
        f"Contacts at the Coulomb threshold: at most {n.sliding_linear} during the exponential growth, "
        f"at most {n.sliding_max} over the run.",
        f"Disks with z_i ≤ 2: {n.few0:.1%} before, {n.few1:.1%} after ({m.after_label}); "
        "P(z_i) before: "
        + ", ".join(f"{int(z)}: {f:.2f}" for z, f in zip(m.z, m.before) if f > 0)
        + "; after: "
        + ", ".join(f"{int(z)}: {f:.2f}" for z, f in zip(m.z, m.after) if f > 0)
        + ".",
    ]
    diffs = []
    if np.isfinite(m.t_second) and change > SHARP_DROP:
        diffs.append(
            f"Fig. 9: z drops by {-change:.1%} after the second instability, not sharply; P(z_i) "
            "gains only a few disks with z_i <= 2. The small packing rearranges (σ_xy drops, Fig. 7) without "
            "fluidizing, which is also why P does not rise."
        )
    return Description(measured, diffs)
