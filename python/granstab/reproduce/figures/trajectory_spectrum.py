"""Fig. 8: the complex pairs of D along the Newtonian run, and the kicked
pair followed until it is gone."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...spectrum import stored_threshold
from ..claims import compare
from ..pairs import continuing
from ..presets import FILES, Preset
from .common import (
    Description,
    new_figure,
    plateau_phases,
    read_kicked_state,
    read_trajectory,
    save_figure,
    vlines,
)

PAPER = (
    "The 3N imaginary parts of the eigenvalues during the Newtonian dynamics: the initial pair "
    "vanishes at the end of the exponential growth (left dashed line); the birth of many pairs "
    "initiates the second instability (right dashed line)."
)
ENDED = 0.95  # the growth has ended within the run if its fit stops before this fraction of the run
VANISHES = 2.0  # "vanishes as the growth ends": last seen at most this many 1 / omega_i after t_end


@dataclass(frozen=True)
class SpectrumNumbers:
    pairs0: int
    t_gone: float
    t_end: float
    max_pairs: int
    t_max_pairs: float
    pairs_end: int
    mean_after: float  # pairs on average after the second instability's onset (nan: none)
    mean_after_end: float  # pairs on average after the end of the exponential growth
    t_last: float  # the kicked pair is last seen (nan: not at t = 0 either)
    t_second: float  # onset of the second instability (nan: none)
    t_run: float  # the run's length
    gone_after: float  # (t_gone - t_end) omega_i: when the pair is first missing, in 1 / omega_i after t_end
    last_after: float  # (t_last - t_end) omega_i: when it is last seen


@dataclass(frozen=True)
class RunSpectrum:
    """The spectra along one Newtonian run after a kick."""

    numbers: SpectrumNumbers
    lam: complex  # the kicked pair
    step: int  # of the main AQS run
    times: np.ndarray  # of the spectra
    counts: np.ndarray  # complex pairs in each
    points_t: np.ndarray  # (time, Im lambda) of every pair of every spectrum
    points_im: np.ndarray
    tracked: np.ndarray  # Im lambda of the kicked pair (nan once gone)


@dataclass(frozen=True)
class TrajectorySpectrum:
    """Fig. 8 from the paper's start (the state with the fewest pairs) and from the primary kicked state."""

    single: RunSpectrum
    primary: RunSpectrum
    why: str  # how the single-pair start was chosen
    n: int


def _complex_part(s) -> np.ndarray:
    """The Im > 0 eigenvalues of a stored spectrum, by the threshold granstab.spectrum stores them with."""
    s = np.asarray(s)
    return s[s.imag > stored_threshold(s)]


def _track_pair(spectra, lam0):
    """Im of the spectrum's eigenvalue that continues the kicked pair (nan once gone)."""
    out = []
    lost = False
    for s in spectra:
        if not lost:
            c = _complex_part(s)
            j = continuing(c, lam0)
            lost = j is None
        out.append(np.nan if lost or j is None else c[j].imag)
    return np.array(out)


def _run_spectrum(tr) -> RunSpectrum:
    lam0 = complex(tr.meta["lam_re"], tr.meta["lam_im"])
    try:
        ph = plateau_phases(tr)
        t_end, t_second = ph.t_end, ph.t_second
    except ValueError:  # no growth to fit
        t_end = t_second = float("nan")
    ts = tr.spectrum_t
    counts: list[int] = []
    pts_t: list[float] = []
    pts_im: list[float] = []
    for t, s in zip(ts, tr.spectrum):
        c = _complex_part(s)
        counts.append(c.size)
        pts_t.extend([t] * c.size)
        pts_im.extend(c.imag)
    per_spectrum = np.array(counts)
    tracked = _track_pair(tr.spectrum, lam0)
    alive = np.isfinite(tracked)
    gone = np.flatnonzero(~alive)
    kmax = int(np.argmax(per_spectrum))
    after, after_end = ts > t_second, ts > t_end
    numbers = SpectrumNumbers(
        pairs0=int(per_spectrum[0]),
        t_gone=float(ts[gone[0]]) if gone.size else float("nan"),
        t_end=t_end,
        max_pairs=int(per_spectrum[kmax]),
        t_max_pairs=float(ts[kmax]),
        pairs_end=int(per_spectrum[-1]),
        mean_after=float(per_spectrum[after].mean()) if after.any() else float("nan"),
        mean_after_end=float(per_spectrum[after_end].mean()) if after_end.any() else float("nan"),
        t_last=float(ts[np.flatnonzero(alive)[-1]]) if alive.any() else float("nan"),
        t_second=float(t_second),
        t_run=float(tr.t[-1]),
        gone_after=float((ts[gone[0]] - t_end) * np.sqrt(lam0).imag) if gone.size else float("nan"),
        last_after=float((ts[np.flatnonzero(alive)[-1]] - t_end) * np.sqrt(lam0).imag) if alive.any() else float("nan"),
    )
    pt, pim = np.array(pts_t), np.array(pts_im)
    return RunSpectrum(numbers, lam0, int(tr.meta["step"]), ts, per_spectrum, pt, pim, tracked)


