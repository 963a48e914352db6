"""Fig. 7: the long-time fate of each kicked state under Newtonian
dynamics: M(t), P(t), sigma_xy(t), the end of the growth and the second
instability."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from ...analysis import GrowthFit, Phases
from ...dynamics import Trajectory
from ...spectrum import growth_rate
from ...storage import open_file
from ..claims import compare
from ..presets import FILES, Preset, newton_file
from ..runs import growth_fit
from .common import (
    SHARP_RISE,
    SMOOTHING_PERIODS,
    STRESS_DROP,
    Description,
    fmt,
    fmt_pm,
    new_figure,
    plateau_phases,
    read_kicked_state,
    read_trajectory,
    rel,
    running_mean,
    save_figure,
    stress_drop_time,
    vlines,
)

PAPER = (
    "Long-time fate of the instability under Newtonian dynamics (N = 500, μ = 10; one line per "
    "initial configuration): exponential growth of M, interrupted at M ~ 10⁻⁷ at a time ∝ 1/ω_i, a "
    "plateau, then a second instability with a fast growth of M, a sharp increase of P and a "
    "dramatic drop of σ_xy; inset: P − P(0) ~ ±exp(ω_i t)."
)
TAIL = 0.8  # "the end of the run": its last 20 %


@dataclass(frozen=True)
class KickRow:
    """One kicked state's run, as the table of Fig. 7 shows it."""

    step: int
    omega_i: float
    ratio: float
    efolds: float
    t_end: float
    M_end: float
    t_plateau: float
    M_plateau: float
    t_second: float
    t_rise: float
    P0: float
    P_end: float
    sxy0: float
    sxy_end: float
    z0: float
    z_end: float
    M_final: float
    t_run: float
    t_drop: float  # smoothed sigma_xy first STRESS_DROP below its value at t = 0 (nan: never)
    kinetic_end: float  # kinetic energy per area over the last 20 % (bounds the kinetic part of P)


@dataclass(frozen=True)
class KickRun:
    trajectory: Trajectory
    phases: Phases | None  # plateau_phases (None: no growth to fit)
    lam: complex
    row: KickRow


@dataclass(frozen=True)
class LongTime:
    runs: tuple  # KickRun, the primary first
    why: str  # how the states were chosen
    n: int
    mu: float
    lam: complex  # the primary pair
    pressure_fit: GrowthFit | None  # fit_growth of |P - P(0)| of the primary run (None: no fit)


def _row(tr, ph, lam: complex, step: int, efolds: float, area: float) -> KickRow:
    om = np.sqrt(lam)
    tail = slice(int(TAIL * tr.t.size), tr.t.size)
    nan = float("nan")
    return KickRow(
        step=step,
        omega_i=float(om.imag),
        ratio=float(om.imag / om.real),
        efolds=efolds,
        t_end=ph.t_end if ph else nan,
        M_end=ph.M_end if ph else nan,
        t_plateau=ph.t_plateau if ph else nan,
        M_plateau=ph.M_plateau if ph else nan,
        t_second=ph.t_second if ph else nan,
        t_rise=ph.t_rise if ph else nan,
        P0=float(tr.pressure[0]),
        P_end=float(np.nanmean(tr.pressure[tail])),
        sxy0=float(tr.shear_stress[0]),
        sxy_end=float(np.nanmean(tr.shear_stress[tail])),
        z0=float(tr.z_mean[0]),
        z_end=float(np.nanmean(tr.z_mean[tail])),
        M_final=float(np.median(tr.msd[tail])),
        t_run=float(tr.t[-1]),
        t_drop=stress_drop_time(tr, float(om.real)),
        kinetic_end=float(np.nanmean(tr.kinetic[tail]) / area),
    )


def measure(out, preset: Preset) -> LongTime:
    ks = read_kicked_state(out)
    with open_file(os.path.join(out, FILES["dynamics"])) as f:
        k_steps, k_lams, k_efolds = f["kicks_step"][()], f["kicks_lam"][()], f["kicks_efolds"][()]
    runs = []
    for k in range(int(ks.attrs["n_kicks"])):
        tr = read_trajectory(out, newton_file(k))
        try:
            ph = plateau_phases(tr)
        except ValueError:
            ph = None
        lam = complex(k_lams[k])
        row = _row(tr, ph, lam, int(k_steps[k]), float(k_efolds[k]), ks.initial.cell.box_side**2)
        runs.append(KickRun(tr, ph, lam, row))
    tr = runs[0].trajectory
    try:
        fp = growth_fit(tr.t, np.abs(tr.pressure - tr.pressure[0]), power=1)
    except ValueError:
        fp = None
    return LongTime(tuple(runs), ks.attrs["why"], ks.initial.n, ks.initial.model.mu, ks.lam, fp)


