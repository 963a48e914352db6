"""The paper's Figs. 1-12 from the files `granstab reproduce` writes (see
granstab.reproduce): each `figN(out, preset)` reads only those files,
measures the numbers the report quotes, draws DIR/figNN_*.png (matplotlib,
Agg canvas; pyplot and the global backend are not touched) and returns a
`FigureResult`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .reproduce import FIGURES, FILES, Preset, damping_file
from .spectrum import stored_threshold

DPI = 110


@dataclass
class FigureResult:
    number: int
    title: str
    png: str
    paper: str
    measured: list = field(default_factory=list)  # Markdown lines
    numbers: dict = field(default_factory=dict)
    differences: list = field(default_factory=list)  # what does not match the paper, and why


# ------------------------------------------------------------------ helpers
def _new(rows=1, cols=1, size=(7.0, 5.0), **kw):
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def _save(fig, out, number) -> str:
    path = os.path.join(out, FIGURES[number][0])
    fig.savefig(path, dpi=DPI)
    return path


def _run(out, key):
    from .storage import RunFile

    return RunFile(os.path.join(out, FILES[key])).read()


def _h5(path):
    import h5py

    return h5py.File(path, "r")


def _attrs(f) -> dict:
    out = {}
    for k, v in f.attrs.items():
        out[k] = v.item() if isinstance(v, np.generic) else (v.decode() if isinstance(v, bytes) else v)
    return out


def _e(x, digits=4) -> str:
    """A number for the report: fixed or scientific, `digits` significant."""
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    x = float(x)
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.{max(digits - 1 - int(math.floor(math.log10(abs(x)))), 0)}f}"
    return f"{x:.{digits - 1}e}"


def _pm(x, err, digits=4) -> str:
    return f"{_e(x, digits)} ± {_e(err, 2)}"


def _rel(a, b) -> float:
    return float(a / b - 1.0) if b else float("nan")


def _model_of_run(d):
    from .aqs import Scene

    return Scene.model_from_attrs(d["scene"])


def _read_group_state(g) -> dict:
    out = {k: g[k][()] for k in g.keys()}
    for k, v in g.attrs.items():
        out[k] = v.item() if isinstance(v, np.generic) else v
    return out


def _dyn(out):
    """The dynamics stage's file: attributes, states as packings, the pair."""
    from .storage import packing_from_state

    d = _run(out, "aqs_main")
    model = _model_of_run(d)
    with _h5(os.path.join(out, FILES["dynamics"])) as f:
        a = _attrs(f)
        init = packing_from_state(_read_group_state(f["initial"]), model)
        final = packing_from_state(_read_group_state(f["final"]), model)
        spiral = {k: f["spiral"][k][()] for k in f["spiral"].keys()}
        spiral["u"] = f["u"][()]
        spiral["late"] = {k: f["late"][k][()] for k in f["late"].keys()} if "late" in f else {}
        damping = f["damping"][()]
        pairs = f["pairs"][()]
    lam = complex(a["lam_re"], a["lam_im"])
    return a, init, final, spiral, damping, pairs, lam


def _traj(out, name):
    from .dynamics import Trajectory

    return Trajectory.load(os.path.join(out, name))


def _phases(tr):
    from .reproduce import phases

    ph = phases(tr.t, tr.msd)
    # the plateau level: median M between the plateau's start and the second instability's onset (or over
    # 3 / omega_i of the fit when there is none); growth_phases' median runs to the rise
    if np.isfinite(ph.t_plateau):
        stop = ph.t_second if np.isfinite(ph.t_second) else ph.t_plateau + 3.0 / abs(ph.growth.omega_i)
        w = (tr.t >= ph.t_plateau) & (tr.t <= stop)
        if w.any():
            ph = dataclasses.replace(ph, M_plateau=float(np.median(tr.msd[w])))
    return ph


