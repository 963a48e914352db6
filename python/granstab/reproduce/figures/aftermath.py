"""Figs. 8-11: the spectrum, contacts and pressures along the Newtonian run, and damping."""

from __future__ import annotations

import numpy as np

from ...analysis import contact_number_distribution, contact_pressures, damped_growth, fit_growth, pdf, pressure_by_z
from ...spectrum import stored_threshold
from ..presets import FIGURES, FILES, Preset, damping_file
from .common import FigureResult, _dyn, _e, _new, _phases, _pm, _rel, _running_mean, _save, _traj, _vlines


# ================================================================ Fig. 8
def _track_pair(tr, lam0):
    """Im of the spectrum's eigenvalue that continues the kicked pair (nan once gone)."""
    out = []
    lost = False
    for s in tr.spectrum:
        if lost:
            out.append(np.nan)
            continue
        s = np.asarray(s)
        thr = stored_threshold(s)
        c = s[s.imag > thr]
        if c.size:
            j = int(np.argmin(np.abs(c - lam0)))
            ok = abs(c[j] - lam0) < max(0.5 * lam0.imag, 1e-3 * abs(lam0))
            out.append(c[j].imag if ok else np.nan)
            lost = not ok
        else:
            out.append(np.nan)
            lost = True
    return np.array(out)


def fig8(out, preset: Preset) -> FigureResult:
    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    tr = _traj(out, FILES["newton"])
    ph = _phases(tr)
    ts = tr.spectrum_t
    counts, pts_t, pts_im = [], [], []
    for t, s in zip(ts, tr.spectrum):
        s = np.asarray(s)
        thr = stored_threshold(s)
        c = s[s.imag > thr]
        counts.append(c.size)
        pts_t.extend([t] * c.size)
        pts_im.extend(c.imag)
    counts = np.array(counts)
    tracked = _track_pair(tr, lam)
    fig, ax = _new(2, 1, size=(7.5, 7.5), sharex=True, height_ratios=[2, 1])
    tp = np.maximum(np.array(pts_t), ts[ts > 0].min() * 0.5) if len(pts_t) else np.array(pts_t)
    ax[0, 0].loglog(tp, pts_im, ".", color="0.35", ms=3, label="Im λ of every complex pair")
    alive = np.isfinite(tracked)
    ax[0, 0].loglog(
        np.maximum(ts[alive], ts[ts > 0].min() * 0.5),
        tracked[alive],
        "o",
        mfc="none",
        color="C3",
        ms=5,
        label="the kicked pair",
    )
    ax[0, 0].set_ylabel("Im λ > 0")
    ax[0, 0].set_title(f"(a) imaginary parts of the {3 * init.n} eigenvalues of D along the Newtonian run", fontsize=10)
    ax[0, 0].legend(fontsize=8, loc="lower left")
    ax[1, 0].step(np.maximum(ts, ts[ts > 0].min() * 0.5), counts, where="post", color="C0")
    ax[1, 0].set_ylabel("complex pairs")
    ax[1, 0].set_xlabel("t (t = 0 drawn at the left edge)")
    ax[1, 0].set_title("(b) number of complex pairs", fontsize=10)
    for r in range(2):
        _vlines(ax[r, 0], [ph.t_end, ph.t_second])
    png = _save(fig, out, 8)
    gone = np.flatnonzero(~alive)
    t_gone = float(ts[gone[0]]) if gone.size else float("nan")
    t_last = float(ts[np.flatnonzero(alive)[-1]]) if alive.any() else float("nan")
    kmax = int(np.argmax(counts))
    res = FigureResult(
        8,
        FIGURES[8][1],
        png,
        "The 3N imaginary parts of the eigenvalues during the Newtonian dynamics: the initial pair "
        "vanishes at the end of the exponential growth (left dashed line); the birth of many pairs "
        "initiates the second instability (right dashed line).",
    )
    after = ts > (ph.t_second if np.isfinite(ph.t_second) else ph.t_end)
    res.numbers = dict(
        pairs0=int(counts[0]),
        t_gone=t_gone,
        t_end=ph.t_end,
        max_pairs=int(counts[kmax]),
        t_max_pairs=float(ts[kmax]),
        pairs_end=int(counts[-1]),
        mean_after=float(counts[after].mean()) if after.any() else float("nan"),
    )
    res.measured = [
        f"{ts.size} dense spectra (log- and linearly spaced in time) of D at the moving states.",
        f"{counts[0]} pairs at t = 0; the kicked pair is last seen at t = {_e(t_last, 4)} and first missing at "
        f"t = {_e(t_gone, 4)} (end of the exponential growth: t_end = {ph.t_end:.0f}).",
        (
            f"Pairs after the second instability's onset (t > {ph.t_second:.0f}): {_e(res.numbers['mean_after'], 3)} on "
            f"average"
            if np.isfinite(ph.t_second)
            else f"No second instability; pairs after the end of the growth: {_e(res.numbers['mean_after'], 3)} on average"
        )
        + f"; at most {counts[kmax]} (t = {ts[kmax]:.0f}); {counts[-1]} at the end.",
    ]
    return res


