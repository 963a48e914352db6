"""Fig. 1: the birth of a complex pair, from the second AQS run's pairs
table and the bracketing probes (Brent-Dekker) of its bracketed event."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...spectrum import growth_rate
from ..claims import compare
from ..presets import Preset
from .common import Description, fmt, new_figure, read_aqs, save_figure, vlines

PAPER = (
    "Upon increasing the strain two modes with real eigenvalues coalesce at γ_c1 and a pair of "
    "complex-conjugate modes is born; the panels show the real and imaginary parts "
    "(N = 500, μ = 0.5)."
)
MIN_PROBES = 6  # a bracketed birth has at least this many probes
MIN_LIFE = 3  # grid steps the pair lives at least
NEAR_HALF = 0.1  # a square-root exponent "is 1/2" within this


@dataclass(frozen=True)
class BirthNumbers:
    gamma_c1: float
    gamma_c1_err: float
    lam_c: float
    x_real: float
    x_real_err: float
    x_complex: float
    x_complex_err: float
    probes: int
    gamma_c2: float
    im_first_step: float
    max_omega_i: float
    life: int  # grid steps of the pairs table on which the pair is seen


@dataclass(frozen=True)
class Birth:
    """The pair's eigenvalue on the AQS grid (tg, tre, tim) and at the
    bracketing probes (Brent-Dekker root-find) of its birth and death (pg, pre, pim, pdel, pcx)."""

    numbers: BirthNumbers
    scene: dict
    track: int
    dgamma: float
    precision: float
    g_lo: float
    g_hi: float
    tg: np.ndarray
    tre: np.ndarray
    tim: np.ndarray
    pg: np.ndarray
    pre: np.ndarray
    pim: np.ndarray
    pdel: np.ndarray
    pcx: np.ndarray


def choose_birth(d) -> int:
    """The first birth with a bracketed square-root fit on both sides and a
    pair that lives at least three grid steps."""
    ev, pairs = d["events"], d["pairs"]
    if not ev:
        raise ValueError("Fig. 1: the AQS run has no events")
    order = np.argsort(ev["gamma_c"])
    fallback = None
    for k in order:
        if ev["kind"][k] != 0 or ev["probes"][k] < MIN_PROBES:
            continue
        fallback = k if fallback is None else fallback
        life = np.count_nonzero(pairs["track"] == ev["track"][k]) if len(pairs.get("track", [])) else 0
        if np.isfinite(ev["x_real"][k]) and np.isfinite(ev["x_complex"][k]) and life >= MIN_LIFE:
            return int(k)
    if fallback is None:
        raise ValueError("Fig. 1: no bracketed birth in the AQS run")
    return int(fallback)


def measure(out, preset: Preset) -> Birth:
    d = read_aqs(out, "aqs_second")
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
    sel = pairs["track"] == track
    tg, tre, tim = pairs["gamma"][sel], pairs["re"][sel], pairs["im"][sel]
    g_lo = float(ev["gamma_step_lo"][k]) - 0.2 * dg
    g_hi = min(gc2 + 1.5 * dg, gc + 12 * dg) if np.isfinite(gc2) else gc + 12 * dg
    first = np.flatnonzero(tg > gc)
    numbers = BirthNumbers(
        gamma_c1=gc,
        gamma_c1_err=err,
        lam_c=float(ev["lam_c"][k]),
        x_real=float(ev["x_real"][k]),
        x_real_err=float(ev["x_real_err"][k]),
        x_complex=float(ev["x_complex"][k]),
        x_complex_err=float(ev["x_complex_err"][k]),
        probes=int(ev["probes"][k]),
        gamma_c2=gc2,
        im_first_step=float(tim[first[0]]) if first.size else float("nan"),
        max_omega_i=float(np.max(growth_rate(tre + 1j * tim))) if tg.size else float("nan"),
        life=int(tg.size),
    )
    prec = float(d["protocol"]["bracket_precision"])
    return Birth(numbers, d["scene"], track, dg, prec, g_lo, g_hi, tg, tre, tim, pg, pre, pim, pdel, pcx.astype(bool))


def _draw_column(m: Birth, a_re, a_im, col: int) -> None:
    """Column 0: around gamma_c1 on the AQS grid; column 1: the probes within one step (symmetric log)."""
    gc, gc2, dg = m.numbers.gamma_c1, m.numbers.gamma_c2, m.dgamma
    lo, hi = [(m.g_lo, m.g_hi), (gc - 0.55 * dg, gc + 0.55 * dg)][col]
    x0 = 0.0 if col == 0 else gc  # the zoom is drawn against gamma - gamma_c1 (symmetric log)
    tg, pg, pcx = m.tg, m.pg, m.pcx
    w = (tg >= lo) & (tg <= hi)
    a_re.plot(tg[w] - x0, m.tre[w], "o-", color="C0", ms=4, label="AQS steps (pairs table): Re λ₁ = Re λ₂")
    a_im.plot(tg[w] - x0, m.tim[w], "o-", color="C0", ms=4, label="AQS steps: ±Im λ")
    a_im.plot(tg[w] - x0, -m.tim[w], "o-", color="C0", ms=4)
    r = (~pcx) & (pg >= lo) & (pg <= hi)
    c = pcx & (pg >= lo) & (pg <= hi)
    half = 0.5 * m.pdel[r]
    a_re.plot(pg[r] - x0, m.pre[r] + half, "v", color="C3", ms=4, label="bracketing probes, real side: λ₁, λ₂")
    a_re.plot(pg[r] - x0, m.pre[r] - half, "^", color="C3", ms=4)
    a_re.plot(pg[c] - x0, m.pre[c], "s", mfc="none", color="C2", ms=4, label="bracketing probes, complex side")
    a_im.plot(pg[r] - x0, 0 * pg[r], "v", color="C3", ms=4, label="probes, real side (Im = 0)")
    a_im.plot(pg[c] - x0, m.pim[c], "s", mfc="none", color="C2", ms=4, label="probes, complex side: ±Im λ")
    a_im.plot(pg[c] - x0, -m.pim[c], "s", mfc="none", color="C2", ms=4)
    for a in (a_re, a_im):
        vlines(a, [gc - x0] + ([gc2 - x0] if np.isfinite(gc2) and lo <= gc2 <= hi else []))
        if col == 0:
            a.set_xlim(lo, hi)
            a.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3), useOffset=True)
        else:
            a.set_xscale("symlog", linthresh=4 * m.precision, linscale=0.5)
            a.set_xlim(lo - gc, hi - gc)
            top = int(math.floor(math.log10(0.55 * dg)))
            dec = [10.0**e for e in range(top, int(math.log10(4 * m.precision)), -2)]
            a.set_xticks([-x for x in dec] + [0.0] + dec[::-1])
    a_re.set_ylabel("Re λ")
    a_im.set_ylabel("Im λ")
    a_im.set_xlabel("strain γ" if col == 0 else r"$\gamma - \gamma_{c1}$ (symmetric log scale)")


def draw(m: Birth, out) -> str:
    fig, ax = new_figure(2, 2, size=(10.5, 6.6), sharex="col")
    for col in range(2):
        _draw_column(m, ax[0, col], ax[1, col], col)
    ax[0, 0].set_title(f"(a) around γ_c1 (dashed); {m.scene['n']} disks, μ = {m.scene['mu']:g}", fontsize=10)
    ax[0, 1].set_title("(b) bracketing probes (Brent-Dekker) within one strain step", fontsize=10)
    ax[0, 0].legend(fontsize=7, loc="best")
    ax[1, 0].legend(fontsize=7, loc="best")
    return save_figure(fig, out, 1)


def _exponent_claim(key: str, x: float, err: float):
    """x_real or x_complex (`key`) near the paper's 1/2, or not."""
    head = f"Square-root fit of |λ₁ − λ₂| on the probes, {key.split('_')[1]} side: "
    return compare(
        key,
        "near",
        "half",
        f"{head}x = {{{key}:.3f}} ± {fmt(err, 2)}, within {NEAR_HALF:g} of the paper's 1/2.",
        f"{head}x = {{{key}:.3f}} ± {fmt(err, 2)}, more than {NEAR_HALF:g} from the paper's 1/2.",
        tol=NEAR_HALF,
        when_missing=f"{head}no fit.",
        half=0.5,
        **{key: x},
    )


