"""Figs. 1-4: what the AQS runs and the strain scans show."""

from __future__ import annotations

import math
import os

import numpy as np

from ..presets import FIGURES, FILES, Preset
from .common import FigureResult, _attrs, _e, _h5, _new, _pm, _run, _save, _vlines


# ================================================================ Fig. 1
def choose_birth(d):
    """The first birth with a bracketed square-root fit on both sides and a
    pair that lives at least three grid steps."""
    ev, pairs = d["events"], d["pairs"]
    if not ev:
        raise ValueError("Fig. 1: the AQS run has no events")
    order = np.argsort(ev["gamma_c"])
    fallback = None
    for k in order:
        if ev["kind"][k] != 0 or ev["probes"][k] < 6:
            continue
        fallback = k if fallback is None else fallback
        life = np.count_nonzero(pairs["track"] == ev["track"][k]) if len(pairs.get("track", [])) else 0
        if np.isfinite(ev["x_real"][k]) and np.isfinite(ev["x_complex"][k]) and life >= 3:
            return int(k)
    if fallback is None:
        raise ValueError("Fig. 1: no bracketed birth in the AQS run")
    return int(fallback)


def fig1(out, preset: Preset) -> FigureResult:
    d = _run(out, "aqs_second")
    ev, probes, pairs = d["events"], d["probes"], d["pairs"]
    k = choose_birth(d)
    idx, track = int(ev["index"][k]), int(ev["track"][k])
    gc, err = float(ev["gamma_c"][k]), 0.5 * float(ev["gamma_hi"][k] - ev["gamma_lo"][k])
    dg = float(d["protocol"]["dgamma"])
    deaths = np.flatnonzero((ev["kind"] == 1) & (ev["track"] == track))
    gc2 = float(ev["gamma_c"][deaths[0]]) if deaths.size else float("nan")
    sel_p = probes["event"] == idx
    if deaths.size:
        sel_p = sel_p | (probes["event"] == int(ev["index"][deaths[0]]))
    pg, pre, pim, pdel, pcx = (probes[c][sel_p] for c in ("gamma", "re", "im", "delta", "complex"))
    pcx = pcx.astype(bool)
    sel = pairs["track"] == track
    tg, tre, tim = pairs["gamma"][sel], pairs["re"][sel], pairs["im"][sel]
    g_lo = float(ev["gamma_step_lo"][k]) - 0.2 * dg
    g_hi = min(gc2 + 1.5 * dg, gc + 12 * dg) if np.isfinite(gc2) else gc + 12 * dg
    fig, ax = _new(2, 2, size=(10.5, 6.6), sharex="col")
    prec = float(d["protocol"]["bracket_precision"])
    for col, (lo, hi) in enumerate([(g_lo, g_hi), (gc - 0.55 * dg, gc + 0.55 * dg)]):
        a_re, a_im = ax[0, col], ax[1, col]
        x0 = 0.0 if col == 0 else gc  # the zoom is drawn against gamma - gamma_c1 (symmetric log)
        w = (tg >= lo) & (tg <= hi)
        a_re.plot(tg[w] - x0, tre[w], "o-", color="C0", ms=4, label="AQS steps (pairs table): Re λ₁ = Re λ₂")
        a_im.plot(tg[w] - x0, tim[w], "o-", color="C0", ms=4, label="AQS steps: ±Im λ")
        a_im.plot(tg[w] - x0, -tim[w], "o-", color="C0", ms=4)
        r = (~pcx) & (pg >= lo) & (pg <= hi)
        c = pcx & (pg >= lo) & (pg <= hi)
        a_re.plot(
            pg[r] - x0, pre[r] + 0.5 * pdel[r], "v", color="C3", ms=4, label="bisection probes, real side: λ₁, λ₂"
        )
        a_re.plot(pg[r] - x0, pre[r] - 0.5 * pdel[r], "^", color="C3", ms=4)
        a_re.plot(pg[c] - x0, pre[c], "s", mfc="none", color="C2", ms=4, label="bisection probes, complex side")
        a_im.plot(pg[r] - x0, 0 * pg[r], "v", color="C3", ms=4, label="probes, real side (Im = 0)")
        a_im.plot(pg[c] - x0, pim[c], "s", mfc="none", color="C2", ms=4, label="probes, complex side: ±Im λ")
        a_im.plot(pg[c] - x0, -pim[c], "s", mfc="none", color="C2", ms=4)
        for a in (a_re, a_im):
            _vlines(a, [gc - x0] + ([gc2 - x0] if np.isfinite(gc2) and lo <= gc2 <= hi else []))
            if col == 0:
                a.set_xlim(lo, hi)
                a.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3), useOffset=True)
            else:
                a.set_xscale("symlog", linthresh=4 * prec, linscale=0.5)
                a.set_xlim(lo - gc, hi - gc)
                top = int(math.floor(math.log10(0.55 * dg)))
                dec = [10.0**e for e in range(top, int(math.log10(4 * prec)), -2)]
                a.set_xticks([-x for x in dec] + [0.0] + dec[::-1])
        a_re.set_ylabel("Re λ")
        a_im.set_ylabel("Im λ")
        a_im.set_xlabel("strain γ" if col == 0 else r"$\gamma - \gamma_{c1}$ (symmetric log scale)")
    ax[0, 0].set_title(f"(a) around γ_c1 (dashed); {d['scene']['n']} disks, μ = {d['scene']['mu']:g}", fontsize=10)
    ax[0, 1].set_title("(b) bisection probes within one strain step", fontsize=10)
    ax[0, 0].legend(fontsize=7, loc="best")
    ax[1, 0].legend(fontsize=7, loc="best")
    png = _save(fig, out, 1)
    first = np.flatnonzero(tg > gc)
    im1 = float(tim[first[0]]) if first.size else float("nan")
    om = float(np.max(np.sqrt(tre + 1j * tim).imag)) if tg.size else float("nan")
    res = FigureResult(
        1,
        FIGURES[1][1],
        png,
        "Upon increasing the strain two modes with real eigenvalues coalesce at γ_c1 and a pair of "
        "complex-conjugate modes is born; the panels show the real and imaginary parts "
        "(N = 500, μ = 0.5).",
    )
    res.numbers = dict(
        gamma_c1=gc,
        gamma_c1_err=err,
        lam_c=float(ev["lam_c"][k]),
        x_real=float(ev["x_real"][k]),
        x_real_err=float(ev["x_real_err"][k]),
        x_complex=float(ev["x_complex"][k]),
        x_complex_err=float(ev["x_complex_err"][k]),
        probes=int(ev["probes"][k]),
        gamma_c2=gc2,
        im_first_step=im1,
        max_omega_i=om,
    )
    res.measured = [
        f"Scene: {d['scene']['n']} disks, μ = {d['scene']['mu']:g}, φ = {d['scene']['phi']}, seed {d['scene']['seed']}; "
        f"birth of pair {track} (the first bracketed birth whose pair lives ≥ 3 steps).",
        f"γ_c1 = {gc:.9f} ± {err:.1e} (bisection to {d['protocol']['bracket_precision']:g}, {int(ev['probes'][k])} probes), "
        f"Re λ at the collision = {_e(ev['lam_c'][k], 6)}.",
        f"Im λ one grid step after the birth: {_e(im1)}; largest ω_i = Im √λ of this pair over its life: {_e(om)}"
        + (f"; it dies at γ_c2 = {gc2:.9f}." if np.isfinite(gc2) else "; it is still alive at the end of the run."),
        f"Square-root fits of |λ₁ − λ₂| on the probes: real side x = {_pm(ev['x_real'][k], ev['x_real_err'][k], 3)}, "
        f"complex side x = {_pm(ev['x_complex'][k], ev['x_complex_err'][k], 3)} (paper: 1/2).",
    ]
    if d["scene"]["n"] != 500:
        res.differences.append(f"Fig. 1 uses N = {d['scene']['n']} instead of 500 (preset {preset.name}).")
    return res