def measure(out, preset: Preset) -> TrajectorySpectrum:
    ks = read_kicked_state(out)
    single = _run_spectrum(read_trajectory(out, FILES["single"]))
    primary = _run_spectrum(read_trajectory(out, FILES["newton"]))
    return TrajectorySpectrum(single, primary, str(ks.attrs["single_why"]), ks.initial.n)


def numbers(m: TrajectorySpectrum) -> dict:
    """The single-pair start's numbers, then the primary run's as primary_*."""
    single, primary = dataclasses.asdict(m.single.numbers), dataclasses.asdict(m.primary.numbers)
    return {**single, "single_step": m.single.step, **{f"primary_{k}": v for k, v in primary.items()}}


def _draw_run(a_im, a_n, r: RunSpectrum, n: int, label: str) -> None:
    ts = r.times
    left = ts[ts > 0].min() * 0.5  # t = 0 is drawn here
    tp = np.maximum(r.points_t, left) if r.points_t.size else r.points_t
    a_im.loglog(tp, r.points_im, ".", color="0.35", ms=3, label="Im λ of every complex pair")
    alive = np.isfinite(r.tracked)
    a_im.loglog(
        np.maximum(ts[alive], left), r.tracked[alive], "o", mfc="none", color="C3", ms=5, label="the kicked pair"
    )
    a_im.set_ylabel("Im λ > 0")
    a_im.set_title(
        f"{label}: Im λ of the {3 * n} eigenvalues of D (step {r.step}, {r.numbers.pairs0} pairs at t = 0)", fontsize=9
    )
    a_im.legend(fontsize=8, loc="lower left")
    a_n.step(np.maximum(ts, left), r.counts, where="post", color="C0")
    a_n.set_ylabel("complex pairs")
    a_n.set_xlabel("t (t = 0 drawn at the left edge)")
    for a in (a_im, a_n):
        vlines(a, [r.numbers.t_end, r.numbers.t_second])


def draw(m: TrajectorySpectrum, out) -> str:
    fig, ax = new_figure(2, 2, size=(13.0, 7.5), sharex="col", height_ratios=[2, 1])
    _draw_run(ax[0, 0], ax[1, 0], m.single, m.n, "(a) the paper's start, the fewest pairs")
    _draw_run(ax[0, 1], ax[1, 1], m.primary, m.n, "(b) the primary kicked state (Figs. 5-7)")
    return save_figure(fig, out, 8)


