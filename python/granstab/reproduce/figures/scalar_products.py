"""Fig. 2: the scalar products of a fixed mode's eigenvector with all the
others along the dense N = 10 scan (stages.scans)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ...storage import open_file, read_attrs
from ..claims import compare
from ..presets import FILES, Preset
from .common import Description, new_figure, save_figure, vlines

PAPER = (
    "Scalar products between the eigenvector of a fixed mode m (m = 25) and all 29 other "
    "eigenvectors over strain for a system of 10 disks; the product reaches 1 where the two "
    "modes collide and form a complex pair."
)
CONJUGATE = 1e-9  # |<u|u*>| of a complex pair is 1 to rounding: within this
ORTHOGONAL = 1e-9  # a product below this would be orthogonality


@dataclass(frozen=True)
class ScalarProductNumbers:
    fixed_mode: int
    gamma_c1: float
    gamma_c2: float
    sp_before: float
    sp_after: float
    sp_inside_min: float
    others_median: float
    others_max: float


@dataclass(frozen=True)
class ScalarProducts:
    numbers: ScalarProductNumbers
    attrs: dict
    gamma: np.ndarray
    eigenvalues: np.ndarray
    track: np.ndarray
    sp_partner: np.ndarray  # the fixed mode with its colliding partner
    others: np.ndarray  # with every other mode (nan at the partner)
    window: np.ndarray  # the strains drawn


def measure(out, preset: Preset) -> ScalarProducts:
    with open_file(os.path.join(out, FILES["scan2"])) as f:
        a = read_attrs(f)
        g, lam, sp, track = (f[k][()] for k in ("gamma", "eigenvalues", "scalar_products", "track"))
        partner = f["partner"][()]
    sb, sd = int(a["birth_step"]), int(a["death_step"])
    dg = float(a["dgamma"])
    g_b = 0.5 * (g[sb - 1] + g[sb])
    g_d = 0.5 * (g[sd - 1] + g[sd]) if sd > 0 else float("nan")
    life = (g_d - g_b) if np.isfinite(g_d) else (g[-1] - g_b)
    span = max(life, 20 * dg)
    lo, hi = max(g[0], g_b - 1.5 * span), min(g[-1], (g_d if np.isfinite(g_d) else g_b) + 1.5 * span)
    w = (g >= lo) & (g <= hi)
    sp_partner = sp[np.arange(g.size), partner]
    others = sp.copy()
    others[np.arange(g.size), partner] = np.nan
    inside = sp_partner[sb:sd] if sd > 0 else sp_partner[sb:]
    oth = others[w]
    numbers = ScalarProductNumbers(
        fixed_mode=int(a["fixed_mode_rank"]),
        gamma_c1=g_b,
        gamma_c2=g_d,
        sp_before=float(sp_partner[sb - 1]),
        sp_after=float(sp_partner[sd] if sd > 0 else float("nan")),
        sp_inside_min=float(np.min(inside)),
        others_median=float(np.nanmedian(oth)),
        others_max=float(np.nanmax(oth)),
    )
    return ScalarProducts(numbers, a, g, lam, track, sp_partner, others, w)


def draw(m: ScalarProducts, out) -> str:
    a, g, w, lam, dim = m.attrs, m.gamma, m.window, m.eigenvalues, m.eigenvalues.shape[1]
    g_b, g_d = m.numbers.gamma_c1, m.numbers.gamma_c2
    fig, ax = new_figure(2, 1, size=(7.5, 7.0), sharex=True, height_ratios=[2.2, 1])
    a0, a1 = ax[0, 0], ax[1, 0]
    a0.plot(np.repeat(g[w], dim), m.others[w].ravel(), ".", color="0.55", ms=2.5, label=f"other {dim - 2} modes")
    a0.plot(g[w], m.sp_partner[w], "o", color="C3", ms=3, label="the colliding partner (followed by overlap)")
    a0.plot(g[w], m.sp_partner[w], "--", color="C3", lw=0.8)
    vlines(a0, [g_b, g_d])
    a0.set_ylabel(r"$\langle u^m | u^n \rangle$")
    a0.set_ylim(-0.02, 1.05)
    a0.set_title(
        f"fixed mode m = {a['fixed_mode_rank']} (rank by Re λ before the birth) against the other {dim - 1}; "
        f"N = {a['n']}, μ = {a['mu']:g}",
        fontsize=9,
    )
    a0.legend(fontsize=8, loc="center left")
    a1.plot(np.repeat(g[w], dim), lam[w].real.ravel(), ".", color="0.6", ms=2)
    fm = lam[w][np.arange(np.count_nonzero(w)), m.track[w]].real
    a1.plot(g[w], fm, "-", color="C3", lw=1.5, label="fixed mode m: Re λ")
    vlines(a1, [g_b, g_d])
    pad = 0.6 * (fm.max() - fm.min()) + 0.05 * abs(fm.mean())
    a1.set_ylim(fm.min() - pad, fm.max() + pad)
    a1.set_ylabel("Re λ")
    a1.set_xlabel("strain γ")
    a1.legend(fontsize=8)
    return save_figure(fig, out, 2)


def _partner_claim(key: str, value: float, where: str, others_max: float, meaning: str):
    """The partner's product one step outside the pair's life against every other mode's largest."""
    return compare(
        key,
        ">",
        "others_max",
        f"⟨u^m|u^partner⟩ = {{{key}:.4f}} one step {where}, above every other mode's (largest {{others_max:.3f}}): "
        f"{meaning}.",
        f"⟨u^m|u^partner⟩ = {{{key}:.4f}} one step {where}, not above every other mode's (largest {{others_max:.3f}}).",
        when_missing=f"No strain one step {where} on the scan.",
        others_max=others_max,
        **{key: value},
    )