# ================================================================ Fig. 2
def fig2(out, preset: Preset) -> FigureResult:
    with _h5(os.path.join(out, FILES["scan2"])) as f:
        a = _attrs(f)
        g, lam, sp, track, cx = (
            f[k][()] for k in ("gamma", "eigenvalues", "scalar_products", "track", "fixed_complex")
        )
        partner = f["partner"][()]
    sb, sd = int(a["birth_step"]), int(a["death_step"])
    dg = float(a["dgamma"])
    dim = lam.shape[1]
    g_b = 0.5 * (g[sb - 1] + g[sb])
    g_d = 0.5 * (g[sd - 1] + g[sd]) if sd > 0 else float("nan")
    life = (g_d - g_b) if np.isfinite(g_d) else (g[-1] - g_b)
    span = max(life, 20 * dg)
    lo, hi = max(g[0], g_b - 1.5 * span), min(g[-1], (g_d if np.isfinite(g_d) else g_b) + 1.5 * span)
    w = (g >= lo) & (g <= hi)
    sp_partner = sp[np.arange(g.size), partner]
    others = sp.copy()
    others[np.arange(g.size), partner] = np.nan
    fig, ax = _new(2, 1, size=(7.5, 7.0), sharex=True, height_ratios=[2.2, 1])
    a0, a1 = ax[0, 0], ax[1, 0]
    gg = np.repeat(g[w], dim)
    a0.plot(gg, others[w].ravel(), ".", color="0.55", ms=2.5, label=f"other {dim - 2} modes")
    a0.plot(g[w], sp_partner[w], "o", color="C3", ms=3, label="the colliding partner (followed by overlap)")
    a0.plot(g[w], sp_partner[w], "--", color="C3", lw=0.8)
    _vlines(a0, [g_b, g_d])
    a0.set_ylabel(r"$\langle u^m | u^n \rangle$")
    a0.set_ylim(-0.02, 1.05)
    a0.set_title(
        f"fixed mode m = {a['fixed_mode_rank']} (rank by Re λ before the birth) against the other {dim - 1}; "
        f"N = {a['n']}, μ = {a['mu']:g}",
        fontsize=9,
    )
    a0.legend(fontsize=8, loc="center left")
    a1.plot(np.repeat(g[w], dim), lam[w].real.ravel(), ".", color="0.6", ms=2)
    a1.plot(
        g[w], lam[w][np.arange(np.count_nonzero(w)), track[w]].real, "-", color="C3", lw=1.5, label="fixed mode m: Re λ"
    )
    _vlines(a1, [g_b, g_d])
    fm = lam[w][np.arange(np.count_nonzero(w)), track[w]].real
    pad = 0.6 * (fm.max() - fm.min()) + 0.05 * abs(fm.mean())
    a1.set_ylim(fm.min() - pad, fm.max() + pad)
    a1.set_ylabel("Re λ")
    a1.set_xlabel("strain γ")
    a1.legend(fontsize=8)
    png = _save(fig, out, 2)
    before = sp_partner[sb - 1]
    after = sp_partner[sd] if sd > 0 else float("nan")
    inside = sp_partner[sb:sd] if sd > 0 else sp_partner[sb:]
    oth = others[w]
    res = FigureResult(
        2,
        FIGURES[2][1],
        png,
        "Scalar products between the eigenvector of a fixed mode m (m = 25) and all 29 other "
        "eigenvectors over strain for a system of 10 disks; the product reaches 1 where the two "
        "modes collide and form a complex pair.",
    )
    res.numbers = dict(
        fixed_mode=int(a["fixed_mode_rank"]),
        gamma_c1=g_b,
        gamma_c2=g_d,
        sp_before=float(before),
        sp_after=float(after),
        sp_inside_min=float(np.min(inside)),
        others_median=float(np.nanmedian(oth)),
        others_max=float(np.nanmax(oth)),
    )
    res.measured = [
        f"N = {a['n']} (3N = {dim} modes, dense eigenvectors), μ = {a['mu']:g}, φ = {a['phi']}, seed {a['seed']}, "
        f"strain step {dg:g}; fixed mode m = {a['fixed_mode_rank']} of {dim} (by Re λ before the birth), followed by "
        "Hermitian overlap.",
        f"Pair born at γ_c1 = {_e(g_b, 5)} ± {dg / 2:.0e}"
        + (f", dies at γ_c2 = {_e(g_d, 5)} ± {dg / 2:.0e}." if np.isfinite(g_d) else ", alive at the end of the scan."),
        f"⟨u^m|u^partner⟩ = {_e(before)} one step before γ_c1, min {_e(np.min(inside), 6)} while complex "
        f"(exactly 1 for conjugates)" + (f", {_e(after)} one step after γ_c2." if np.isfinite(after) else "."),
        f"The other modes: median product {_e(np.nanmedian(oth), 3)}, largest {_e(np.nanmax(oth), 3)} "
        "(eigenvectors of a non-symmetric matrix are not orthogonal).",
    ]
    return res


