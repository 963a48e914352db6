"""Fig. 3: the two colliding modes across one pair's life, from the fine
strain scan of stages.scans."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ...spectrum import growth_rate
from ...storage import open_file, read_attrs
from ..claims import compare
from ..presets import FILES, Preset
from .common import Description, fmt, new_figure, save_figure, vlines

PAPER = (
    "(a) The scalar product of the two eigenvectors of a colliding pair (N = 500, μ = 10): they "
    "are complex conjugate between γ_c1 and γ_c2; (b) real and (c) imaginary parts of the two "
    "eigenvalues agree."
)


@dataclass(frozen=True)
class PairScanNumbers:
    gamma_c1: float
    gamma_c2: float
    scan_birth: float
    scan_death: float
    sp_start: float
    sp_before: float
    sp_complex_min: float
    max_im: float
    min_match: float
    scan_birth_steps: float  # (scan_birth - gamma_c1) / scan step
    scan_death_steps: float  # (scan_death - gamma_c2) / scan step
    other_windows: int  # runs of complex points on the scan that are not the pair's own


@dataclass(frozen=True)
class PairScan:
    numbers: PairScanNumbers
    attrs: dict
    gamma: np.ndarray
    lam1: np.ndarray
    lam2: np.ndarray
    scalar_product: np.ndarray
    is_complex: np.ndarray
    omega_i: float  # the largest Im sqrt(lambda) in the pair's own window
    windows: np.ndarray  # (k, 2) strain range of each run of complex points, the pair's own included


def measure(out, preset: Preset) -> PairScan:
    with open_file(os.path.join(out, FILES["scan3"])) as f:
        a = read_attrs(f)
        g, l1, l2, sp, cx = (f[k][()] for k in ("gamma", "lam1", "lam2", "scalar_product", "complex"))
        match = f["match"][()]
        windows = f["windows"][()]
    # the pair's own window (scan_birth..scan_death); other complex runs belong to other pairs
    own = (g >= a["scan_birth"]) & (g <= a["scan_death"])
    on = np.flatnonzero(own)
    before = on[0] - 1 if on.size and on[0] > 0 else None
    numbers = PairScanNumbers(
        gamma_c1=a["gamma_c1"],
        gamma_c2=a["gamma_c2"],
        scan_birth=a["scan_birth"],
        scan_death=a["scan_death"],
        sp_start=float(sp[0]),
        sp_before=float(sp[before]) if before is not None else float("nan"),
        sp_complex_min=float(sp[own].min()) if on.size else float("nan"),
        max_im=float(np.max(l1.imag[own])) if on.size else float("nan"),
        min_match=float(match.min()),
        scan_birth_steps=float((a["scan_birth"] - a["gamma_c1"]) / a["step_size"]),
        scan_death_steps=float((a["scan_death"] - a["gamma_c2"]) / a["step_size"]),
        other_windows=int(len(windows) - (1 if on.size else 0)),
    )
    om = float(np.max(growth_rate(l1[own]))) if on.size else float("nan")
    return PairScan(numbers, a, g, l1, l2, sp, cx, om, windows)


def draw(m: PairScan, out) -> str:
    g, cx, sp, a = m.gamma, m.is_complex, m.scalar_product, m.attrs
    fig, ax = new_figure(3, 1, size=(7.0, 8.0), sharex=True)
    ax[0, 0].plot(g[~cx], sp[~cx], "o", color="C0", ms=3.5, label="two real modes")
    own = (g >= m.numbers.scan_birth) & (g <= m.numbers.scan_death)
    ax[0, 0].plot(g[cx & own], sp[cx & own], "s", color="C3", ms=3.5, label="complex-conjugate pair")
    if np.any(cx & ~own):
        ax[0, 0].plot(g[cx & ~own], sp[cx & ~own], "s", color="0.6", ms=3.5, label="another complex window")
    ax[0, 0].set_ylabel(r"$\langle u^1 | u^2 \rangle$")
    ax[0, 0].set_ylim(min(0.0, np.nanmin(sp) - 0.05), 1.05)
    ax[0, 0].legend(fontsize=8, loc="lower center")
    ax[0, 0].set_title(f"(a) scalar product of the two colliding modes; N = {a['n']}, μ = {a['mu']:g}", fontsize=10)
    for row, part, name in ((1, "real", "(b) real parts"), (2, "imag", "(c) imaginary parts")):
        ax[row, 0].plot(g, getattr(m.lam1, part), "o", color="C0", ms=3, label="λ₁")
        ax[row, 0].plot(g, getattr(m.lam2, part), "o", color="C1", ms=2, label="λ₂")
        ax[row, 0].set_ylabel("Re λ" if part == "real" else "Im λ")
        ax[row, 0].set_title(name, fontsize=10)
    ax[1, 0].legend(fontsize=8)
    ax[2, 0].axhline(0, color="0.7", lw=0.6)
    ax[2, 0].set_xlabel("strain γ")
    g1, g2 = m.numbers.gamma_c1, m.numbers.gamma_c2
    for r in range(3):
        vlines(ax[r, 0], [g1, g2])
        ax[r, 0].ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax[0, 0].text(g1, 0.02, " γ_c1", fontsize=8)
    ax[0, 0].text(g2, 0.02, " γ_c2", fontsize=8)
    return save_figure(fig, out, 3)


def _other_windows(m: PairScan) -> str:
    own = (m.numbers.scan_birth, m.numbers.scan_death)
    others = [w for w in m.windows if not (w[0] == own[0] and w[1] == own[1])]
    if not others:
        return "The scan meets no other complex pair along the followed subspace."
    spans = ", ".join(f"{fmt(lo, 6)}-{fmt(hi, 6)}" for lo, hi in others)
    return (
        f"The followed subspace also passes through {len(others)} other complex window(s) ({spans}), each "
        f"separated from the pair's own by real points: counted as other lives, not pair {m.attrs['track']}'s "
        "(grey in the figure)."
    )


def describe(m: PairScan, preset: Preset) -> Description:
    a, n = m.attrs, m.numbers
    g1, g2 = n.gamma_c1, n.gamma_c2
    measured = [
        f"Main AQS run ({a['n']} disks, μ = {a['mu']:g}): pair {a['track']} bracketed at γ_c1 = {g1:.9f} ± "
        f"{a['gamma_c1_err']:.0e} and γ_c2 = {g2:.9f} ± {a['gamma_c2_err']:.0e} (life Δγ = {fmt(g2 - g1, 3)}).",
        f"Fine scan: {m.gamma.size} strains, step {a['step_size']:.2e}, from the replayed run (bit-identical replay: "
        f"{bool(a['replay_identical'])}); 8 eigenvalues nearest the pair's Re λ (ARPACK shift-invert) with right "
        f"eigenvectors; the pair is followed as the 2-D invariant subspace (worst overlap between neighbours "
        f"{fmt(n.min_match, 3)}).",
        f"On the scan's own path the pair is complex from γ = {fmt(a['scan_birth'], 6)} to {fmt(a['scan_death'], 6)} "
        "(its window: the run of complex points holding the middle of its bracketed life).",
        _other_windows(m),
        compare(
            "scan_birth_steps",
            ">=",
            "zero",
            "Its first complex point lies {scan_birth_steps:+.2f} scan steps after γ_c1.",
            "Its first complex point lies {scan_birth_steps:+.2f} scan steps from γ_c1, before it: the scan's "
            "sub-stepped path meets the pair earlier than the bracketing's.",
            scan_birth_steps=n.scan_birth_steps,
            zero=0.0,
        ),
        compare(
            "scan_death_steps",
            "<=",
            "zero",
            "Its last complex point lies {scan_death_steps:+.2f} scan steps before γ_c2.",
            "Its last complex point lies {scan_death_steps:+.2f} scan steps from γ_c2, after it: the scan's "
            "path keeps the pair longer than the bracketing's.",
            scan_death_steps=n.scan_death_steps,
            zero=0.0,
        ),
        f"Scalar product: {fmt(n.sp_start, 3)} at the first point, {fmt(n.sp_before, 4)} at the "
        f"last real point before γ_c1, {fmt(n.sp_complex_min, 6)} (minimum) in its window; "
        f"largest Im λ = {fmt(n.max_im)}, ω_i = {fmt(m.omega_i)}.",
    ]
    diffs = [f"Fig. 3 uses the main scene's N = {a['n']} instead of 500."] if a["n"] != 500 else []
    return Description(measured, diffs)