def _draw_run(ax, k: int, run: KickRun) -> None:
    trk, phk, om = run.trajectory, run.phases, np.sqrt(run.lam)
    col = f"C{k}"
    pos = trk.t > 0
    lab = f"step {run.row.step}: ω_i = {om.imag:.3g}" + (" (primary)" if k == 0 else "")
    ax[0, 0].loglog(trk.t[pos], trk.msd[pos], "-", lw=0.6, color=col, label=lab)
    width = 2 * SMOOTHING_PERIODS * np.pi / om.real
    for r, y in enumerate([trk.pressure, trk.shear_stress], start=1):
        ax[r, 0].semilogx(trk.t[pos], y[pos], "-", lw=0.4, color=col, alpha=0.35)
        ax[r, 0].semilogx(trk.t[pos], running_mean(trk.t, y, width)[pos], "-", lw=1.4, color=col, label=lab)
    if phk is not None:
        for r in range(3):
            vlines(ax[r, 0], [phk.t_end, phk.t_second])
            for line in ax[r, 0].lines[-2:]:
                line.set_color(col)


def _draw_pressure_inset(ax, m: LongTime) -> None:
    """Inset of the pressure panel: P - P(0) of the primary run in its linear regime, with +- exp(omega_i t)."""
    tr, ph, fp = m.runs[0].trajectory, m.runs[0].phases, m.pressure_fit
    t = tr.t
    ins = ax.inset_axes([0.06, 0.5, 0.42, 0.42])
    lin = t <= (ph.t_end if ph else t[-1])
    ins.plot(t[lin], tr.pressure[lin] - tr.pressure[0], "-", lw=0.5, color="C0")
    if fp is not None:
        env = np.exp(fp.intercept + growth_rate(m.lam) * t[lin])
        ins.plot(t[lin], env, "--", color="k", lw=0.8)
        ins.plot(t[lin], -env, "--", color="k", lw=0.8)
    ins.set_title("primary: P − P(0), linear regime; ± exp(ω_i t)", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.yaxis.get_offset_text().set_fontsize(6)
    ins.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))


def draw(m: LongTime, out) -> str:
    fig, ax = new_figure(3, 1, size=(8.0, 10.0), sharex=True)
    for k, run in enumerate(m.runs):
        _draw_run(ax, k, run)
    ax[0, 0].set_ylabel("M(t)")
    ax[0, 0].set_title(
        f"(a) mean square displacement; {m.n} disks, μ = {m.mu:g}; dashed: end of the "
        "growth, onset of the second instability",
        fontsize=9,
    )
    for h in ax[0, 0].legend(fontsize=7, loc="upper left").get_lines():
        h.set_linewidth(2.0)
    ax[1, 0].set_ylabel("P")
    ax[1, 0].set_title("(b) pressure (contact part); thick: running mean over 20 periods", fontsize=9)
    ax[2, 0].set_ylabel(r"$\sigma_{xy}$")
    ax[2, 0].set_xlabel("t")
    ax[2, 0].set_title(r"(c) shear stress $\sigma_{xy}$; thick: running mean over 20 periods", fontsize=9)
    ax[2, 0].legend(fontsize=7, loc="lower left")
    for r in range(1, 3):
        ax[r, 0].ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    _draw_pressure_inset(ax[1, 0], m)
    return save_figure(fig, out, 7)


def numbers(m: LongTime) -> dict:
    """The primary run's row, the growth rate of |P - P(0)|, the counts the
    claims compare, and every row (as `lines`)."""
    rows = [r.row for r in m.runs]
    fit_p = m.pressure_fit.omega_i if m.pressure_fit else float("nan")
    rearranged = [r for r in rows if np.isfinite(r.t_drop)]
    return dict(
        dataclasses.asdict(rows[0]),
        fit_P=fit_p,
        states=len(rows),
        second_states=sum(np.isfinite(r.t_second) for r in rows),
        drop_states=len(rearranged),
        second_drop_states=sum(np.isfinite(r.t_second) for r in rearranged),
        sharp_rise_states=sum(r.P_end > (1 + SHARP_RISE) * r.P0 for r in rearranged),
        largest_P_rise=max((rel(r.P_end, r.P0) for r in rearranged), default=float("nan")),
        lines=[dataclasses.asdict(r) for r in rows],
    )


def _fate(r: KickRow) -> str:
    """The table's column on what follows the growth: the second instability, or a rearrangement without a plateau."""
    drop = f"σ_xy −{STRESS_DROP:.0%} at t = {r.t_drop:.0f}" if np.isfinite(r.t_drop) else "σ_xy never falls 10 %"
    if np.isfinite(r.t_second):
        return f"after a plateau: onset {r.t_second:.0f} (M × 10 at {r.t_rise:.0f}); {drop}"
    if np.isfinite(r.t_drop):
        return f"no plateau before it (M grows on to {fmt(r.M_final, 2)}); {drop}"
    return f"none by t = {r.t_run:.0f}"


