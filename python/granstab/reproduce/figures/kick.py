"""Figs. 5-7: the kicked mode, its growth and its long-time fate."""

from __future__ import annotations

import math
import os

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, Polygon

from ...analysis import fit_growth
from ..presets import FIGURES, FILES, Preset, newton_file
from .common import FigureResult, _dyn, _e, _h5, _new, _phases, _pm, _rel, _running_mean, _save, _traj, _vlines


# ================================================================ Fig. 5
def _wrap(x, L, gamma):
    g = gamma - round(gamma)
    X, Y = x[:, 0].copy(), x[:, 1].copy()
    ny = np.floor(Y / L)
    Y -= ny * L
    X -= ny * g * L
    X -= L * np.floor((X - g * Y) / L)
    return np.column_stack([X, Y])


def fig5(out, preset: Preset) -> FigureResult:
    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    omega = np.sqrt(lam)
    t, X = spiral["t"], spiral["positions"]
    x0 = init.positions
    disp = X - x0[None]
    amax = np.abs(disp).max()
    # amplified so that 90 % of the disks move at most 0.45 (a localized mode's few large movers move more)
    aref = float(np.percentile(np.linalg.norm(disp, axis=2).max(axis=0), 90))
    amp = 0.45 / aref
    amp = 10 ** math.floor(math.log10(amp)) * math.floor(amp / 10 ** math.floor(math.log10(amp)))
    base = _wrap(x0, init.box, init.gamma)
    L = init.box
    fig, ax = _new(1, 3, size=(16.5, 5.6))
    period = 2 * np.pi / omega.real

    def frame(axx):
        for (bx, by), r in zip(base, init.radii):
            axx.add_patch(Circle((bx, by), r, fill=False, lw=0.5, color="0.7"))
        g = init.gamma - round(init.gamma)
        axx.add_patch(
            Polygon([(0, 0), (L, 0), (L + g * L, L), (g * L, L)], closed=True, fill=False, lw=0.8, ls=":", color="0.4")
        )
        axx.set_aspect("equal")
        axx.set_xlim(-0.8 + min(0, g * L), L + 0.8 + max(0, g * L))
        axx.set_ylim(-0.8, L + 0.8)
        axx.set_xlabel("x")
        axx.set_ylabel("y")

    a0 = ax[0, 0]
    frame(a0)
    segs, cols = [], []
    for i in range(init.n):
        path = base[i] + amp * disp[:, i, :]
        segs.extend(np.stack([path[:-1], path[1:]], axis=1))
        cols.extend(t[1:])
    lc = LineCollection(segs, array=np.array(cols), cmap="viridis", linewidths=0.9)
    a0.add_collection(lc)
    fig.colorbar(lc, ax=a0, shrink=0.7, label="time t")
    a0.set_title(f"(a) traced paths r_i(0) + A Δr_i(t), A = {amp:.0e}", fontsize=10)
    a1 = ax[0, 1]
    frame(a1)
    a1.quiver(
        base[:, 0],
        base[:, 1],
        amp * disp[-1, :, 0],
        amp * disp[-1, :, 1],
        angles="xy",
        scale_units="xy",
        scale=1.0,
        color="C3",
        width=0.004,
    )
    a1.set_title(f"(b) A Δr_i at t = {t[-1]:.1f}", fontsize=10)
    # the generalized displacement projected on the pair's plane span(Re u, Im u): a growing spiral
    u = spiral["u"]
    q = np.concatenate(
        [disp, (init.radii[None, :] * (spiral["angles"] - init.angles[None, :]))[:, :, None]], axis=2
    ).reshape(t.size, -1)
    basis, _ = np.linalg.qr(np.column_stack([u.real, u.imag]))
    c = q @ basis
    inplane = float(np.median(np.linalg.norm(c, axis=1) / np.maximum(np.linalg.norm(q, axis=1), 1e-300)))
    a2 = ax[0, 2]
    pts = np.stack([c[:-1], c[1:]], axis=1)
    lc2 = LineCollection(pts, array=t[1:], cmap="viridis", linewidths=1.0)
    a2.add_collection(lc2)
    lim = 1.1 * np.abs(c).max()
    a2.set_xlim(-lim, lim)
    a2.set_ylim(-lim, lim)
    a2.set_aspect("equal")
    a2.axhline(0, color="0.8", lw=0.5)
    a2.axvline(0, color="0.8", lw=0.5)
    a2.ticklabel_format(style="sci", scilimits=(-2, 2))
    a2.set_xlabel("q · e₁ (e₁, e₂: orthonormal basis of the plane)")
    a2.set_ylabel("q · e₂")
    a2.set_title("(c) q(t) projected on the pair's plane span{Re u, Im u}", fontsize=10)
    png = _save(fig, out, 5)
    # spiral frequency: the unwrapped angle of the largest movers' displacements
    big = np.argsort(-np.abs(disp[-1]).sum(axis=1))[: max(3, init.n // 5)]
    rates = []
    for i in big:
        ang = np.unwrap(np.arctan2(disp[:, i, 1], disp[:, i, 0]))
        rates.append(np.polyfit(t, ang, 1)[0])
    rates = np.array(rates)
    w_meas = float(np.median(np.abs(rates)))
    sense = float(np.mean(rates > 0))
    first = t <= t[0] + period
    last = t >= t[-1] - period
    rms = np.sqrt(np.mean(np.sum(disp**2, axis=2), axis=1))
    growth = float(rms[last].max() / rms[first].max())
    pred = float(np.exp(omega.imag * (t[last][np.argmax(rms[last])] - t[first][np.argmax(rms[first])])))
    res = FigureResult(
        5,
        FIGURES[5][1],
        png,
        "A typical image of the spiral trajectories of 500 disks in the linear response regime; the "
        "particle displacements are amplified by a factor 10⁶.",
    )
    res.numbers = dict(
        amplification=amp,
        t0=float(t[0]),
        t1=float(t[-1]),
        periods=float((t[-1] - t[0]) / period),
        in_plane=inplane,
        spiral_rate=w_meas,
        omega_r=float(omega.real),
        sense=sense,
        growth=growth,
        growth_pred=pred,
    )
    res.measured = [
        f"{init.n} disks, kicked along the dominant pair (ω = {_e(omega.real, 6)} + {_e(omega.imag, 4)} i), "
        f"frames from t = {t[0]:.1f} to {t[-1]:.1f} ({(t[-1] - t[0]) / period:.1f} periods 2π/ω_r), "
        f"before the end of the exponential growth (t ≈ {a['t_end_estimate']:.0f}); displacements amplified by "
        f"A = {amp:.0e} (90 % of the disks move less than {_e(aref, 2)}; the largest |Δr| is {_e(amax, 3)}).",
        f"The displacement vectors turn at {_e(w_meas, 5)} rad per time unit (median over the {big.size} largest "
        f"movers; Re √λ = {_e(omega.real, 5)}, relative difference {_rel(w_meas, omega.real):+.2%}); "
        f"{sense:.0%} of them turn counter-clockwise, the others clockwise (each disk traces its own growing "
        "ellipse; the sense is set by the phase between the x and y components of its eigenvector entries).",
        f"The rms displacement grows by {growth:.3f} from the first to the last period of the window "
        f"(exp(ω_i Δt) = {pred:.3f}).",
        f"Projected on the pair's plane span(Re u, Im u) the generalized displacement (x, y, σθ) is a spiral "
        f"(panel c); the plane holds {inplane:.1%} of its norm (median over the frames).",
        f"The frames are in spiral.extxyz (OVITO; actual positions, displacements of order {_e(amax, 2)}).",
    ]
    return res


# ================================================================ Fig. 6
def fig6(out, preset: Preset) -> FigureResult:

    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    omega = np.sqrt(lam)
    tr = _traj(out, FILES["newton"])
    fm = fit_growth(tr.t, tr.msd)
    fa = fit_growth(tr.t, tr.asd)
    ph = _phases(tr)
    fig, ax = _new(2, 2, size=(11.0, 8.0))
    period = np.pi / omega.real
    early = tr.t <= 10 * period
    tmax = min(tr.t[-1], 1.4 * max(fm.window[1], fa.window[1]))
    late = tr.t <= tmax
    for col, (y, f, name) in enumerate([(tr.msd, fm, "M(t)"), (tr.asd, fa, "A(t)")]):
        e = ax[0, col]
        e.plot(tr.t[early], y[early], "-", color="C0", lw=1)
        e.set_xlabel("t")
        e.set_ylabel(name)
        e.set_title(f"({'ab'[col]}) {name}, early times (oscillation at 2ω_r; period π/ω_r = {period:.2f})", fontsize=9)
        e.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
        g = ax[1, col]
        g.semilogy(tr.t[late], y[late], "-", color="C0", lw=0.6, label=name)
        tt = np.linspace(0, tmax, 200)
        g.semilogy(
            tt,
            f.envelope(tt),
            "--",
            color="C3",
            lw=1.2,
            label=f"fit: exp(2ω_i t), ω_i = {f.omega_i:.5g} ± {f.omega_i_err:.1g}",
        )
        pred = np.exp(f.intercept + 2 * omega.imag * tt)
        g.semilogy(tt, pred, ":", color="k", lw=1.2, label=f"Im √λ = {omega.imag:.5g} (same intercept)")
        g.axvspan(*f.window, color="C3", alpha=0.08, label="fit window")
        pos = y[late][y[late] > 0]
        g.set_ylim(pos.min() * 0.3, pos.max() * 30)
        g.set_xlabel("t")
        g.set_ylabel(name)
        g.set_title(f"({'cd'[col]}) {name} ~ sin²(ω_r t + φ) exp(2ω_i t)", fontsize=9)
        g.legend(fontsize=7, loc="upper left")
    png = _save(fig, out, 6)
    res = FigureResult(
        6,
        FIGURES[6][1],
        png,
        "M(t) and A(t) after setting the velocities along the pair's direction: both oscillate with "
        "the expected ω_r and grow as sin²(ω_r t + φ) exp(2ω_i t); the growth stops typically at "
        "M ~ 10⁻⁷ when a few contacts break or form.",
    )
    res.numbers = dict(
        omega_i=float(omega.imag),
        omega_r=float(omega.real),
        fit_M=fm.omega_i,
        fit_M_err=fm.omega_i_err,
        fit_A=fa.omega_i,
        fit_A_err=fa.omega_i_err,
        rel_M=_rel(fm.omega_i, omega.imag),
        rel_A=_rel(fa.omega_i, omega.imag),
        fit_omega_r=fm.omega_r,
        t_end=ph.t_end,
        M_end=ph.M_end,
    )
    res.measured = [
        f"Kicked state (primary, see Fig. 7): step {a['step']} of the main AQS run (γ = {_e(a['gamma'], 5)}, "
        f"{a['n_pairs']} complex pairs, {a['efolds']:.1f} e-folds of linear regime predicted by linear_horizon); "
        f"replayed bit-identically: {bool(a['replay_identical'])}. Pair λ = {_e(lam.real, 6)} + "
        f"{_e(lam.imag, 5)} i (inverse iteration, residual {_e(a['eigen_residual'], 2)}); kick amplitude "
        f"max|q'| = {a['amplitude']:g}; Newtonian, dt = {_e(a['dt'], 4)}.",
        f"growth rate from M(t): omega_i = {fm.omega_i:.6e} ± {fm.omega_i_err:.1e}; Im sqrt(lambda) = "
        f"{omega.imag:.6e}; relative error = {100 * _rel(fm.omega_i, omega.imag):+.3f} % "
        f"({fm.points} maxima, window t = {fm.window[0]:.0f}..{fm.window[1]:.0f}).",
        f"growth rate from A(t): omega_i = {fa.omega_i:.6e} ± {fa.omega_i_err:.1e}; relative error = "
        f"{100 * _rel(fa.omega_i, omega.imag):+.3f} %.",
        f"Frequency from the spacing of the maxima of M: ω_r = {_pm(fm.omega_r, fm.omega_r_err, 6)} "
        f"(Re √λ = {_e(omega.real, 6)}, {_rel(fm.omega_r, omega.real):+.3%}).",
        f"End of the exponential growth (the log-envelope leaves its straight line by > 1 %): t_end = {ph.t_end:.0f}, "
        f"M = {_e(ph.M_end, 3)}; M then saturates at the plateau M ≈ {_e(ph.M_plateau, 3)} (from t = "
        f"{_e(ph.t_plateau, 4)}; paper: growth stops at M ~ 1e-7).",
    ]
    if not 1e-8 <= ph.M_plateau <= 1e-6:
        res.differences.append(
            f"Fig. 6: the growth saturates at M ≈ {_e(ph.M_plateau, 2)}, not ~1e-7: where it stops is set by the first "
            "contacts to open, close or reach the Coulomb threshold, i.e. by the overlaps and slip margins of this "
            "small packing; the level is a property of the packing, not of the mechanism."
        )
    return res


# ================================================================ Fig. 7


def fig7(out, preset: Preset) -> FigureResult:

    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    omega = np.sqrt(lam)
    with _h5(os.path.join(out, FILES["dynamics"])) as f:
        k_steps, k_lams = f["kicks_step"][()], f["kicks_lam"][()]
        k_efolds = f["kicks_efolds"][()]
    runs = []
    for k in range(int(a["n_kicks"])):
        tr = _traj(out, newton_file(k))
        try:
            ph = _phases(tr)
        except ValueError:
            ph = None
        runs.append((tr, ph, complex(k_lams[k]), int(k_steps[k]), float(k_efolds[k])))
    tr, ph = runs[0][0], runs[0][1]
    t = tr.t
    dp = np.abs(tr.pressure - tr.pressure[0])
    try:
        fp = fit_growth(t, dp, power=1)
    except ValueError:
        fp = None
    fig, ax = _new(3, 1, size=(8.0, 10.0), sharex=True)
    rows = []
    for k, (trk, phk, lk, sk, ek) in enumerate(runs):
        om = np.sqrt(lk)
        col = f"C{k}"
        pos = trk.t > 0
        lab = f"step {sk}: ω_i = {om.imag:.3g}" + (" (primary)" if k == 0 else "")
        ax[0, 0].loglog(trk.t[pos], trk.msd[pos], "-", lw=0.6, color=col, label=lab)
        width = 40 * np.pi / om.real
        for r, (y, _name) in enumerate([(trk.pressure, "P"), (trk.shear_stress, "sxy")], start=1):
            ax[r, 0].semilogx(trk.t[pos], y[pos], "-", lw=0.4, color=col, alpha=0.35)
            ax[r, 0].semilogx(trk.t[pos], _running_mean(trk.t, y, width)[pos], "-", lw=1.4, color=col, label=lab)
        if phk is not None:
            for r in range(3):
                _vlines(ax[r, 0], [phk.t_end, phk.t_second])
                for line in ax[r, 0].lines[-2:]:
                    line.set_color(col)
        n = trk.t.size
        tail = slice(int(0.8 * n), n)
        rows.append(
            dict(
                step=sk,
                omega_i=float(om.imag),
                ratio=float(om.imag / om.real),
                efolds=ek,
                t_end=phk.t_end if phk else np.nan,
                M_end=phk.M_end if phk else np.nan,
                t_plateau=phk.t_plateau if phk else np.nan,
                M_plateau=phk.M_plateau if phk else np.nan,
                t_second=phk.t_second if phk else np.nan,
                t_rise=phk.t_rise if phk else np.nan,
                P0=float(trk.pressure[0]),
                P_end=float(np.nanmean(trk.pressure[tail])),
                sxy0=float(trk.shear_stress[0]),
                sxy_end=float(np.nanmean(trk.shear_stress[tail])),
                z0=float(trk.z_mean[0]),
                z_end=float(np.nanmean(trk.z_mean[tail])),
                M_final=float(np.median(trk.msd[tail])),
                t_run=float(trk.t[-1]),
            )
        )
    ax[0, 0].set_ylabel("M(t)")
    ax[0, 0].set_title(
        f"(a) mean square displacement; {init.n} disks, μ = {init.model.mu:g}; dashed: end of the "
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
    ins = ax[1, 0].inset_axes([0.06, 0.5, 0.42, 0.42])
    lin = t <= (ph.t_end if ph else t[-1])
    ins.plot(t[lin], tr.pressure[lin] - tr.pressure[0], "-", lw=0.5, color="C0")
    if fp is not None:
        tt = t[lin]
        env = np.exp(fp.intercept + omega.imag * tt)
        ins.plot(tt, env, "--", color="k", lw=0.8)
        ins.plot(tt, -env, "--", color="k", lw=0.8)
    ins.set_title("primary: P − P(0), linear regime; ± exp(ω_i t)", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.yaxis.get_offset_text().set_fontsize(6)
    ins.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    png = _save(fig, out, 7)
    res = FigureResult(
        7,
        FIGURES[7][1],
        png,
        "Long-time fate of the instability under Newtonian dynamics (N = 500, μ = 10; one line per "
        "initial configuration): exponential growth of M, interrupted at M ~ 10⁻⁷ at a time ∝ 1/ω_i, a "
        "plateau, then a second instability with a fast growth of M, a sharp increase of P and a "
        "dramatic drop of σ_xy; inset: P − P(0) ~ ±exp(ω_i t).",
    )
    p = rows[0]
    res.numbers = dict(p, fit_P=fp.omega_i if fp else float("nan"), lines=rows)
    lines = [
        f"{len(rows)} kicked states of the main run ({a['why']}); the primary one (first line, used in Figs. 5, 6, "
        "8-11) is the first in rank that shows a second instability.",
        "",
        "| state | ω_i | ω_i/ω_r | e-folds (linear horizon) | end of growth t, M | plateau M | second instability "
        "onset | σ_xy: t = 0 → last 20 % | P: t = 0 → last 20 % | z: t = 0 → last 20 % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r_ in rows:
        lines.append(
            f"| step {r_['step']} | {r_['omega_i']:.4e} | {r_['ratio']:.3f} | {r_['efolds']:.1f} | "
            f"{r_['t_end']:.0f}, {r_['M_end']:.2e} | {_e(r_['M_plateau'], 3)} | "
            + (
                f"{r_['t_second']:.0f} (M × 10 at {r_['t_rise']:.0f})"
                if np.isfinite(r_["t_second"])
                else f"none by t = {r_['t_run']:.0f}"
            )
            + f" | {_e(r_['sxy0'], 3)} → {_e(r_['sxy_end'], 3)} ({_rel(r_['sxy_end'], r_['sxy0']):+.0%}) | "
            f"{_e(r_['P0'], 4)} → {_e(r_['P_end'], 4)} ({_rel(r_['P_end'], r_['P0']):+.1%}) | "
            f"{r_['z0']:.3f} → {r_['z_end']:.3f} |"
        )
    lines.append("")
    lines.append(
        f"Primary state: growth of |P − P(0)| in the linear regime at ω_i = {_pm(fp.omega_i, fp.omega_i_err, 5)} "
        f"(power 1; Im √λ = {_e(omega.imag, 5)}, {_rel(fp.omega_i, omega.imag):+.2%}); ω_i t_end = "
        f"{p['t_end'] * omega.imag:.1f}."
        if fp
        else "Growth of |P − P(0)|: no fit."
    )
    res.measured = lines
    second = [r_ for r_ in rows if np.isfinite(r_["t_second"])]
    if second and all(r_["P_end"] <= r_["P0"] * 1.02 for r_ in second):
        res.differences.append(
            "Fig. 7: after the second instability σ_xy drops as in the paper ("
            + ", ".join(f"{_rel(r_['sxy_end'], r_['sxy0']):+.0%}" for r_ in second)
            + "), but P does not increase "
            "sharply (" + ", ".join(f"{_rel(r_['P_end'], r_['P0']):+.1%}" for r_ in second) + "). P here is the "
            "contact (virial) pressure at fixed volume, without the kinetic part that a fluidized state adds; a "
            "small, loosely compressed packing (φ = 0.86) that loses contacts does not gain contact pressure."
        )
    if not second:
        res.differences.append(
            "Fig. 7: none of the kicked states shows a second instability within its run "
            "(the paper's N = 500 does; small packings have fewer unstable modes to trigger)."
        )
    return res