def describe(m: ScalarProducts, preset: Preset) -> Description:
    a, n, dim = m.attrs, m.numbers, m.eigenvalues.shape[1]
    dg = float(a["dgamma"])
    measured = [
        f"N = {a['n']} (3N = {dim} modes, dense eigenvectors), μ = {a['mu']:g}, φ = {a['phi']}, seed {a['seed']}, "
        f"strain step {dg:g}; fixed mode m = {a['fixed_mode_rank']} of {dim} (by Re λ before the birth), followed by "
        "Hermitian overlap.",
        compare(
            "gamma_c2",
            ">",
            "gamma_c1",
            f"Pair born at γ_c1 = {{gamma_c1:.5f}} ± {dg / 2:.0e}, dies at γ_c2 = {{gamma_c2:.5f}} ± {dg / 2:.0e}.",
            f"Pair born at γ_c1 = {{gamma_c1:.5f}} ± {dg / 2:.0e}; its death at {{gamma_c2:.5f}} is not after it.",
            when_missing=f"Pair born at γ_c1 = {{gamma_c1:.5f}} ± {dg / 2:.0e}, alive at the end of the scan.",
            gamma_c1=n.gamma_c1,
            gamma_c2=n.gamma_c2,
        ),
        _partner_claim(
            "sp_before", n.sp_before, "before γ_c1", n.others_max, "the two modes align before they collide"
        ),
        compare(
            "sp_inside_min",
            "near",
            "one",
            "While complex the product is 1 to {conjugate:.0e} (smallest {sp_inside_min:.12f}), as for a "
            "conjugate pair: the paper's product reaching 1.",
            "While complex the product falls to {sp_inside_min:.12f}, more than {conjugate:.0e} from 1.",
            tol=CONJUGATE,
            sp_inside_min=n.sp_inside_min,
            one=1.0,
            conjugate=CONJUGATE,
        ),
        _partner_claim("sp_after", n.sp_after, "after γ_c2", n.others_max, "the modes part aligned"),
        compare(
            "others_median",
            ">",
            "orthogonal",
            "The other modes: median product {others_median:.3g}, largest {others_max:.3g}, above {orthogonal:.0e} "
            "(the eigenvectors of the non-symmetric D are not orthogonal).",
            "The other modes: median product {others_median:.3g}, at most {orthogonal:.0e} (orthogonal).",
            others_median=n.others_median,
            others_max=n.others_max,
            orthogonal=ORTHOGONAL,
        ),
    ]
    return Description(measured, [])
