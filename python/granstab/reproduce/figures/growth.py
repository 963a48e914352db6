"""Fig. 6: the exponential growth of M(t) and A(t) after the kick, fitted
against omega_i = Im sqrt(lambda) of the kicked pair."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from ...analysis import GrowthFit, Phases
from ...dynamics import Trajectory
from ...growth import Oscillation, fitted_oscillation, kicked_oscillation
from ...spectrum import census, growth_rate
from ...storage import open_file
from ..claims import compare
from ..presets import FILES, Preset
from ..runs import growth_fit
from .common import (
    Description,
    fmt,
    fmt_pm,
    new_figure,
    plateau_phases,
    read_kicked_state,
    read_trajectory,
    rel,
    save_figure,
)

PAPER = (
    "M(t) and A(t) after setting the velocities along the pair's direction: both oscillate with "
    "the expected ω_r and grow as sin²(ω_r t + φ) exp(2ω_i t); the growth stops typically at "
    "M ~ 10⁻⁷ when a few contacts break or form."
)
PLATEAU_RANGE = (1e-8, 1e-6)  # the paper's M ~ 1e-7, within a decade
PHASE_AGREES = 0.02  # fitted and predicted phases of the oscillation agree to this (rad)
PAPER_PHASE_GAP = np.pi / 2  # the paper's phi_A - phi_M (0 for M, pi/2 for A)
PHASE_GAP_TOL = 0.1  # rad
CHANGE_NEAR = 2.0  # the first contact change "at" the end of the growth: within this many 1 / omega_i


@dataclass(frozen=True)
class GrowthNumbers:
    omega_i: float
    omega_r: float
    fit_M: float
    fit_M_err: float
    fit_A: float
    fit_A_err: float
    rel_M: float
    rel_A: float
    fit_omega_r: float
    t_end: float
    M_end: float
    pairs_exact: int  # complex pairs of the kicked state, exact K
    pairs_paper: int  # the same under the paper's linearization
    omega_i_paper: float  # omega_i of the paper-linearization pair nearest the kicked one (nan: none)
    miss_exact: float  # |fit_M - omega_i|
    miss_paper: float  # |fit_M - omega_i_paper|
    phase_M: float  # phi of M ~ e^{2 omega_i t} (1 - depth cos(2 omega_r t + 2 phi)) in the fit
    depth_M: float
    phase_M_pred: float  # the same from linear theory for this kick and eigenvector
    phase_M_miss: float  # |phase_M - phase_M_pred| modulo pi
    phase_A: float
    depth_A: float
    phase_A_pred: float
    phase_A_miss: float
    phase_gap: float  # phase_A - phase_M modulo pi, in [0, pi)
    lin_steps: int  # steps of the main AQS run compared (linearization.h5)
    lin_differ: int  # steps at which the paper's linearization has another number of pairs
    lin_pairs_exact: int  # pairs summed over the steps, exact K ...
    lin_pairs_paper: int  # ... and the paper's linearization
    lin_change_median: float  # |omega_i change| of an exact pair to the nearest paper pair, median over all
    lin_change_max: float
    lin_unmatched: int  # exact pairs at steps where the paper's linearization has none
    t_first_change: float  # a contact first forms, breaks or reaches the Coulomb threshold (nan: never)
    change_after_end: float  # (t_first_change - t_end) omega_i


@dataclass(frozen=True)
class Growth:
    numbers: GrowthNumbers
    attrs: dict  # of dynamics.h5
    lam: complex
    trajectory: Trajectory  # the primary Newtonian run
    fit_m: GrowthFit  # of M(t)
    fit_a: GrowthFit  # of A(t)
    phases: Phases  # plateau_phases of M(t)


def _wrapped(a: float) -> float:
    """|a| modulo pi, in [0, pi / 2]."""
    return float(abs((a + np.pi / 2) % np.pi - np.pi / 2))


def _oscillations(ks, fm: GrowthFit, fa: GrowthFit) -> tuple[Oscillation, Oscillation, Oscillation, Oscillation]:
    """(fitted M, predicted M, fitted A, predicted A): the fits' growing parts and linear theory for the kick."""
    n = ks.initial.n
    translations = np.tile([1.0, 1.0, 0.0], n)
    rotations = np.repeat(1.0 / ks.initial.radii, 3) * np.tile([0.0, 0.0, 1.0], n)  # q = r theta
    nan = Oscillation(float("nan"), float("nan"))
    fitted = [fitted_oscillation(f.model) if f.model.oscillating and f.model.power == 2 else nan for f in (fm, fa)]
    pred = [kicked_oscillation(ks.lam, ks.u, ks.kick, g) for g in (translations, rotations)]
    return fitted[0], pred[0], fitted[1], pred[1]


