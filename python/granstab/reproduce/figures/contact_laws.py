"""Fig. 12: the complex pairs along AQS under the other contact laws (from
laws.h5) and the growth after a kick of the harmonic model's pair."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ...analysis import GrowthFit, fit_growth
from ...dynamics import Trajectory
from ...spectrum import growth_rate
from ...storage import open_file, read_attrs
from ..claims import compare
from ..presets import FILES, Preset
from .common import (
    Description,
    continuing,
    fmt,
    fmt_pm,
    read_aqs,
    read_trajectory,
    rel,
    save_figure,
)

#: |Im lambda| / max |lambda| at or below this is rounding (the scaled threshold of the census)
ROUNDING = 1e-9

PAPER = (
    "With a harmonic normal force, constant tangential stiffness and the smooth Coulomb law (μ = 10, "
    "N = 500) complex pairs still appear in AQS and the Newtonian dynamics grows exponentially; "
    "with the abrupt law the oscillatory instability disappears."
)


@dataclass(frozen=True)
class HarmonicKick:
    """The harmonic model's kicked pair and its Newtonian run."""

    step: int
    gamma: float
    omega_i: float  # Im sqrt(lambda)
    trajectory: Trajectory
    fit: GrowthFit | None  # fit_growth of M(t) (None: no straight stretch)


@dataclass(frozen=True)
class FollowedPair:
    """One complex pair of the harmonic smooth scan across its life (Fig. 12(a)):
    its eigenvalue at each strain while complex, and the two real eigenvalues
    nearest it (the colliding modes) a few strains before its birth and after its death."""

    gamma: np.ndarray
    re: np.ndarray
    im: np.ndarray  # 0 where the pair is real
    lo: np.ndarray  # the two real eigenvalues where it is real (nan while complex)
    hi: np.ndarray
    birth: float  # strain of the first complex point (nan: complex from the first strain)
    death: float  # strain after the last complex point (nan: alive at the end)
    gap_far: float  # hi - lo, WINDOW strains before the birth
    gap_near: float  # hi - lo, one strain before the birth
    strains: int  # on which the pair is complex


@dataclass(frozen=True)
class ContactLaws:
    attrs: dict  # of laws.h5 (the scene)
    hertz_gamma: np.ndarray  # the paper's model: strains and pairs along its AQS
    hertz_pairs: np.ndarray
    hertz_source: str
    smooth: dict  # harmonic_smooth: gamma, counts, max_omega_i, im_rel, on_same
    abrupt: dict  # harmonic_abrupt
    kick: HarmonicKick | None
    pair: FollowedPair | None


WINDOW = 4  # strains drawn before the birth and after the death of the followed pair


def _complex_members(lam: np.ndarray, thr: float) -> np.ndarray:
    return lam[lam.imag > thr]


def _pair_life(spectra, thresholds, start: int, lam0: complex) -> tuple[int, int, np.ndarray]:
    """(first, last) strain index of the pair through `lam0` at `start`, followed by nearest eigenvalue, and its eigenvalues."""
    track = np.full(len(spectra), np.nan + 0j)
    for direction in (1, -1):
        lam, k = lam0, start
        while 0 <= k < len(spectra):
            c = _complex_members(spectra[k], thresholds[k])
            j = continuing(c, lam)
            if j is None:
                break
            lam = complex(c[j])
            track[k] = lam
            k += direction
    alive = np.flatnonzero(np.isfinite(track.real))
    return int(alive[0]), int(alive[-1]), track


def _nearest_real(lam: np.ndarray, thr: float, x: float) -> tuple[float, float]:
    real = np.sort(lam.real[np.abs(lam.imag) <= thr])
    if real.size < 2:
        return float("nan"), float("nan")
    k = int(np.clip(np.searchsorted(real, x), 1, real.size - 1))
    return float(real[k - 1]), float(real[k])


def longest_lived(spectra, thresholds) -> tuple[int, complex] | None:
    """(strain index, eigenvalue) of a member of the pair that stays complex
    over the most strains of the scan (the first such; None: no pair)."""
    best, found = -1, None
    for k, (lam, thr) in enumerate(zip(spectra, thresholds)):
        for z in _complex_members(lam, thr):
            first, last, _ = _pair_life(spectra, thresholds, k, complex(z))
            if last - first > best:
                best, found = last - first, (k, complex(z))
    return found