# ================================================================ Fig. 9
def fig9(out, preset: Preset) -> FigureResult:

    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    tr = _traj(out, FILES["newton"])
    ph = _phases(tr)
    t, pos = tr.t, tr.t > 0
    fig, ax = _new(1, 2, size=(11.0, 4.8))
    ax[0, 0].semilogx(t[pos], tr.z_mean[pos], "-", lw=0.5, color="C0", alpha=0.5, label="z(t)")
    ax[0, 0].semilogx(
        t[pos],
        _running_mean(t, tr.z_mean, 40 * np.pi / np.sqrt(lam).real)[pos],
        "-",
        lw=1.4,
        color="k",
        label="running mean over 20 periods",
    )
    ax[0, 0].legend(fontsize=7, loc="upper right")
    ax[0, 0].set_xlabel("t")
    ax[0, 0].set_ylabel("mean contact number z")
    ax[0, 0].set_title("(a) z(t); inset: contacts at the Coulomb threshold", fontsize=10)
    _vlines(ax[0, 0], [ph.t_end, ph.t_second])
    ins = ax[0, 0].inset_axes([0.1, 0.1, 0.4, 0.35])
    ins.semilogx(t[pos], tr.sliding[pos], "-", lw=0.6, color="C3")
    ins.tick_params(labelsize=6)
    ins.set_title("sliding contacts", fontsize=7)
    late = spiral["late"]
    z0, f0 = contact_number_distribution(init)
    zl = late["z"].ravel() if late else final.contact_numbers()
    z1, f1 = contact_number_distribution(zl)
    after_label = (
        f"late: {late['t'].size} states, t = {late['t'][0]:.0f}..{late['t'][-1]:.0f}"
        if late
        else f"t = {t[-1]:.0f} (end)"
    )
    zz = np.arange(max(z0.max(), z1.max()) + 1)
    F0 = np.zeros(zz.size)
    F1 = np.zeros(zz.size)
    F0[z0] = f0
    F1[z1] = f1
    ax[0, 1].bar(zz - 0.2, F0, width=0.4, color="C0", label="t = 0")
    ax[0, 1].bar(zz + 0.2, F1, width=0.4, color="C3", label=after_label)
    ax[0, 1].set_xlabel("contacts per disk z_i")
    ax[0, 1].set_ylabel("P(z_i)")
    ax[0, 1].set_title("(b) distribution of contact numbers, before and after", fontsize=10)
    ax[0, 1].legend(fontsize=8)
    png = _save(fig, out, 9)
    zi0, zi1 = init.contact_numbers(), zl
    if np.isfinite(ph.t_plateau) and np.isfinite(ph.t_second):
        plat = (t >= ph.t_plateau) & (t < ph.t_second)
    else:
        plat = t >= ph.t_end
    lin = t <= ph.t_end
    res = FigureResult(
        9,
        FIGURES[9][1],
        png,
        "(a) The mean contact number z drops sharply at the second instability (inset: contacts at the "
        "Coulomb threshold); (b) P(z) before and after the drop: particles with few contacts appear.",
    )
    tail = slice(int(0.8 * t.size), t.size)
    z_tail = float(np.nanmean(tr.z_mean[tail]))
    res.numbers = dict(
        z0=float(tr.z_mean[0]),
        z_plateau=float(np.nanmean(tr.z_mean[plat])) if plat.any() else np.nan,
        z_end=z_tail,
        z_min=float(np.nanmin(tr.z_mean)),
        sliding_linear=int(np.max(tr.sliding[lin])),
        sliding_max=int(np.max(tr.sliding)),
        few0=float(np.mean(zi0 <= 2)),
        few1=float(np.mean(zi1 <= 2)),
    )
    res.measured = [
        f"z = {_e(tr.z_mean[0], 4)} at t = 0, {_e(res.numbers['z_plateau'], 4)} on average over the plateau, "
        f"{_e(z_tail, 4)} on average over the last 20 % ({_rel(z_tail, tr.z_mean[0]):+.1%}; single records range "
        f"down to {_e(np.nanmin(tr.z_mean), 4)}: one contact changes z by {2 / init.n:.3f}).",
        f"Contacts at the Coulomb threshold: at most {int(np.max(tr.sliding[lin]))} during the exponential growth, "
        f"at most {int(np.max(tr.sliding))} over the run.",
        f"Disks with z_i ≤ 2: {np.mean(zi0 <= 2):.1%} before, {np.mean(zi1 <= 2):.1%} after ({after_label}); "
        "P(z_i) before: "
        + ", ".join(f"{int(z)}: {f:.2f}" for z, f in zip(zz, F0) if f > 0)
        + "; after: "
        + ", ".join(f"{int(z)}: {f:.2f}" for z, f in zip(zz, F1) if f > 0)
        + ".",
    ]
    if np.isfinite(ph.t_second) and _rel(z_tail, tr.z_mean[0]) > -0.05:
        res.differences.append(
            f"Fig. 9: z drops by {-_rel(z_tail, tr.z_mean[0]):.1%} after the second instability, not sharply; P(z_i) "
            "gains only a few disks with z_i <= 2. The small packing rearranges (σ_xy drops, Fig. 7) without "
            "fluidizing, which is also why P does not rise."
        )
    return res