def _linearization_over_run(out) -> dict:
    """The paper's linearization against the exact K at every step of the main run (stages.linearization)."""
    with open_file(os.path.join(out, FILES["linearization"])) as f:
        exact, paper = f["exact"][()], f["paper"][()]
        change = f["exact_pairs"]["change"][()].real
    ok = np.isfinite(change)
    return dict(
        lin_steps=int(exact.size),
        lin_differ=int(np.sum(exact != paper)),
        lin_pairs_exact=int(exact.sum()),
        lin_pairs_paper=int(paper.sum()),
        lin_change_median=float(np.median(change[ok])) if ok.any() else float("nan"),
        lin_change_max=float(np.max(change[ok])) if ok.any() else float("nan"),
        lin_unmatched=int(np.sum(~ok)),
    )


def _first_change(tr, t_end: float, omega_i: float) -> dict:
    """When a contact first forms, breaks or reaches the Coulomb threshold in the Newtonian run."""
    changed = np.flatnonzero((tr.births > 0) | (tr.breaks > 0) | (tr.sliding > 0))
    t = float(tr.t[changed[0]]) if changed.size else float("nan")
    return dict(t_first_change=t, change_after_end=(t - t_end) * omega_i)


def measure(out, preset: Preset) -> Growth:
    ks = read_kicked_state(out)
    omega = np.sqrt(ks.lam)
    tr = read_trajectory(out, FILES["newton"])
    fm, fa = growth_fit(tr.t, tr.msd), growth_fit(tr.t, tr.asd)
    ph = plateau_phases(tr)
    exact = census(ks.initial, method="dense").pairs
    paper = census(ks.initial, method="dense", linearization="paper").pairs
    near = paper[np.argmin(np.abs(paper - ks.lam))] if paper.size else complex("nan")
    omega_i_paper = float(growth_rate(near)) if paper.size else float("nan")
    om, pm, oa, pa = _oscillations(ks, fm, fa)
    numbers = GrowthNumbers(
        omega_i=float(omega.imag),
        omega_r=float(omega.real),
        fit_M=fm.omega_i,
        fit_M_err=fm.omega_i_err,
        fit_A=fa.omega_i,
        fit_A_err=fa.omega_i_err,
        rel_M=rel(fm.omega_i, omega.imag),
        rel_A=rel(fa.omega_i, omega.imag),
        fit_omega_r=fm.omega_r,
        t_end=ph.t_end,
        M_end=ph.M_end,
        pairs_exact=int(exact.size),
        pairs_paper=int(paper.size),
        omega_i_paper=omega_i_paper,
        miss_exact=abs(fm.omega_i - float(omega.imag)),
        miss_paper=abs(fm.omega_i - omega_i_paper),
        phase_M=om.phase,
        depth_M=om.depth,
        phase_M_pred=pm.phase,
        phase_M_miss=_wrapped(om.phase - pm.phase),
        phase_A=oa.phase,
        depth_A=oa.depth,
        phase_A_pred=pa.phase,
        phase_A_miss=_wrapped(oa.phase - pa.phase),
        phase_gap=float((oa.phase - om.phase) % np.pi),
        **_linearization_over_run(out),
        **_first_change(tr, ph.t_end, float(omega.imag)),
    )
    return Growth(numbers, ks.attrs, ks.lam, tr, fm, fa, ph)


def _draw_series(e, g, tr, y, f, name: str, col: int, omega: complex, tmax: float, phase: float) -> None:
    """Column `col`: the early oscillation (e) and the growth on a log scale with its fit (g)."""
    period = np.pi / omega.real
    early = tr.t <= 10 * period
    e.plot(tr.t[early], y[early], "-", color="C0", lw=1)
    e.set_xlabel("t")
    e.set_ylabel(name)
    e.set_title(f"({'ab'[col]}) {name}, early times (oscillation at 2ω_r; period π/ω_r = {period:.2f})", fontsize=9)
    e.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    late = tr.t <= tmax
    g.semilogy(tr.t[late], y[late], "-", color="C0", lw=0.6, label=name)
    tt = np.linspace(0, tmax, 200)
    fit_label = f"fit: exp(2ω_i t), ω_i = {f.omega_i:.5g} ± {f.omega_i_err:.1g}; phase φ = {phase:.3f}"
    g.semilogy(tt, f.envelope(tt), "--", color="C3", lw=1.2, label=fit_label)
    pred = np.exp(f.intercept + 2 * omega.imag * tt)
    g.semilogy(tt, pred, ":", color="k", lw=1.2, label=f"Im √λ = {omega.imag:.5g} (same intercept)")
    g.axvspan(*f.window, color="C3", alpha=0.08, label="fit window")
    pos = y[late][y[late] > 0]
    g.set_ylim(pos.min() * 0.3, pos.max() * 30)
    g.set_xlabel("t")
    g.set_ylabel(name)
    g.set_title(f"({'cd'[col]}) {name} ~ sin²(ω_r t + φ) exp(2ω_i t)", fontsize=9)
    g.legend(fontsize=7, loc="upper left")