def _vlines(ax, ts, labels=None):
    for k, t in enumerate(ts):
        if t is not None and np.isfinite(t):
            ax.axvline(t, color="k", ls="--", lw=0.9, alpha=0.8, label=None if labels is None else labels[k])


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
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Polygon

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
    from .analysis import fit_growth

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
def _running_mean(t, y, width):
    """Mean of y over [t - width/2, t + width/2] (NaNs skipped)."""
    ok = np.isfinite(y)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, y, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(n[hi] - n[lo], 1)


def fig7(out, preset: Preset) -> FigureResult:
    from .analysis import fit_growth
    from .reproduce import newton_file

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
    from .analysis import contact_number_distribution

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
    from .analysis import contact_pressures, pdf, pressure_by_z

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
    from .analysis import damped_growth, fit_growth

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


# ================================================================ Fig. 12
def fig12(out, preset: Preset) -> FigureResult:
    from .analysis import fit_growth

    with _h5(os.path.join(out, FILES["laws"])) as f:
        a = _attrs(f)
        laws = {g: {k: f[g][k][()] for k in f[g].keys()} for g in f.keys()}
    hs, ha = laws["harmonic_smooth"], laws["harmonic_abrupt"]
    if "hertz_smooth" in laws:
        rec = {"gamma": laws["hertz_smooth"]["gamma"], "n_pairs": laws["hertz_smooth"]["counts"]}
        hertz_src = "own AQS on this scene"
    else:
        rec = _run(out, "aqs_main")["records"]
        hertz_src = "main AQS run"
    fig, ax = _new(1, 2, size=(12.0, 4.8))
    a0 = ax[0, 0]
    a0.step(
        rec["gamma"],
        rec["n_pairs"],
        where="mid",
        color="0.5",
        lw=1.2,
        label=f"Hertz + Mindlin, smooth law (paper's model; {hertz_src})",
    )
    a0.step(hs["gamma"], hs["counts"], where="mid", color="C0", lw=1.6, label="harmonic + constant k_t, smooth law")
    a0.plot(ha["gamma"], ha["counts"], "x", color="C3", ms=5, label="harmonic + constant k_t, abrupt law (own AQS)")
    a0.plot(
        hs["gamma"], hs["on_same"], "+", color="C1", ms=7, label="abrupt law on the smooth law's states (same packing)"
    )
    a0.set_xlabel("strain γ")
    a0.set_ylabel("complex pairs of D")
    a0.set_title(f"(a) complex pairs along AQS; N = {a['n']}, μ = {a['mu']:g}", fontsize=10)
    a0.legend(fontsize=7, loc="upper left")
    a0.set_ylim(-0.5, max(rec["n_pairs"].max(), hs["counts"].max()) * 1.35 + 1)
    res = FigureResult(
        12,
        FIGURES[12][1],
        os.path.join(out, FIGURES[12][0]),
        "With a harmonic normal force, constant tangential stiffness and the smooth Coulomb law (μ = 10, "
        "N = 500) complex pairs still appear in AQS and the Newtonian dynamics grows exponentially; "
        "with the abrupt law the oscillatory instability disappears.",
    )
    fit_line = "no complex pair in the harmonic smooth run: no kick."
    nums = {}
    if "kick_step" in a:
        lam = complex(a["lam_re"], a["lam_im"])
        om = np.sqrt(lam)
        tr = _traj(out, FILES["harmonic"])
        try:
            fm = fit_growth(tr.t, tr.msd)
        except ValueError:
            fm = None
        a1 = ax[0, 1]
        a1.semilogy(tr.t, np.maximum(tr.msd, 1e-300), "-", lw=0.6, color="C0", label="M(t), harmonic + smooth")
        tt = np.linspace(0, tr.t[-1], 200)
        if fm is not None:
            a1.semilogy(tt, fm.envelope(tt), "--", color="C3", label=f"fit ω_i = {fm.omega_i:.4g}")
            a1.semilogy(tt, np.exp(fm.intercept + 2 * om.imag * tt), ":", color="k", label=f"Im √λ = {om.imag:.4g}")
        pos = tr.msd[tr.msd > 0]
        a1.set_ylim(pos.min() * 0.3, pos.max() * 30)
        a1.set_xlabel("t")
        a1.set_ylabel("M(t)")
        a1.legend(fontsize=8, loc="upper left")
        a1.set_title(f"(b) Newtonian dynamics after a kick (AQS step {a['kick_step']})", fontsize=10)
        head = f"Kick of the harmonic model's dominant pair (step {a['kick_step']}, γ = {_e(a['kick_gamma'], 4)}): "
        if fm is not None:
            fit_line = head + (
                f"M grows at ω_i = {_pm(fm.omega_i, fm.omega_i_err, 5)} (Im √λ = {_e(om.imag, 5)}, "
                f"{_rel(fm.omega_i, om.imag):+.2%})."
            )
        else:
            fit_line = head + f"no straight stretch in log M to fit (Im √λ = {_e(om.imag, 5)})."
        nums.update(harmonic_fit=fm.omega_i if fm else float("nan"), harmonic_omega_i=float(om.imag))
    else:
        ax[0, 1].text(0.5, 0.5, "no complex pair: no kick", ha="center", transform=ax[0, 1].transAxes)
    _save(fig, out, 12)

    def first(g, c):
        k = np.flatnonzero(np.asarray(c) > 0)
        return float(g[k[0]]) if k.size else float("nan")

    nums.update(
        hertz_steps=int(np.count_nonzero(rec["n_pairs"])),
        harmonic_steps=int(np.count_nonzero(hs["counts"])),
        abrupt_steps=int(np.count_nonzero(ha["counts"])),
        same_steps=int(np.count_nonzero(hs["on_same"])),
        abrupt_im=float(ha["im_rel"].max()),
        same_im=float(hs["im_rel"].max()),
        steps=int(hs["counts"].size),
    )
    res.numbers = nums
    res.measured = [
        f"Scene N = {a['n']}, φ = {a['phi']}, seed {a['seed']}, μ = {a['mu']:g}, {hs['counts'].size} strains up to "
        f"{a['gamma_max']:g} (Hertz + Mindlin counts: {hertz_src}); the harmonic runs prepare their own frictionless "
        "packing with the harmonic normal force.",
        f"Hertz + Mindlin, smooth: pairs at {nums['hertz_steps']} of {rec['n_pairs'].size} strains (max "
        f"{int(rec['n_pairs'].max())}, first at γ = {_e(first(rec['gamma'], rec['n_pairs']), 4)}).",
        f"Harmonic + constant k_t, smooth: pairs at {nums['harmonic_steps']} of {hs['counts'].size} strains (max "
        f"{int(hs['counts'].max())}, first at γ = {_e(first(hs['gamma'], hs['counts']), 4)}).",
        f"Harmonic + constant k_t, abrupt (own AQS path): pairs at {nums['abrupt_steps']} strains; largest "
        f"|Im λ|/max|λ| = {nums['abrupt_im']:.1e}. Abrupt law on the smooth law's states (same positions and "
        f"histories): pairs at {nums['same_steps']} strains, largest |Im λ|/max|λ| = {nums['same_im']:.1e} "
        "(rounding level; threshold 1e-9 of ||D|| scaled).",
        fit_line,
    ]
    if nums["abrupt_steps"] or nums["same_steps"]:
        res.differences.append(
            "Fig. 12: the abrupt law shows complex pairs at some strains. With the exact turning of the tangent "
            "(docs/physics.md §4) its stiffness matrix has an antisymmetric part of order |F_t|/r, absent from the paper's "
            "linearization."
        )
    return res


ALL = [fig1, fig2, fig3, fig4, fig5, fig6, fig7, fig8, fig9, fig10, fig11, fig12]