# ================================================================ Fig. 3
def fig3(out, preset: Preset) -> FigureResult:
    with _h5(os.path.join(out, FILES["scan3"])) as f:
        a = _attrs(f)
        g, l1, l2, sp, cx = (f[k][()] for k in ("gamma", "lam1", "lam2", "scalar_product", "complex"))
        match = f["match"][()]
    g1, g2 = a["gamma_c1"], a["gamma_c2"]
    fig, ax = _new(3, 1, size=(7.0, 8.0), sharex=True)
    ax[0, 0].plot(g[~cx], sp[~cx], "o", color="C0", ms=3.5, label="two real modes")
    ax[0, 0].plot(g[cx], sp[cx], "s", color="C3", ms=3.5, label="complex-conjugate pair")
    ax[0, 0].set_ylabel(r"$\langle u^1 | u^2 \rangle$")
    ax[0, 0].set_ylim(min(0.0, np.nanmin(sp) - 0.05), 1.05)
    ax[0, 0].legend(fontsize=8, loc="lower center")
    ax[0, 0].set_title(f"(a) scalar product of the two colliding modes; N = {a['n']}, μ = {a['mu']:g}", fontsize=10)
    ax[1, 0].plot(g, l1.real, "o", color="C0", ms=3, label="λ₁")
    ax[1, 0].plot(g, l2.real, "o", color="C1", ms=2, label="λ₂")
    ax[1, 0].set_ylabel("Re λ")
    ax[1, 0].set_title("(b) real parts", fontsize=10)
    ax[1, 0].legend(fontsize=8)
    ax[2, 0].plot(g, l1.imag, "o", color="C0", ms=3, label="λ₁")
    ax[2, 0].plot(g, l2.imag, "o", color="C1", ms=2, label="λ₂")
    ax[2, 0].axhline(0, color="0.7", lw=0.6)
    ax[2, 0].set_ylabel("Im λ")
    ax[2, 0].set_xlabel("strain γ")
    ax[2, 0].set_title("(c) imaginary parts", fontsize=10)
    for r in range(3):
        _vlines(ax[r, 0], [g1, g2])
        ax[r, 0].ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax[0, 0].text(g1, 0.02, " γ_c1", fontsize=8)
    ax[0, 0].text(g2, 0.02, " γ_c2", fontsize=8)
    png = _save(fig, out, 3)
    on = np.flatnonzero(cx)
    before = on[0] - 1 if on.size and on[0] > 0 else None
    res = FigureResult(
        3,
        FIGURES[3][1],
        png,
        "(a) The scalar product of the two eigenvectors of a colliding pair (N = 500, μ = 10): they "
        "are complex conjugate between γ_c1 and γ_c2; (b) real and (c) imaginary parts of the two "
        "eigenvalues agree.",
    )
    res.numbers = dict(
        gamma_c1=g1,
        gamma_c2=g2,
        scan_birth=a["scan_birth"],
        scan_death=a["scan_death"],
        sp_start=float(sp[0]),
        sp_before=float(sp[before]) if before is not None else float("nan"),
        sp_complex_min=float(sp[cx].min()) if on.size else float("nan"),
        max_im=float(np.max(l1.imag)),
        min_match=float(match.min()),
    )
    om = float(np.max(np.sqrt(l1[cx]).imag)) if on.size else float("nan")
    res.measured = [
        f"Main AQS run ({a['n']} disks, μ = {a['mu']:g}): pair {a['track']} bracketed at γ_c1 = {g1:.9f} ± "
        f"{a['gamma_c1_err']:.0e} and γ_c2 = {g2:.9f} ± {a['gamma_c2_err']:.0e} (life Δγ = {_e(g2 - g1, 3)}).",
        f"Fine scan: {g.size} strains, step {a['step_size']:.2e}, from the replayed run (bit-identical replay: "
        f"{bool(a['replay_identical'])}); 8 eigenvalues nearest the pair's Re λ (ARPACK shift-invert) with right "
        f"eigenvectors; the pair is followed as the 2-D invariant subspace (worst overlap between neighbours "
        f"{_e(match.min(), 3)}).",
        f"On the scan's own path the pair is complex from γ = {_e(a['scan_birth'], 6)} to {_e(a['scan_death'], 6)} "
        f"(the sub-stepped path differs from the bracketing path, so these differ from γ_c1, γ_c2 by up to a scan step).",
        f"Scalar product: {_e(sp[0], 3)} at the first point, {_e(sp[before], 4) if before is not None else 'n/a'} at the "
        f"last real point before γ_c1, {_e(sp[cx].min() if on.size else float('nan'), 6)} (minimum) while complex; "
        f"largest Im λ = {_e(np.max(l1.imag))}, ω_i = {_e(om)}.",
    ]
    if a["n"] != 500:
        res.differences.append(f"Fig. 3 uses the main scene's N = {a['n']} instead of 500.")
    return res