def _vanishing(n: dict, p: str):
    """When the kicked pair is last seen, against the end of the exponential growth (keys prefixed `p`)."""
    cites = {f"{p}t_last": n[f"{p}t_last"], f"{p}t_end": n[f"{p}t_end"], f"{p}t_gone": n[f"{p}t_gone"]}
    if not n[f"{p}t_end"] < ENDED * n[f"{p}t_run"]:
        return compare(
            f"{p}t_end",
            ">=",
            "t_ended",
            f"The growth does not end within the run (its fit reaches t = {{{p}t_end:.1f}} of {{{p}t_run:.1f}}); "
            f"the kicked pair is last seen at t = {{{p}t_last:.1f}}.",
            f"The growth ends at t = {{{p}t_end:.1f}}.",
            when_missing="The growth has no fit.",
            t_ended=ENDED * n[f"{p}t_run"],
            **cites,
            **{f"{p}t_run": n[f"{p}t_run"]},
        )
    if np.isnan(n[f"{p}t_gone"]) and np.isfinite(n[f"{p}t_last"]):
        return compare(
            f"{p}t_gone",
            ">",
            f"{p}t_end",
            "",
            "",
            when_missing=f"The kicked pair is seen in every spectrum, up to t = {{{p}t_last:.1f}} (end of the "
            f"growth: t_end = {{{p}t_end:.1f}}): it outlives the growth (the paper: it vanishes as the growth ends).",
            **cites,
        )
    return compare(
        f"{p}last_after",
        "<=",
        "vanishes",
        f"The kicked pair is last seen at t = {{{p}t_last:.1f}}, {{{p}last_after:+.2f}}/ω_i from the end of the "
        f"exponential growth (t_end = {{{p}t_end:.1f}}), and first missing at t = {{{p}t_gone:.1f}} "
        f"({{{p}gone_after:+.2f}}/ω_i): it vanishes as the growth ends, to within {{vanishes:.0f}}/ω_i and the "
        "spacing of the spectra, as in the paper.",
        f"The kicked pair is still seen at t = {{{p}t_last:.1f}}, {{{p}last_after:+.2f}}/ω_i after the end of the "
        f"exponential growth (t_end = {{{p}t_end:.1f}}), first missing at t = {{{p}t_gone:.1f}}: it outlives the "
        "growth by more than {vanishes:.0f}/ω_i (the paper: it vanishes as the growth ends).",
        when_missing=f"The kicked pair is not found in the spectrum at t = 0, or the growth has no end (t_end = "
        f"{{{p}t_end:.1f}}).",
        vanishes=VANISHES,
        **cites,
        **{f"{p}last_after": n[f"{p}last_after"], f"{p}gone_after": n[f"{p}gone_after"]},
    )


def _births(n: dict, p: str):
    """Pairs after the second instability's onset against those at t = 0 (keys prefixed `p`)."""
    return compare(
        f"{p}mean_after",
        ">",
        f"{p}pairs0",
        f"After the second instability's onset (t = {{{p}t_second:.0f}}) D has {{{p}mean_after:.3g}} pairs on "
        f"average, more than the {{{p}pairs0:.0f}} at t = 0: pairs are born, as in the paper.",
        f"After the second instability's onset (t = {{{p}t_second:.0f}}) D has {{{p}mean_after:.3g}} pairs on "
        f"average, not more than the {{{p}pairs0:.0f}} at t = 0 (the paper: many pairs are born).",
        when_missing=f"No second instability in this run; after the end of the growth D has "
        f"{{{p}mean_after_end:.3g}} pairs on average."
        if np.isfinite(n[f"{p}mean_after_end"])
        else "No second instability in this run.",
        **{f"{p}{k}": n[f"{p}{k}"] for k in ("mean_after", "pairs0", "t_second", "mean_after_end")},
    )


def _run_lines(n: dict, p: str, r: RunSpectrum) -> list:
    return [
        f"{r.times.size} dense spectra (log- and linearly spaced in time) of D along the run from step {r.step} "
        f"(λ = {r.lam.real:.6f} + {r.lam.imag:.4e} i).",
        compare(
            f"{p}pairs0",
            "<=",
            "one",
            "It starts with a single complex pair, as the paper's.",
            f"It starts with {{{p}pairs0:.0f}} complex pairs (the paper's start: one).",
            **{f"{p}pairs0": n[f"{p}pairs0"]},
            one=1.0,
        ),
        _vanishing(n, p),
        _births(n, p),
        f"Largest number of pairs: {n[p + 'max_pairs']} (t = {n[p + 't_max_pairs']:.1f}); {n[p + 'pairs_end']} at the end.",
    ]


def describe(m: TrajectorySpectrum, preset: Preset) -> Description:
    n = numbers(m)
    measured = [f"(a) The paper's start: {m.why}."] + _run_lines(n, "", m.single)
    measured += ["(b) The primary kicked state of Figs. 5-7:"] + _run_lines(n, "primary_", m.primary)
    diffs = [c for c in measured if getattr(c, "left", "") == "pairs0" and c.relation != "<="]
    return Description(measured, diffs)
