"""Fig. 12: the complex pairs along AQS under the other contact laws (from
laws.h5), the cause of the abrupt law's (abrupt_cause), one pair's life
(pair_life) and the growth after a kick of the harmonic model's pair."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ...analysis import GrowthFit
from ...dynamics import Trajectory
from ...spectrum import growth_rate
from ...storage import open_file, read_attrs
from ..claims import compare
from ..presets import FILES, Preset
from ..runs import growth_fit
from .abrupt_cause import cause_differences, cause_lines, cause_numbers
from .common import (
    Description,
    fmt,
    fmt_pm,
    read_aqs,
    read_trajectory,
    rel,
    save_figure,
)
from .pair_life import FollowedPair, draw_pair, longest_pair, pair_lines, pair_numbers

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
class ContactLaws:
    attrs: dict  # of laws.h5 (the scene)
    hertz_gamma: np.ndarray  # the paper's model: strains and pairs along its AQS
    hertz_pairs: np.ndarray
    hertz_source: str
    smooth: dict  # harmonic_smooth: gamma, counts, max_omega_i, im_rel, on_same
    abrupt: dict  # harmonic_abrupt
    kick: HarmonicKick | None
    pair: FollowedPair | None


def _harmonic_kick(out, a: dict) -> HarmonicKick | None:
    if "kick_step" not in a:
        return None
    tr = read_trajectory(out, FILES["harmonic"])
    try:
        fm = growth_fit(tr.t, tr.msd)
    except ValueError:
        fm = None
    return HarmonicKick(a["kick_step"], a["kick_gamma"], growth_rate(complex(a["lam_re"], a["lam_im"])), tr, fm)


def _read_group(g) -> dict:
    """A group of laws.h5 as a dict (a subgroup, such as the cause, as a dict of its own)."""
    return {k: _read_group(v) if hasattr(v, "keys") else v[()] for k, v in g.items()}


def measure(out, preset: Preset) -> ContactLaws:
    with open_file(os.path.join(out, FILES["laws"])) as f:
        a = read_attrs(f)
        laws = {g: _read_group(f[g]) for g in f.keys()}
    if "hertz_smooth" in laws:
        hg, hp, src = laws["hertz_smooth"]["gamma"], laws["hertz_smooth"]["counts"], "own AQS on this scene"
    else:
        rec = read_aqs(out, "aqs_main")["records"]
        hg, hp, src = rec["gamma"], rec["n_pairs"], "main AQS run"
    hs = laws["harmonic_smooth"]
    pair = longest_pair(hs, laws.get("collisions"))
    return ContactLaws(a, hg, hp, src, hs, laws["harmonic_abrupt"], _harmonic_kick(out, a), pair)


def _draw_counts(a0, m: ContactLaws) -> None:
    hs, ha = m.smooth, m.abrupt
    label = f"Hertz + Mindlin, smooth law (paper's model; {m.hertz_source})"
    a0.step(m.hertz_gamma, m.hertz_pairs, where="mid", color="0.5", lw=1.2, label=label)
    a0.step(hs["gamma"], hs["counts"], where="mid", color="C0", lw=1.6, label="harmonic + constant k_t, smooth law")
    a0.plot(ha["gamma"], ha["counts"], "x", color="C3", ms=5, label="harmonic + constant k_t, abrupt law (own AQS)")
    label = "abrupt law on the smooth law's states (same packing)"
    a0.plot(hs["gamma"], hs["on_same"], "+", color="C1", ms=7, label=label)
    elastic: str | None = "abrupt law, its contacts at the cap moved to the elastic side"
    for run, counted in ((hs, "on_same"), (ha, "counts")):
        on = np.asarray(run[counted]) > 0
        if "cause" in run and on.any():
            a0.plot(
                run["gamma"][on], run["cause"]["pairs_elastic"][on], "o", mfc="none", color="C2", ms=6, label=elastic
            )
            elastic = None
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
    draw_pair(a_re, fig.add_subplot(grid[1, 0], sharex=a_re), m.pair)
    _draw_kick(fig.add_subplot(grid[0, 1]), m.kick)
    _draw_counts(fig.add_subplot(grid[1, 1]), m)
    return save_figure(fig, out, 12)


def numbers(m: ContactLaws) -> dict:
    nums: dict[str, float | int] = {}
    if m.kick is not None:
        nums.update(harmonic_fit=m.kick.fit.omega_i if m.kick.fit else float("nan"), harmonic_omega_i=m.kick.omega_i)
    nums.update(pair_numbers(m.pair))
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
    nums.update(cause_numbers({"harmonic_abrupt": ha, "harmonic_smooth": hs}))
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
        *cause_lines(nums),
        *pair_lines(m.pair, nums),
        _kick_line(m.kick),
    ]
    diffs = cause_differences(nums)
    return Description(measured, diffs)