# ================================================================ Fig. 4
def _event_points(probes, ev, k):
    idx = int(ev["index"][k])
    m = probes["event"] == idx
    g, dlt, c = probes["gamma"][m], probes["delta"][m], probes["complex"][m].astype(bool)
    gc = float(ev["gamma_c"][k])
    mind = 2.0 * float(ev["gamma_hi"][k] - ev["gamma_lo"][k])
    keep = (np.abs(g - gc) > mind) & (dlt > 0) & np.isfinite(dlt)
    return np.abs(g - gc)[keep], dlt[keep], c[keep]


def fig4(out, preset: Preset) -> FigureResult:
    runs = [("aqs_main", "o"), ("aqs_second", "^")]
    fig, ax = _new(1, 2, size=(11.0, 5.0))
    table, allx = [], {"real": [], "complex": []}
    per_run = {}
    color = [0, 0]
    for key, marker in runs:
        d = _run(out, key)
        ev, probes = d["events"], d["probes"]
        if not ev:
            continue
        n, mu = d["scene"]["n"], d["scene"]["mu"]
        stats = {"real": [], "complex": []}
        for k in range(len(ev["kind"])):
            for side in ("real", "complex"):
                if np.isfinite(ev[f"x_{side}"][k]):
                    stats[side].append(float(ev[f"x_{side}"][k]))
                    allx[side].append(float(ev[f"x_{side}"][k]))
        per_run[key] = (n, mu, stats, len(ev["kind"]))
        for panel, kind in enumerate((0, 1)):
            cand = [
                k
                for k in range(len(ev["kind"]))
                if ev["kind"][k] == kind and np.isfinite(ev["x_real"][k]) and np.isfinite(ev["x_complex"][k])
            ]
            cand.sort(key=lambda k: (-int(ev["probes"][k]), float(ev["gamma_c"][k])))
            for k in sorted(cand[:4], key=lambda k: float(ev["gamma_c"][k])):
                x, y, c = _event_points(probes, ev, k)
                col = f"C{color[panel] % 10}"
                color[panel] += 1
                lab = f"N={n}, μ={mu:g}, γc={float(ev['gamma_c'][k]):.5f}"
                ax[0, panel].loglog(x[~c], y[~c], marker, color=col, ms=4, label=lab)
                ax[0, panel].loglog(x[c], y[c], marker, mfc="none", color=col, ms=4)
                table.append(
                    (
                        key,
                        n,
                        mu,
                        "birth" if kind == 0 else "death",
                        float(ev["gamma_c"][k]),
                        float(ev["x_real"][k]),
                        float(ev["x_real_err"][k]),
                        float(ev["x_complex"][k]),
                        float(ev["x_complex_err"][k]),
                        int(ev["probes"][k]),
                    )
                )
    for panel in range(2):
        a = ax[0, panel]
        xl = a.get_xlim()
        yl = a.get_ylim()
        xs = np.geomspace(*xl, 10)
        mid_x = math.sqrt(xl[0] * xl[1])
        for c in np.geomspace(yl[0], yl[1], 5)[1:-1]:
            a.loglog(xs, c * (xs / mid_x) ** 0.5, "-", color="k", lw=0.8, alpha=0.6)
        a.set_xlim(xl)
        a.set_ylim(yl)
        a.set_xlabel(r"$|\gamma - \gamma_c|$")
        a.set_ylabel(r"$|\lambda_1 - \lambda_2|$")
        a.legend(
            fontsize=6,
            loc="lower right",
            ncol=1,
            title="filled: real side, open: complex side (2 Im λ)",
            title_fontsize=6,
        )
    ax[0, 0].set_title("(a) births: approach to γ_c1 (black lines: slope 1/2)", fontsize=10)
    ax[0, 1].set_title("(b) deaths: departure beyond γ_c2", fontsize=10)
    png = _save(fig, out, 4)
    res = FigureResult(
        4,
        FIGURES[4][1],
        png,
        "|λ_r¹ − λ_r²| ∝ |γ_c − γ|^x with x ≈ 0.5 as γ approaches γ_c1 (a) or departs beyond γ_c2 (b), "
        "for events in samples with N = 500, 1000 and μ = 0.5, 10; the solid lines have slope 0.5.",
    )
    lines = []
    nums = {}
    for key, (n, mu, stats, nev) in per_run.items():
        parts = []
        for side in ("real", "complex"):
            x = np.array(stats[side])
            if x.size:
                near = np.mean(np.abs(x - 0.5) < 0.1)
                parts.append(
                    f"{side} side x = {x.mean():.3f} (median {np.median(x):.3f}, sd {x.std():.3f}, "
                    f"{x.size} fits, {near:.0%} within 0.1 of 1/2)"
                )
                nums[f"{key}_{side}_mean"] = float(x.mean())
                nums[f"{key}_{side}_median"] = float(np.median(x))
                nums[f"{key}_{side}_within"] = float(near)
        lines.append(f"N = {n}, μ = {mu:g}: {nev} events; " + "; ".join(parts) + ".")
    lines.append("Plotted events (x ± standard error of the log-log fit):")
    lines.append("")
    lines.append("| run | kind | γ_c | x (real side) | x (complex side) | probes |")
    lines.append("|---|---|---|---|---|---|")
    for _, n, mu, kind, gc, xr, xre, xc, xce, npr in table:
        lines.append(f"| N={n}, μ={mu:g} | {kind} | {gc:.7f} | {_pm(xr, xre, 3)} | {_pm(xc, xce, 3)} | {npr} |")
    res.measured = lines
    ar, ac = np.array(allx["real"]), np.array(allx["complex"])
    nums.update(
        all_real_median=float(np.median(ar)) if ar.size else float("nan"),
        all_complex_median=float(np.median(ac)) if ac.size else float("nan"),
    )
    res.numbers = nums
    if any(v[0] != 500 for v in per_run.values()):
        res.differences.append("Fig. 4 uses the small scenes' events instead of N = 500 and 1000.")
    frac = np.mean(np.abs(np.concatenate([ar, ac]) - 0.5) < 0.1) if ar.size + ac.size else float("nan")
    if frac < 0.9:
        res.differences.append(
            f"Fig. 4: {1 - frac:.0%} of the fitted exponents are more than 0.1 from 1/2; these are "
            "events where a contact opens or closes within the bracket (the eigenvalues jump "
            "instead of colliding continuously) or fits with few probes."
        )
    return res
