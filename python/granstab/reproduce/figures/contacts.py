"""Fig. 9: the mean contact number along the Newtonian run, the contacts at
the Coulomb threshold, and P(z_i) before and late in the run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import contact_number_distribution
from ...dynamics import Trajectory
from ..claims import compare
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
    t_second: float  # onset of the second instability (nan: none)
    z_change: float  # z over the last 20 % against the plateau's (nan: no second instability)
    z_change_run: float  # z over the last 20 % against t = 0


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
    z0, z_end = float(tr.z_mean[0]), float(np.nanmean(tr.z_mean[tail]))
    z_plateau = float(np.nanmean(tr.z_mean[plat])) if plat.any() else np.nan
    numbers = ContactNumbers(
        z0=z0,
        z_plateau=z_plateau,
        z_end=z_end,
        z_min=float(np.nanmin(tr.z_mean)),
        sliding_linear=int(np.max(tr.sliding[lin])),
        sliding_max=int(np.max(tr.sliding)),
        few0=float(np.mean(zi0 <= FEW)),
        few1=float(np.mean(zl <= FEW)),
        t_second=float(ph.t_second),
        z_change=rel(z_end, z_plateau) if np.isfinite(ph.t_second) else float("nan"),
        z_change_run=rel(z_end, z0),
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


def _z_claims(m: Contacts) -> list:
    n = m.numbers
    return [
        compare(
            "z_change",
            "<",
            "sharp_drop",
            "z drops sharply at the second instability (t = {t_second:.0f}): {z_plateau:.4f} on the plateau → "
            "{z_end:.4f} over the last 20 % ({z_change:+.1%}, below {sharp_drop:+.0%}), as in the paper.",
            "z does not drop sharply at the second instability (t = {t_second:.0f}): {z_plateau:.4f} on the "
            "plateau → {z_end:.4f} over the last 20 % ({z_change:+.1%}; the paper's sharp drop: below "
            "{sharp_drop:+.0%}).",
            when_missing="No second instability in this run: z goes from {z0:.4f} at t = 0 to {z_end:.4f} over the "
            "last 20 % ({z_change_run:+.1%}).",
            z_change=n.z_change,
            sharp_drop=SHARP_DROP,
            t_second=n.t_second,
            z_plateau=n.z_plateau,
            z_end=n.z_end,
            z0=n.z0,
            z_change_run=n.z_change_run,
        ),
        compare(
            "sliding_linear",
            "<=",
            "zero",
            "No contact is at the Coulomb threshold during the exponential growth; at most {sliding_max:.0f} at "
            "once over the run.",
            "Contacts at the Coulomb threshold: at most {sliding_linear:.0f} at once during the exponential growth, "
            "{sliding_max:.0f} over the run.",
            sliding_linear=n.sliding_linear,
            sliding_max=n.sliding_max,
            zero=0.0,
        ),
        compare(
            "few1",
            ">",
            "few0",
            f"Disks with z_i ≤ {FEW}: {{few0:.1%}} before, {{few1:.1%}} after ({m.after_label}): disks with few "
            "contacts appear, as in the paper.",
            f"Disks with z_i ≤ {FEW}: {{few0:.1%}} before, {{few1:.1%}} after ({m.after_label}): no more disks with "
            "few contacts than before (the paper: they appear).",
            few0=n.few0,
            few1=n.few1,
        ),
    ]


def describe(m: Contacts, preset: Preset) -> Description:
    n = m.numbers
    measured = [
        f"z = {fmt(n.z0, 4)} at t = 0, {fmt(n.z_plateau, 4)} on average over the plateau, "
        f"{fmt(n.z_end, 4)} on average over the last 20 % (single records range down to {fmt(n.z_min, 4)}; one "
        f"contact changes z by {2 / m.n:.3f}).",
        *_z_claims(m),
        "P(z_i) before: "
        + ", ".join(f"{int(z)}: {f:.2f}" for z, f in zip(m.z, m.before) if f > 0)
        + "; after: "
        + ", ".join(f"{int(z)}: {f:.2f}" for z, f in zip(m.z, m.after) if f > 0)
        + ".",
    ]
    return Description(measured, [])
