"""Fig. 11: M(t) after the same kick under several dampings, with the
paper's convention (translations damped only, -m eta v), against the root
of the quadratic pencil s^2 M + s eta M_t + K; granstab's damping of every
DOF (each mode then obeys s^2 + eta s + lambda = 0) beside it at the
paper's eta0."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...dynamics import Trajectory
from ...growth import damped_growth, pencil_growth
from ...spectrum import growth_rate
from ..claims import compare
from ..presets import Preset, damping_file
from ..runs import growth_fit
from .common import (
    SMOOTHING_PERIODS,
    STRESS_DROP,
    Description,
    fmt,
    fmt_pm,
    new_figure,
    read_kicked_state,
    read_trajectory,
    rel,
    running_mean,
    save_figure,
    stress_drop_time,
)

PAPER = (
    "Damping tames but does not kill the instability: for η₀ ≳ ω_i the exponential growth is "
    "suppressed, for η₀ < ω_i M(t) and P(t) behave as without damping (pair ω = 0.39006 ± 2.28e-5 i)."
)
CLEAR_RATE = 0.05  # rates below this fraction of omega_i are "about 0" (no relative error)


@dataclass(frozen=True)
class DampedRun:
    eta: float
    rotations: bool  # rotations damped too (granstab's option), else translations only (the paper's)
    eta_over_eta_c: float
    predicted: float  # Re s of the pencil root (or of s^2 + eta s + lambda = 0 with rotations)
    measured: float  # fitted to M(t) (nan: the fit finds no exponential)
    error: float
    trajectory: Trajectory
    t_drop: float  # sigma_xy first falls by STRESS_DROP (nan: never within the run)


@dataclass(frozen=True)
class Damping:
    runs: tuple  # DampedRun
    lam: complex
    eta_c: float  # the pencil's threshold, translations damped only
    eta_c_all: float  # Im lambda / sqrt(Re lambda), every DOF damped
    eta_paper: float
    curve: np.ndarray  # (eta, pencil rate) for panel (b)


def measure(out, preset: Preset) -> Damping:
    ks = read_kicked_state(out)
    eta_c = float(ks.attrs["eta_c"])
    d = ks.initial.dynamical_matrix()
    runs = []
    for k in range(int(ks.attrs["n_damped"])):
        tr = read_trajectory(out, damping_file(k))
        eta = float(tr.meta["eta_value"])
        rotations = bool(eta > 0 and tr.meta["eta_rot"] > 0)
        f = growth_fit(tr.t, tr.msd)
        meas, err = (f.omega_i, f.omega_i_err) if f.supported else (float("nan"), float("nan"))
        pred = damped_growth(ks.lam, eta)[0] if rotations else pencil_growth(d, ks.lam, eta).real
        t_drop = stress_drop_time(tr, float(np.sqrt(ks.lam).real))
        runs.append(DampedRun(eta, rotations, eta / eta_c, pred, meas, err, tr, t_drop))
    etas = np.linspace(0, 1.15 * max(r.eta for r in runs), 16)
    curve = np.array([[e, pencil_growth(d, ks.lam, e).real] for e in etas])
    return Damping(tuple(runs), ks.lam, eta_c, float(ks.attrs["eta_c_all"]), preset.eta_paper, curve)


def _is_paper_eta(m: Damping, eta: float) -> bool:
    return abs(eta - m.eta_paper) < 1e-12


def _label(m: Damping, r: DampedRun) -> str:
    how = "every DOF" if r.rotations else "translations"
    return f"η = {r.eta:.3g} ({r.eta_over_eta_c:.2f} η_c), {how}" + (" paper's η₀" if _is_paper_eta(m, r.eta) else "")


def _draw_runs(a0, a2, m: Damping) -> None:
    """M(t) of every run (a), and P(t) smoothed over SMOOTHING_PERIODS periods (b)."""
    width = 2 * SMOOTHING_PERIODS * np.pi / np.sqrt(m.lam).real
    for k, r in enumerate(m.runs):
        ls = "--" if r.rotations else "-"
        tr = r.trajectory
        pos = tr.t > 0
        a0.loglog(tr.t[pos], np.maximum(tr.msd[pos], 1e-300), ls, lw=0.6, color=f"C{k}", label=_label(m, r))
        ok = pos & np.isfinite(tr.pressure)
        a2.semilogx(tr.t[ok], running_mean(tr.t[ok], tr.pressure[ok], width), ls, lw=1.2, color=f"C{k}")
    a0.set_xlabel("t")
    a0.set_ylabel("M(t)")
    a0.set_title("(a) M(t) after the same kick, damping −mη v (dashed: and −Iη ω)", fontsize=10)
    for h in a0.legend(fontsize=7, loc="upper left").get_lines():
        h.set_linewidth(2.0)
    allm = np.concatenate([r.trajectory.msd for r in m.runs])
    allm = allm[allm > 0]
    a0.set_ylim(np.quantile(allm, 0.01) * 0.1, allm.max() * 10)
    a2.set_xlabel("t")
    a2.set_ylabel("P")
    a2.set_title(f"(b) pressure, running mean over {SMOOTHING_PERIODS} periods", fontsize=10)
    a2.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))


def _draw_rates(a1, m: Damping) -> None:
    omega_i = growth_rate(m.lam)
    etas = np.linspace(0, m.curve[-1, 0], 300)
    a1.plot(m.curve[:, 0], m.curve[:, 1], "-", color="k", lw=1.2, label="pencil s²M + sηM_t + K (translations)")
    a1.plot(etas, [damped_growth(m.lam, e)[0] for e in etas], ":", color="0.4", label="s² + ηs + λ = 0 (every DOF)")
    for rotations, marker in ((False, "o"), (True, "s")):
        rs = [r for r in m.runs if r.rotations == rotations]
        if rs:
            eta, meas, err = (np.array([getattr(r, f) for r in rs]) for f in ("eta", "measured", "error"))
            what = "every DOF" if rotations else "translations"
            a1.errorbar(eta, meas, yerr=err, fmt=marker, color="C3", ms=5, capsize=3, label=f"measured, {what} damped")
    a1.axhline(0, color="0.7", lw=0.6)
    a1.axvline(m.eta_c, color="C2", ls="--", lw=0.9, label=f"η_c (pencil) = {m.eta_c:.3g}")
    a1.axvline(m.eta_c_all, color="C4", ls=":", lw=0.9, label=f"Im λ/√Re λ = {m.eta_c_all:.3g}")
    a1.axvline(omega_i, color="C1", ls="-.", lw=0.9, label=f"η = ω_i = {omega_i:.3g}")
    a1.set_xlabel("damping rate η")
    a1.set_ylabel("growth rate")
    a1.set_title("(c) growth rate against damping", fontsize=10)
    a1.legend(fontsize=7)


def draw(m: Damping, out) -> str:
    fig, ax = new_figure(1, 3, size=(16.5, 4.8))
    _draw_runs(ax[0, 0], ax[0, 1], m)
    _draw_rates(ax[0, 2], m)
    return save_figure(fig, out, 11)


def _relative_error(m: Damping, r: DampedRun) -> float:
    """measured / predicted - 1 where the predicted rate is clear of 0, else nan."""
    return rel(r.measured, r.predicted) if abs(r.predicted) > CLEAR_RATE * growth_rate(m.lam) else float("nan")


def numbers(m: Damping) -> dict:
    errors = [abs(e) for e in (_relative_error(m, r) for r in m.runs) if np.isfinite(e)]
    rows = [
        [float(x) for x in (r.eta, r.rotations, r.eta_over_eta_c, r.predicted, r.measured, r.error, r.t_drop)]
        for r in m.runs
    ]
    omega_i = growth_rate(m.lam)
    undamped = [r for r in m.runs if r.eta == 0]
    fate0 = bool(undamped and np.isfinite(undamped[0].t_drop))
    growing = [r for r in m.runs if r.eta > 0 and r.predicted > CLEAR_RATE * omega_i]
    return dict(
        undamped_rearranges=int(fate0),
        t_drop_undamped=undamped[0].t_drop if undamped else float("nan"),
        growing_runs=len(growing),
        same_fate=sum(bool(np.isfinite(r.t_drop)) == fate0 for r in growing),
        eta_c=m.eta_c,
        eta_c_all=m.eta_c_all,
        eta_c_over_omega_i=m.eta_c / omega_i,
        eta_c_all_over_omega_i=m.eta_c_all / omega_i,
        worst_rel=max([0.0] + errors),
        rows=rows,
    )


def _table(m: Damping) -> list[str]:
    lines = [
        f"| η | damped | η/η_c | predicted Re s | measured | relative error | σ_xy falls {STRESS_DROP:.0%} at t |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in m.runs:
        err = _relative_error(m, r)
        lines.append(
            f"| {fmt(r.eta, 4)} | {'every DOF' if r.rotations else 'translations'} | {r.eta_over_eta_c:.2f} | "
            f"{r.predicted:.5e} | {fmt_pm(r.measured, r.error, 5)} | "
            + (f"{err:+.2%}" if np.isfinite(err) else "(rate ≈ 0 or no exponential)")
            + f" | {fmt(r.t_drop, 4) if np.isfinite(r.t_drop) else 'never'} (run {r.trajectory.t[-1]:.0f}) |"
        )
    return lines


def _fate_claim(nums: dict):
    """Below the threshold the damped runs end as the undamped one (the paper: "all the same features")."""
    cites = dict(same_fate=nums["same_fate"], growing_runs=nums["growing_runs"])
    if nums["undamped_rearranges"]:
        true = (
            "Every damped run that grows ({growing_runs:.0f}) rearranges later on as the undamped one does "
            f"(σ_xy falls by {STRESS_DROP:.0%}; undamped at t = {nums['t_drop_undamped']:.0f}): the same features "
            "below the threshold, as in the paper."
        )
    else:
        true = (
            "No damped run that grows ({growing_runs:.0f}) rearranges within its run, and neither does the "
            f"undamped one (σ_xy never falls by {STRESS_DROP:.0%}): the same course below the threshold."
        )
    return compare(
        "same_fate",
        ">=",
        "growing_runs",
        true,
        "Only {same_fate:.0f} of the {growing_runs:.0f} damped runs that grow end as the undamped one "
        + ("(a rearrangement)." if nums["undamped_rearranges"] else "(no rearrangement)."),
        **cites,
    )


def describe(m: Damping, preset: Preset) -> Description:
    omega_i = growth_rate(m.lam)
    nums = numbers(m)
    lines = [
        f"Same state and kick as Fig. 6 (ω_i = {fmt(omega_i, 5)}). The paper's damping −mη v acts on translations "
        f"only: the linear modes are the roots of the pencil s²M + sηM_t + K, whose growth stops at "
        f"η_c = {fmt(m.eta_c, 4)} ({nums['eta_c_over_omega_i']:.3f} ω_i), computed by following the pair's root "
        f"from η = 0. Damping rotations as well (granstab's option, −Iη ω) gives s² + ηs + λ = 0 and "
        f"Im λ/√Re λ = {fmt(m.eta_c_all, 4)} ({nums['eta_c_all_over_omega_i']:.3f} ω_i).",
        "",
        *_table(m),
        "",
        compare(
            "worst_rel",
            "<=",
            "limit",
            "Where the predicted rate is clear of 0, the runs follow it to {worst_rel:.2%} (at most {limit:.0%}).",
            "Where the predicted rate is clear of 0, the worst run departs from it by {worst_rel:.2%} "
            "(more than {limit:.0%}).",
            worst_rel=nums["worst_rel"],
            limit=0.02,
        ),
    ]
    lines.append(_fate_claim(nums))
    paper = [r for r in m.runs if _is_paper_eta(m, r.eta) and not r.rotations]
    if paper:
        p = paper[0]
        lines.append(
            f"The paper's η₀ = {m.eta_paper:g} is {p.eta_over_eta_c:.2f} η_c for this pair: predicted rate "
            f"{p.predicted:.3e}, measured {fmt(p.measured, 3)} ({'suppressed' if p.predicted < 0 else 'still growing'})."
        )
    diffs = [
        compare(
            "eta_c_over_omega_i",
            "within",
            "one",
            "Fig. 11: the paper puts the threshold at η₀ ≈ ω_i; with its own damping the pencil puts it at "
            "{eta_c_over_omega_i:.2f} ω_i, within 30 % of that.",
            "Fig. 11: the paper puts the threshold at η₀ ≈ ω_i; with its own damping (translations only) the pencil "
            "puts it at {eta_c_over_omega_i:.2f} ω_i for this pair, and the runs follow the pencil: between ω_i and "
            "η_c the growth is slower but not suppressed.",
            tol=0.3,
            eta_c_over_omega_i=nums["eta_c_over_omega_i"],
            one=1.0,
        )
    ]
    return Description(lines, diffs)