def draw(m: Growth, out) -> str:
    tr, fm, fa = m.trajectory, m.fit_m, m.fit_a
    omega = np.sqrt(m.lam)
    fig, ax = new_figure(2, 2, size=(11.0, 8.0))
    tmax = min(tr.t[-1], 1.4 * max(fm.window[1], fa.window[1]))
    n = m.numbers
    series = [(tr.msd, fm, "M(t)", n.phase_M), (tr.asd, fa, "A(t)", n.phase_A)]
    for col, (y, f, name, phase) in enumerate(series):
        _draw_series(ax[0, col], ax[1, col], tr, y, f, name, col, omega, tmax, phase)
    return save_figure(fig, out, 6)


def _which_k(n: GrowthNumbers):
    """Whether the Newtonian growth tells the two linearizations apart, and if so which it follows."""
    gap, resolution = abs(n.omega_i - n.omega_i_paper), max(2 * n.fit_M_err, n.miss_exact)
    if not gap > resolution:
        return compare(
            "gap",
            "<=",
            "resolution",
            "The two linearizations' ω_i differ by {gap:.2e}, within what the fit resolves ({resolution:.2e}): "
            "the Newtonian growth cannot tell them apart here.",
            "(unreachable)",
            gap=gap,
            resolution=resolution,
        )
    return compare(
        "miss_exact",
        "<",
        "miss_paper",
        "The Newtonian growth follows the exact K: the fitted rate is {miss_exact:.2e} from its ω_i and "
        "{miss_paper:.2e} from the paper linearization's.",
        "The Newtonian growth follows the paper's linearization: the fitted rate is {miss_exact:.2e} from the "
        "exact K's ω_i and {miss_paper:.2e} from the paper linearization's.",
        miss_exact=n.miss_exact,
        miss_paper=n.miss_paper,
    )


def _phase_claim(key: str, n: GrowthNumbers):
    name = key[-1]
    depth = getattr(n, f"depth_{name}")
    return compare(
        f"phase_{name}_miss",
        "<=",
        "agrees",
        f"{name}(t) oscillates during the growth as e^{{{{2ω_i t}}}} (1 − d cos(2ω_r t + 2φ)) with φ = {{{key}:.3f}}, "
        f"d = {depth:.3f} (the fit): the phase linear theory gives for this kick and eigenvector, "
        f"{{{key}_pred:.3f}} (to {{agrees:.2f}} rad).",
        f"{name}(t) oscillates during the growth with φ = {{{key}:.3f}}, d = {depth:.3f} (the fit), not the phase "
        f"linear theory gives for this kick and eigenvector, {{{key}_pred:.3f}} (to {{agrees:.2f}} rad).",
        when_missing=f"{name}(t): no oscillation fitted.",
        agrees=PHASE_AGREES,
        **{
            f"phase_{name}_miss": getattr(n, f"phase_{name}_miss"),
            key: getattr(n, key),
            f"{key}_pred": getattr(n, f"{key}_pred"),
        },
    )


def _phase_claims(n: GrowthNumbers) -> list:
    return [
        _phase_claim("phase_M", n),
        _phase_claim("phase_A", n),
        compare(
            "phase_gap",
            "near",
            "paper_gap",
            "φ_A − φ_M = {phase_gap:.3f}, the paper's π/2 (to {gap_tol:.1f} rad).",
            "φ_A − φ_M = {phase_gap:.3f}, not the paper's π/2 (φ = 0 for M, π/2 for A): the phases, and "
            "whether the oscillation is a full sin² (d = 1), are those of the kicked mode's eigenvector (at t = 0 "
            "both M and A are 0 for a velocity kick and rise as sin²(ω_r t)).",
            tol=PHASE_GAP_TOL,
            gap_tol=PHASE_GAP_TOL,
            phase_gap=n.phase_gap,
            paper_gap=PAPER_PHASE_GAP,
        ),
    ]


def _over_run(n: GrowthNumbers):
    """The two linearizations over every step of the main AQS run."""
    tail = (
        f" (in total {n.lin_pairs_paper} pairs against {n.lin_pairs_exact}); ω_i of an exact pair changes by "
        f"{fmt(n.lin_change_median, 2)} (median) and at most {fmt(n.lin_change_max, 2)} (relative) to the nearest "
        f"pair of the paper's linearization; {n.lin_unmatched} exact pairs have none."
    )
    return compare(
        "lin_differ",
        "<=",
        "zero",
        "Over the {lin_steps:.0f} steps of the main AQS run the paper's linearization has as many pairs as "
        "the exact K at every step" + tail,
        "Over the {lin_steps:.0f} steps of the main AQS run the paper's linearization has another number of "
        "pairs than the exact K at {lin_differ:.0f} steps" + tail,
        lin_differ=n.lin_differ,
        lin_steps=n.lin_steps,
        zero=0.0,
    )