# ================================================================ Fig. 10
def fig10(out, preset: Preset) -> FigureResult:

    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    late = spiral["late"]
    p0 = contact_pressures(init)
    p1 = late["pij"] if late else contact_pressures(final)
    after_label = (
        f"late: {late['t'].size} states, t = {late['t'][0]:.0f}..{late['t'][-1]:.0f}" if late else "end of the run"
    )
    lo = min(p0.min(), p1.min())
    hi = max(p0.max(), p1.max())
    bins = max(8, min(40, int(np.sqrt(min(p0.size, p1.size)) * 2)))
    x0, h0 = pdf(p0, bins=bins, log=True, range=(lo, hi))
    x1, h1 = pdf(p1, bins=bins, log=True, range=(lo, hi))
    fig, ax = _new(1, 2, size=(11.0, 4.8))
    ax[0, 0].loglog(x0[h0 > 0], h0[h0 > 0], "o-", color="C0", ms=4, label="t = 0")
    ax[0, 0].loglog(x1[h1 > 0], h1[h1 > 0], "s-", color="C3", ms=4, label=after_label)
    ax[0, 0].set_xlabel(r"$P_{ij} = r_{ij}\cdot F_{ij}$")
    ax[0, 0].set_ylabel("probability density")
    ax[0, 0].set_title("(a) distribution of the contact virials P_ij", fontsize=10)
    ax[0, 0].legend(fontsize=8)
    z0, m0, c0 = pressure_by_z(init)
    if late:
        zl, pl = late["z"].ravel().astype(int), late["pi"].ravel()
        z1 = np.unique(zl)
        m1 = np.array([pl[zl == k].mean() for k in z1])
    else:
        z1, m1, _ = pressure_by_z(final)
    ax[0, 1].plot(z0, m0, "o-", color="C0", label="t = 0")
    ax[0, 1].plot(z1, m1, "s-", color="C3", label=after_label)
    ax[0, 1].xaxis.get_major_locator().set_params(integer=True)
    ax[0, 1].set_xlabel("contacts z of the disk")
    ax[0, 1].set_ylabel(r"mean $P_i$")
    ax[0, 1].set_title("(b) mean particle pressure per z", fontsize=10)
    ax[0, 1].ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    ax[0, 1].legend(fontsize=8)
    png = _save(fig, out, 10)
    res = FigureResult(
        10,
        FIGURES[10][1],
        png,
        "(a) The distribution of P_ij = r_ij·F_ij at t = 0 and after the secondary instability: the final "
        "state has a longer tail; (b) the mean P_i of the particles with z contacts is higher for all z "
        "after the nonlinear dynamics.",
    )
    res.numbers = dict(
        mean0=float(p0.mean()),
        mean1=float(p1.mean()),
        q99_0=float(np.quantile(p0, 0.99)),
        q99_1=float(np.quantile(p1, 0.99)),
        max0=float(p0.max()),
        max1=float(p1.max()),
    )
    common = sorted(set(z0.tolist()) & set(z1.tolist()))
    higher = [z for z in common if m1[list(z1).index(z)] > m0[list(z0).index(z)]]
    res.measured = [
        f"P_ij: mean {_e(p0.mean(), 4)} → {_e(p1.mean(), 4)} ({_rel(p1.mean(), p0.mean()):+.1%}), 99th percentile "
        f"{_e(np.quantile(p0, 0.99), 4)} → {_e(np.quantile(p1, 0.99), 4)}, largest {_e(p0.max(), 4)} → "
        f"{_e(p1.max(), 4)} ({p0.size} contacts at t = 0; {p1.size} pooled from the {after_label}).",
        "Mean P_i per z (before → after): "
        + "; ".join(f"z={z}: {_e(m0[list(z0).index(z)], 3)} → {_e(m1[list(z1).index(z)], 3)}" for z in common)
        + ".",
        f"Higher after for {len(higher)} of {len(common)} contact numbers.",
    ]
    if len(higher) < len(common) or p1.max() <= p0.max():
        res.differences.append(
            "Fig. 10: the final state's P_ij tail and mean P_i per z are not uniformly higher than before; the "
            "paper's higher pressures come with the pressure increase of its fluidized N = 500 system, which this "
            "run does not show (Fig. 7)."
        )
    return res