def _table_line(r: KickRow) -> str:
    return (
        f"| step {r.step} | {r.omega_i:.4e} | {r.ratio:.3f} | {r.efolds:.1f} | "
        f"{r.t_end:.0f}, {r.M_end:.2e} | {fmt(r.M_plateau, 3)} | {_fate(r)} | "
        f"{fmt(r.sxy0, 3)} → {fmt(r.sxy_end, 3)} ({rel(r.sxy_end, r.sxy0):+.0%}) | "
        f"{fmt(r.P0, 4)} → {fmt(r.P_end, 4)} ({rel(r.P_end, r.P0):+.1%}) | "
        f"{r.z0:.3f} → {r.z_end:.3f} |"
    )


def _claims(nums: dict) -> list:
    """The states' fates against the paper's sequence: growth, plateau, second instability with a drop of sigma_xy and a sharp rise of P."""
    drop = f"σ_xy falls by {STRESS_DROP:.0%}"
    claims = [
        compare(
            "second_states",
            ">",
            "zero",
            "{second_states:.0f} of the {states:.0f} states show a second instability after a plateau; the primary "
            "state (first line, used in Figs. 5, 6, 8-11) is the first of them in rank.",
            "No state shows a second instability after a plateau; the primary state (first line, used in Figs. 5, "
            "6, 8-11) is the first in rank.",
            second_states=nums["second_states"],
            states=nums["states"],
            zero=0.0,
        ),
    ]
    if not nums["drop_states"]:
        claims.append(
            compare(
                "drop_states",
                "<=",
                "zero",
                f"No state rearranges within its run: in none of the {{states:.0f}} states does σ_xy fall by {STRESS_DROP:.0%}.",
                f"{{drop_states:.0f}} of the {{states:.0f}} states rearrange ({drop}).",
                drop_states=nums["drop_states"],
                states=nums["states"],
                zero=0.0,
            )
        )
        return claims
    claims += [
        compare(
            "second_drop_states",
            ">=",
            "drop_states",
            f"Every state whose {drop} ({{drop_states:.0f}} of {{states:.0f}}) shows the second instability "
            "after a plateau, as in the paper.",
            f"{{drop_states:.0f}} of {{states:.0f}} states rearrange ({drop}), {{second_drop_states:.0f}} of them "
            "after a plateau; the others' growth runs on into the rearrangement without one (the table's "
            "column after the growth).",
            second_drop_states=nums["second_drop_states"],
            drop_states=nums["drop_states"],
            states=nums["states"],
        ),
        compare(
            "sharp_rise_states",
            ">=",
            "drop_states",
            f"P rises by more than {SHARP_RISE:.0%} in every state that rearranges (largest rise "
            "{largest_P_rise:+.1%}), as the paper's sharp increase.",
            f"P rises by more than {SHARP_RISE:.0%} in {{sharp_rise_states:.0f}} of the {{drop_states:.0f}} "
            "states that rearrange (largest rise {largest_P_rise:+.1%}): no sharp increase of P as in the "
            "paper.",
            sharp_rise_states=nums["sharp_rise_states"],
            drop_states=nums["drop_states"],
            largest_P_rise=nums["largest_P_rise"],
        ),
    ]
    return claims


def describe(m: LongTime, preset: Preset) -> Description:
    rows = [r.row for r in m.runs]
    nums = numbers(m)
    fp, omega = m.pressure_fit, np.sqrt(m.lam)
    lines: list = [
        f"{len(rows)} kicked states of the main run ({m.why}).",
        *_claims(nums),
        "",
        "| state | ω_i | ω_i/ω_r | e-folds (linear horizon) | end of growth t, M | plateau M | after the growth "
        "| σ_xy: t = 0 → last 20 % | P: t = 0 → last 20 % | z: t = 0 → last 20 % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_table_line(r) for r in rows]
    lines.append("")
    lines.append(
        f"Primary state: growth of |P − P(0)| in the linear regime at ω_i = {fmt_pm(fp.omega_i, fp.omega_i_err, 5)} "
        f"(power 1; Im √λ = {fmt(omega.imag, 5)}, {rel(fp.omega_i, omega.imag):+.2%}); ω_i t_end = "
        f"{rows[0].t_end * omega.imag:.1f}."
        if fp
        else "Growth of |P − P(0)|: no fit."
    )
    r0 = rows[0]
    lines.append(
        f"P is the contact (virial) pressure; the kinetic energy per area over the last 20 % of the primary run, "
        f"an upper bound of the kinetic part, is {fmt(r0.kinetic_end, 3)} ({r0.kinetic_end / r0.P0:.1%} of P(0))."
    )
    return Description(lines, [])