def follow_pair(gamma, spectra, thresholds, step: int, lam0: complex) -> FollowedPair | None:
    """The pair nearest lam0 at strain index `step`, across its life, and the real pair it comes from and goes to."""
    if not len(spectra) or not _complex_members(spectra[step], thresholds[step]).size:
        return None
    first, last, track = _pair_life(spectra, thresholds, step, lam0)
    lo_i, hi_i = max(first - WINDOW, 0), min(last + WINDOW, len(spectra) - 1)
    idx = np.arange(lo_i, hi_i + 1)
    re, im = track.real[idx].copy(), np.nan_to_num(track.imag[idx])
    lo, hi = np.full(idx.size, np.nan), np.full(idx.size, np.nan)
    for n, k in enumerate(idx):
        if not first <= k <= last:
            anchor = track[first].real if k < first else track[last].real
            lo[n], hi[n] = _nearest_real(spectra[k], thresholds[k], anchor)
            re[n] = 0.5 * (lo[n] + hi[n])
    gaps = hi - lo
    before = idx < first
    return FollowedPair(
        gamma=np.asarray(gamma)[idx],
        re=re,
        im=im,
        lo=lo,
        hi=hi,
        birth=float(gamma[first]) if first > 0 else float("nan"),
        death=float(gamma[last + 1]) if last + 1 < len(spectra) else float("nan"),
        gap_far=float(gaps[before][0]) if before.sum() >= 2 else float("nan"),
        gap_near=float(gaps[before][-1]) if before.any() else float("nan"),
        strains=last - first + 1,
    )


def _harmonic_kick(out, a: dict) -> HarmonicKick | None:
    if "kick_step" not in a:
        return None
    tr = read_trajectory(out, FILES["harmonic"])
    try:
        fm = fit_growth(tr.t, tr.msd)
    except ValueError:
        fm = None
    return HarmonicKick(a["kick_step"], a["kick_gamma"], growth_rate(complex(a["lam_re"], a["lam_im"])), tr, fm)


def measure(out, preset: Preset) -> ContactLaws:
    with open_file(os.path.join(out, FILES["laws"])) as f:
        a = read_attrs(f)
        laws = {g: {k: f[g][k][()] for k in f[g].keys()} for g in f.keys()}
    if "hertz_smooth" in laws:
        hg, hp, src = laws["hertz_smooth"]["gamma"], laws["hertz_smooth"]["counts"], "own AQS on this scene"
    else:
        rec = read_aqs(out, "aqs_main")["records"]
        hg, hp, src = rec["gamma"], rec["n_pairs"], "main AQS run"
    hs = laws["harmonic_smooth"]
    pair = None
    if "kick_step" in a:
        pair = follow_pair(
            hs["gamma"], hs["spectra"], hs["thresholds"], int(a["kick_step"]), complex(a["lam_re"], a["lam_im"])
        )
    return ContactLaws(a, hg, hp, src, hs, laws["harmonic_abrupt"], _harmonic_kick(out, a), pair)


def _draw_pair(a_re, a_im, pair: FollowedPair | None) -> None:
    """(a): one pair of the harmonic smooth scan across its life, Re and Im of lambda."""
    if pair is None:
        a_re.text(0.5, 0.5, "no complex pair to follow", ha="center", transform=a_re.transAxes)
        return
    cx = pair.im > 0
    a_re.plot(pair.gamma, pair.lo, "v", color="C3", ms=4, label="the two real eigenvalues nearest it")
    a_re.plot(pair.gamma, pair.hi, "^", color="C3", ms=4)
    a_re.plot(pair.gamma[cx], pair.re[cx], "o-", color="C0", ms=4, label="Re λ of the pair")
    a_im.plot(pair.gamma[cx], pair.im[cx], "o-", color="C0", ms=4, label="±Im λ")
    a_im.plot(pair.gamma[cx], -pair.im[cx], "o-", color="C0", ms=4)
    a_im.plot(pair.gamma[~cx], 0 * pair.gamma[~cx], "s", color="C3", mfc="none", ms=4, label="real (Im = 0)")
    for a in (a_re, a_im):
        for g in (pair.birth, pair.death):
            if np.isfinite(g):
                a.axvline(g, color="k", ls="--", lw=0.8)
        a.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    a_re.set_ylabel("Re λ")
    a_im.set_ylabel("Im λ")
    a_im.set_xlabel("strain γ")
    a_re.set_title("(a) the longest-lived eigenpair along AQS, harmonic + constant k_t, smooth law", fontsize=10)
    a_re.legend(fontsize=7)
    a_im.legend(fontsize=7)