def describe(m: Growth, preset: Preset) -> Description:
    a, lam, fm, fa, ph = m.attrs, m.lam, m.fit_m, m.fit_a, m.phases
    omega = np.sqrt(lam)
    measured: list = [
        f"Kicked state (primary, see Fig. 7): step {a['step']} of the main AQS run (γ = {fmt(a['gamma'], 5)}, "
        f"{a['n_pairs']} complex pairs, {a['efolds']:.1f} e-folds of linear regime predicted by linear_horizon); "
        f"replayed bit-identically: {bool(a['replay_identical'])}. Pair λ = {fmt(lam.real, 6)} + "
        f"{fmt(lam.imag, 5)} i (inverse iteration, residual {fmt(a['eigen_residual'], 2)}); kick amplitude "
        f"max|q'| = {a['amplitude']:g}; Newtonian, dt = {fmt(a['dt'], 4)}.",
        f"growth rate from M(t): omega_i = {fm.omega_i:.6e} ± {fm.omega_i_err:.1e}; Im sqrt(lambda) = "
        f"{omega.imag:.6e}; relative error = {100 * rel(fm.omega_i, omega.imag):+.3f} % "
        f"(least squares of the linear-theory form on {fm.points} samples, window t = {fm.window[0]:.0f}.."
        f"{fm.window[1]:.0f}, {fm.efolds:.1f} e-folds of M).",
        f"growth rate from A(t): omega_i = {fa.omega_i:.6e} ± {fa.omega_i_err:.1e}; relative error = "
        f"{100 * rel(fa.omega_i, omega.imag):+.3f} %.",
        f"Frequency from the same fit of M: ω_r = {fmt_pm(fm.omega_r, fm.omega_r_err, 6)} "
        f"(Re √λ = {fmt(omega.real, 6)}, {rel(fm.omega_r, omega.real):+.3%}).",
        f"End of the exponential growth (the linear-theory form stops explaining M to 0.2 % of its envelope): "
        f"t_end = {ph.t_end:.0f}, "
        f"M = {fmt(ph.M_end, 3)}; M then saturates at the plateau M ≈ {fmt(ph.M_plateau, 3)} (from t = "
        f"{fmt(ph.t_plateau, 4)}; paper: growth stops at M ~ 1e-7).",
    ]
    n = m.numbers
    phase = _phase_claims(n)
    measured += phase
    measured += [
        f"The paper's linearization (an existing tangential displacement does not turn, docs/physics.md §4) of "
        f"the same state has {n.pairs_paper} complex pairs against {n.pairs_exact} with the exact K; its pair "
        f"nearest the kicked one grows at ω_i = {fmt(n.omega_i_paper, 6)} against {fmt(n.omega_i, 6)} "
        f"({rel(n.omega_i_paper, n.omega_i):+.3%}).",
        _which_k(n),
        _over_run(n),
        compare(
            "change_after_end",
            "near",
            "zero",
            "A contact first forms, breaks or reaches the Coulomb threshold at t = {t_first_change:.1f}, "
            "{change_after_end:+.2f}/ω_i from t_end (the 0.2 % departure from linear theory; M grows by e² per "
            "1/ω_i), within {gap:.0f}/ω_i: the growth stops as the first contacts change, as in the paper.",
            "A contact first forms, breaks or reaches the Coulomb threshold at t = {t_first_change:.1f}, "
            "{change_after_end:+.2f}/ω_i from t_end (the 0.2 % departure from linear theory), more than "
            "{gap:.0f}/ω_i away: the growth does not stop with the first contact change.",
            tol=CHANGE_NEAR,
            when_missing="No contact forms, breaks or reaches the Coulomb threshold during the run.",
            change_after_end=n.change_after_end,
            t_first_change=n.t_first_change,
            zero=0.0,
            gap=CHANGE_NEAR,
        ),
    ]
    diffs: list = [
        dataclasses.replace(c, text=f"Fig. 6: {c.text}")
        for c in phase
        if c.left == "phase_gap" and c.relation != "near"
    ]
    if not PLATEAU_RANGE[0] <= ph.M_plateau <= PLATEAU_RANGE[1]:
        diffs.append(
            f"Fig. 6: the growth saturates at M ≈ {fmt(ph.M_plateau, 2)}, not ~1e-7 (where it stops depends on the "
            "packing: see when the first contact changes, above)."
        )
    return Description(measured, diffs)