# ================================================================ Fig. 11
def fig11(out, preset: Preset) -> FigureResult:

    a, init, final, spiral, damping, pairs, lam = _dyn(out)
    omega = np.sqrt(lam)
    eta_c = float(a["eta_c"])
    fig, ax = _new(1, 2, size=(11.5, 4.8))
    rows = []
    for k in range(int(a["n_damped"])):
        tr = _traj(out, damping_file(k))
        eta = float(tr.meta["eta_value"])
        s_pred = damped_growth(lam, eta)[0]
        try:
            f = fit_growth(tr.t, tr.msd)
            meas, err = f.omega_i, f.omega_i_err
        except ValueError:
            f, meas, err = None, float("nan"), float("nan")
        rows.append((eta, eta / eta_c, s_pred, meas, err))
        lab = f"η = {eta:.3g} ({eta / eta_c:.2f} η_c)" + (" paper's η₀" if abs(eta - preset.eta_paper) < 1e-12 else "")
        ax[0, 0].semilogy(tr.t, np.maximum(tr.msd, 1e-300), "-", lw=0.6, color=f"C{k}", label=lab)
    ax[0, 0].set_xlabel("t")
    ax[0, 0].set_ylabel("M(t)")
    ax[0, 0].set_title("(a) M(t) after the same kick, damping −mη v, −Iη ω", fontsize=10)
    for h in ax[0, 0].legend(fontsize=7, loc="lower right").get_lines():
        h.set_linewidth(2.0)
    allm = np.concatenate([_traj(out, damping_file(k)).msd for k in range(int(a["n_damped"]))])
    allm = allm[allm > 0]
    ax[0, 0].set_ylim(np.quantile(allm, 0.01) * 0.1, allm.max() * 10)
    etas = np.linspace(0, 1.15 * max(r[0] for r in rows), 300)
    ax[0, 1].plot(
        etas,
        damped_growth(lam * np.ones_like(etas), 0.0)[0] * 0 + np.array([damped_growth(lam, e)[0] for e in etas]),
        "-",
        color="k",
        lw=1.2,
        label="max Re s, s² + ηs + λ = 0",
    )
    ax[0, 1].plot(etas, omega.imag - etas / 2, ":", color="0.4", label="ω_i − η/2")
    r = np.array(rows)
    ax[0, 1].errorbar(
        r[:, 0],
        r[:, 3],
        yerr=r[:, 4],
        fmt="o",
        color="C3",
        ms=5,
        capsize=3,
        label="measured (fit of M, envelope exp(2 rate t))",
    )
    ax[0, 1].axhline(0, color="0.7", lw=0.6)
    ax[0, 1].axvline(eta_c, color="C2", ls="--", lw=0.9, label=f"η_c = Im λ/√Re λ = {eta_c:.3g}")
    ax[0, 1].axvline(omega.imag, color="C1", ls="-.", lw=0.9, label=f"η = ω_i = {omega.imag:.3g}")
    ax[0, 1].set_xlabel("damping rate η")
    ax[0, 1].set_ylabel("growth rate")
    ax[0, 1].set_title("(b) growth rate against damping", fontsize=10)
    ax[0, 1].legend(fontsize=7)
    png = _save(fig, out, 11)
    res = FigureResult(
        11,
        FIGURES[11][1],
        png,
        "Damping tames but does not kill the instability: for η₀ ≳ ω_i the exponential growth is "
        "suppressed, for η₀ < ω_i M(t) and P(t) behave as without damping (pair ω = 0.39006 ± 2.28e-5 i).",
    )
    lines = [
        f"Same state and kick as Fig. 6 (ω_i = {_e(omega.imag, 5)}); damping on translations and rotations alike, "
        f"so each mode obeys s² + ηs + λ = 0 exactly; growth stops at η_c = Im λ / √(Re λ) = {_e(eta_c, 4)} "
        f"({eta_c / omega.imag:.3f} ω_i).",
        "",
        "| η | η/η_c | predicted max Re s | measured | relative error |",
        "|---|---|---|---|---|",
    ]
    worst = 0.0
    for eta, rel_eta, sp_, m, e in rows:
        rel = _rel(m, sp_) if abs(sp_) > 0.05 * omega.imag else float("nan")
        if np.isfinite(rel):
            worst = max(worst, abs(rel))
        lines.append(
            f"| {_e(eta, 4)} | {rel_eta:.2f} | {sp_:.5e} | {_pm(m, e, 5)} | "
            + (f"{rel:+.2%}" if np.isfinite(rel) else "(rate ≈ 0)")
            + " |"
        )
    lines.append("")
    pe = [r_ for r_ in rows if abs(r_[0] - preset.eta_paper) < 1e-12]
    if pe:
        lines.append(
            f"The paper's η₀ = {preset.eta_paper:g} is {pe[0][1]:.2f} η_c for this pair: predicted rate "
            f"{pe[0][2]:.3e}, measured {_e(pe[0][3], 3)} ({'suppressed' if pe[0][2] < 0 else 'still growing'})."
        )
    res.measured = lines
    res.numbers = dict(eta_c=eta_c, worst_rel=worst, rows=[list(map(float, r_)) for r_ in rows])
    res.differences.append(
        f"Fig. 11: the paper puts the threshold at η₀ ≈ ω_i; the linear equation s² + ηs + λ = 0 puts it at "
        f"η_c = Im λ/√Re λ ≈ 2ω_i (here {eta_c / omega.imag:.3f} ω_i), and the runs follow the equation: between ω_i "
        "and 2ω_i the growth is slower but not suppressed."
    )
    return res