def _draw_counts(a0, m: ContactLaws) -> None:
    hs, ha = m.smooth, m.abrupt
    label = f"Hertz + Mindlin, smooth law (paper's model; {m.hertz_source})"
    a0.step(m.hertz_gamma, m.hertz_pairs, where="mid", color="0.5", lw=1.2, label=label)
    a0.step(hs["gamma"], hs["counts"], where="mid", color="C0", lw=1.6, label="harmonic + constant k_t, smooth law")
    a0.plot(ha["gamma"], ha["counts"], "x", color="C3", ms=5, label="harmonic + constant k_t, abrupt law (own AQS)")
    label = "abrupt law on the smooth law's states (same packing)"
    a0.plot(hs["gamma"], hs["on_same"], "+", color="C1", ms=7, label=label)
    a0.set_xlabel("strain γ")
    a0.set_ylabel("complex pairs of D")
    a0.set_title(f"(c) complex pairs along AQS; N = {m.attrs['n']}, μ = {m.attrs['mu']:g}", fontsize=10)
    a0.legend(fontsize=7, loc="upper left")
    a0.set_ylim(-0.5, max(m.hertz_pairs.max(), hs["counts"].max()) * 1.35 + 1)


def _draw_kick(a1, kick: HarmonicKick | None) -> None:
    if kick is None:
        a1.text(0.5, 0.5, "no complex pair: no kick", ha="center", transform=a1.transAxes)
        return
    tr, fm = kick.trajectory, kick.fit
    a1.semilogy(tr.t, np.maximum(tr.msd, 1e-300), "-", lw=0.6, color="C0", label="M(t), harmonic + smooth")
    tt = np.linspace(0, tr.t[-1], 200)
    if fm is not None:
        a1.semilogy(tt, fm.envelope(tt), "--", color="C3", label=f"fit ω_i = {fm.omega_i:.4g}")
        pred = np.exp(fm.intercept + 2 * kick.omega_i * tt)
        a1.semilogy(tt, pred, ":", color="k", label=f"Im √λ = {kick.omega_i:.4g}")
    pos = tr.msd[tr.msd > 0]
    a1.set_ylim(pos.min() * 0.3, pos.max() * 30)
    a1.set_xlabel("t")
    a1.set_ylabel("M(t)")
    a1.legend(fontsize=8, loc="upper left")
    a1.set_title(f"(b) Newtonian dynamics after a kick (AQS step {kick.step})", fontsize=10)