def describe(m: Birth, preset: Preset) -> Description:
    s, n = m.scene, m.numbers
    measured = [
        f"Scene: {s['n']} disks, μ = {s['mu']:g}, φ = {s['phi']}, seed {s['seed']}; birth of pair {m.track}, "
        f"the first birth bracketed with ≥ {MIN_PROBES} probes, both square-root fits and a pair seen on ≥ "
        f"{MIN_LIFE} grid steps (if there is none, the first bracketed birth).",
        compare(
            "life",
            ">=",
            "min_life",
            "Its pair is seen on {life:.0f} grid steps.",
            "Its pair is seen on {life:.0f} grid steps only: no bracketed birth's pair reaches {min_life:.0f}.",
            life=n.life,
            min_life=MIN_LIFE,
        ),
        f"γ_c1 = {n.gamma_c1:.9f} ± {n.gamma_c1_err:.1e} (Brent-Dekker bracketing to {m.precision:g}, {n.probes} probes), "
        f"Re λ at the collision = {fmt(n.lam_c, 6)}.",
        f"Im λ one grid step after the birth: {fmt(n.im_first_step)}; largest ω_i = Im √λ of this pair over its "
        f"life: {fmt(n.max_omega_i)}.",
        compare(
            "gamma_c2",
            ">",
            "gamma_c1",
            "The pair dies at γ_c2 = {gamma_c2:.9f}.",
            "The pair's death is bracketed at γ_c2 = {gamma_c2:.9f}, not after its birth.",
            when_missing="The pair is still alive at the end of the run.",
            gamma_c2=n.gamma_c2,
            gamma_c1=n.gamma_c1,
        ),
        _exponent_claim("x_real", n.x_real, n.x_real_err),
        _exponent_claim("x_complex", n.x_complex, n.x_complex_err),
    ]
    diffs = [f"Fig. 1 uses N = {s['n']} instead of 500 (preset {preset.name})."] if s["n"] != 500 else []
    return Description(measured, diffs)
