"""Fig. 12: the complex pairs and the growth under the other contact laws."""

from __future__ import annotations

import os

import numpy as np

from ...analysis import fit_growth
from ..presets import FIGURES, FILES, Preset
from .common import FigureResult, _attrs, _e, _h5, _new, _pm, _rel, _run, _save, _traj


# ================================================================ Fig. 12
def fig12(out, preset: Preset) -> FigureResult:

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