def draw(m: ContactLaws, out) -> str:
    fig = Figure(figsize=(12.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2)
    a_re = fig.add_subplot(grid[0, 0])
    _draw_pair(a_re, fig.add_subplot(grid[1, 0], sharex=a_re), m.pair)
    _draw_kick(fig.add_subplot(grid[0, 1]), m.kick)
    _draw_counts(fig.add_subplot(grid[1, 1]), m)
    return save_figure(fig, out, 12)


def numbers(m: ContactLaws) -> dict:
    nums: dict[str, float | int] = {}
    if m.kick is not None:
        nums.update(harmonic_fit=m.kick.fit.omega_i if m.kick.fit else float("nan"), harmonic_omega_i=m.kick.omega_i)
    if m.pair is not None:
        p = m.pair
        nums.update(
            pair_birth=p.birth,
            pair_death=p.death,
            pair_gap_far=p.gap_far,
            pair_gap_near=p.gap_near,
            pair_max_im=float(p.im.max()),
        )
    hs, ha = m.smooth, m.abrupt
    nums.update(
        hertz_steps=int(np.count_nonzero(m.hertz_pairs)),
        harmonic_steps=int(np.count_nonzero(hs["counts"])),
        abrupt_steps=int(np.count_nonzero(ha["counts"])),
        same_steps=int(np.count_nonzero(hs["on_same"])),
        abrupt_im=float(ha["im_rel"].max()),
        same_im=float(hs["im_rel"].max()),
        steps=int(hs["counts"].size),
    )
    return nums


def _first(g, c) -> float:
    k = np.flatnonzero(np.asarray(c) > 0)
    return float(g[k[0]]) if k.size else float("nan")


def _kick_line(kick: HarmonicKick | None) -> str:
    if kick is None:
        return "no complex pair in the harmonic smooth run: no kick."
    head = f"Kick of the harmonic model's dominant pair (step {kick.step}, γ = {fmt(kick.gamma, 4)}): "
    fm = kick.fit
    if fm is None:
        return head + f"no straight stretch in log M to fit (Im √λ = {fmt(kick.omega_i, 5)})."
    return head + (
        f"M grows at ω_i = {fmt_pm(fm.omega_i, fm.omega_i_err, 5)} (Im √λ = {fmt(kick.omega_i, 5)}, "
        f"{rel(fm.omega_i, kick.omega_i):+.2%})."
    )


def _pair_lines(pair: FollowedPair | None) -> list:
    """Panel (a): the followed pair's birth from two real eigenvalues, its life and death."""
    if pair is None:
        return ["No complex pair in the harmonic smooth scan to follow."]
    return [
        compare(
            "pair_gap_near",
            "<",
            "pair_gap_far",
            f"Panel (a): the longest-lived pair of the harmonic smooth scan ({pair.strains} strains) is born at "
            "γ = {pair_birth:.5f} from two real eigenvalues that approach "
            f"each other (gap {{pair_gap_far:.3g}} {WINDOW - 1} strains before, {{pair_gap_near:.3g}} one strain "
            "before), as in the paper's Fig. 12(a); largest Im λ {pair_max_im:.3g}.",
            f"Panel (a): the longest-lived pair of the harmonic smooth scan ({pair.strains} strains) is born at "
            "γ = {pair_birth:.5f}, but the two real eigenvalues nearest it do "
            f"not approach each other before (gap {{pair_gap_far:.3g}} {WINDOW - 1} strains before, "
            "{pair_gap_near:.3g} one strain before); largest Im λ {pair_max_im:.3g}.",
            when_missing="Panel (a): the longest-lived pair is complex from the first strain of the scan on (no birth "
            "seen); largest Im λ {pair_max_im:.3g}.",
            pair_gap_near=pair.gap_near,
            pair_gap_far=pair.gap_far,
            pair_birth=pair.birth,
            pair_max_im=float(pair.im.max()),
        ),
        compare(
            "pair_death",
            ">",
            "pair_birth",
            "It dies at γ = {pair_death:.5f}.",
            "It dies at γ = {pair_death:.5f}, not after its birth.",
            when_missing="It is alive at the end of the scan (or born before it).",
            pair_death=pair.death,
            pair_birth=pair.birth,
        ),
    ]


def describe(m: ContactLaws, preset: Preset) -> Description:
    a, hs, nums = m.attrs, m.smooth, numbers(m)
    hp = m.hertz_pairs
    measured = [
        f"Scene N = {a['n']}, φ = {a['phi']}, seed {a['seed']}, μ = {a['mu']:g}, {hs['counts'].size} strains up to "
        f"{a['gamma_max']:g} (Hertz + Mindlin counts: {m.hertz_source}); the harmonic runs prepare their own "
        "frictionless packing with the harmonic normal force.",
        f"Hertz + Mindlin, smooth: pairs at {nums['hertz_steps']} of {hp.size} strains (max "
        f"{int(hp.max())}, first at γ = {fmt(_first(m.hertz_gamma, hp), 4)}).",
        f"Harmonic + constant k_t, smooth: pairs at {nums['harmonic_steps']} of {hs['counts'].size} strains (max "
        f"{int(hs['counts'].max())}, first at γ = {fmt(_first(hs['gamma'], hs['counts']), 4)}).",
        f"Harmonic + constant k_t, abrupt (own AQS path): pairs at {nums['abrupt_steps']} strains.",
        compare(
            "abrupt_im",
            "<=",
            "rounding",
            "Its largest |Im λ|/max|λ| is {abrupt_im:.1e}, at or below {rounding:.0e} (rounding).",
            "Its largest |Im λ|/max|λ| is {abrupt_im:.1e}, above {rounding:.0e}: pairs, not rounding.",
            abrupt_im=nums["abrupt_im"],
            rounding=ROUNDING,
        ),
        f"Abrupt law on the smooth law's states (same positions and histories): pairs at {nums['same_steps']} strains.",
        compare(
            "same_im",
            "<=",
            "rounding",
            "Their largest |Im λ|/max|λ| is {same_im:.1e}, at or below {rounding:.0e} (rounding).",
            "Their largest |Im λ|/max|λ| is {same_im:.1e}, above {rounding:.0e}: pairs, not rounding.",
            same_im=nums["same_im"],
            rounding=ROUNDING,
        ),
        *_pair_lines(m.pair),
        _kick_line(m.kick),
    ]
    diffs = []
    if nums["abrupt_steps"] or nums["same_steps"]:
        diffs.append(
            "Fig. 12: the abrupt law shows complex pairs at some strains, where the paper has none. Two "
            "candidate causes, neither measured by this run: the exact turning of the tangent (docs/physics.md "
            "§4: an antisymmetric part of order |F_t|/r, absent from the paper's linearization, "
            '`linearization="paper"`), and a contact flagged sliding, whose one-sided derivative under the '
            "abrupt law is not symmetric."
        )
    return Description(measured, diffs)
