"""Fig. 8: the complex pairs of D along the Newtonian run, and the kicked
pair followed until it is gone."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...spectrum import stored_threshold
from ..claims import compare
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


@dataclass(frozen=True)
class TrajectorySpectrum:
    numbers: SpectrumNumbers
    n: int
    times: np.ndarray  # of the spectra
    counts: np.ndarray  # complex pairs in each
    points_t: np.ndarray  # (time, Im lambda) of every pair of every spectrum
    points_im: np.ndarray
    tracked: np.ndarray  # Im lambda of the kicked pair (nan once gone)
    t_end: float
    t_second: float
    t_last: float  # the kicked pair is last seen


def _complex_part(s) -> np.ndarray:
    """The Im > 0 eigenvalues of a stored spectrum, by the threshold granstab.spectrum stores them with."""
    s = np.asarray(s)
    return s[s.imag > stored_threshold(s)]


def _track_pair(spectra, lam0):
    """Im of the spectrum's eigenvalue that continues the kicked pair (nan once gone)."""
    out = []
    lost = False
    for s in spectra:
        if lost:
            out.append(np.nan)
            continue
        c = _complex_part(s)
        if c.size:
            j = int(np.argmin(np.abs(c - lam0)))
            ok = abs(c[j] - lam0) < max(0.5 * lam0.imag, 1e-3 * abs(lam0))
            out.append(c[j].imag if ok else np.nan)
            lost = not ok
        else:
            out.append(np.nan)
            lost = True
    return np.array(out)


def measure(out, preset: Preset) -> TrajectorySpectrum:
    ks = read_kicked_state(out)
    tr = read_trajectory(out, FILES["newton"])
    ph = plateau_phases(tr)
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
    tracked = _track_pair(tr.spectrum, ks.lam)
    alive = np.isfinite(tracked)
    gone = np.flatnonzero(~alive)
    kmax = int(np.argmax(per_spectrum))
    after, after_end = ts > ph.t_second, ts > ph.t_end
    numbers = SpectrumNumbers(
        pairs0=int(per_spectrum[0]),
        t_gone=float(ts[gone[0]]) if gone.size else float("nan"),
        t_end=ph.t_end,
        max_pairs=int(per_spectrum[kmax]),
        t_max_pairs=float(ts[kmax]),
        pairs_end=int(per_spectrum[-1]),
        mean_after=float(per_spectrum[after].mean()) if after.any() else float("nan"),
        mean_after_end=float(per_spectrum[after_end].mean()) if after_end.any() else float("nan"),
        t_last=float(ts[np.flatnonzero(alive)[-1]]) if alive.any() else float("nan"),
        t_second=float(ph.t_second),
    )
    return TrajectorySpectrum(
        numbers,
        ks.initial.n,
        ts,
        per_spectrum,
        np.array(pts_t),
        np.array(pts_im),
        tracked,
        ph.t_end,
        ph.t_second,
        numbers.t_last,
    )


def draw(m: TrajectorySpectrum, out) -> str:
    ts = m.times
    left = ts[ts > 0].min() * 0.5  # t = 0 is drawn here
    fig, ax = new_figure(2, 1, size=(7.5, 7.5), sharex=True, height_ratios=[2, 1])
    tp = np.maximum(m.points_t, left) if m.points_t.size else m.points_t
    ax[0, 0].loglog(tp, m.points_im, ".", color="0.35", ms=3, label="Im λ of every complex pair")
    alive = np.isfinite(m.tracked)
    ax[0, 0].loglog(
        np.maximum(ts[alive], left), m.tracked[alive], "o", mfc="none", color="C3", ms=5, label="the kicked pair"
    )
    ax[0, 0].set_ylabel("Im λ > 0")
    ax[0, 0].set_title(f"(a) imaginary parts of the {3 * m.n} eigenvalues of D along the Newtonian run", fontsize=10)
    ax[0, 0].legend(fontsize=8, loc="lower left")
    ax[1, 0].step(np.maximum(ts, left), m.counts, where="post", color="C0")
    ax[1, 0].set_ylabel("complex pairs")
    ax[1, 0].set_xlabel("t (t = 0 drawn at the left edge)")
    ax[1, 0].set_title("(b) number of complex pairs", fontsize=10)
    for r in range(2):
        vlines(ax[r, 0], [m.t_end, m.t_second])
    return save_figure(fig, out, 8)


def _vanishing(n: SpectrumNumbers):
    """When the kicked pair is last seen, against the end of the exponential growth."""
    if np.isnan(n.t_gone) and np.isfinite(n.t_last):
        return compare(
            "t_gone",
            ">",
            "t_end",
            "",
            "",
            when_missing="The kicked pair is seen in every spectrum, up to t = {t_last:.1f} (t_end = {t_end:.0f}): "
            "it outlives the growth (the paper: it vanishes as the growth ends).",
            t_gone=n.t_gone,
            t_end=n.t_end,
            t_last=n.t_last,
        )
    return compare(
        "t_last",
        "<=",
        "t_end",
        "The kicked pair is last seen at t = {t_last:.1f}, before the end of the exponential growth "
        "(t_end = {t_end:.0f}), and first missing at t = {t_gone:.1f}: it vanishes as the growth ends, to within "
        "the spacing of the spectra, as in the paper.",
        "The kicked pair is still seen at t = {t_last:.1f}, after the end of the exponential growth "
        "(t_end = {t_end:.0f}), and first missing at t = {t_gone:.1f}: it outlives the growth (the paper: it "
        "vanishes as the growth ends).",
        when_missing="The kicked pair is not found in the spectrum at t = 0.",
        t_last=n.t_last,
        t_end=n.t_end,
        t_gone=n.t_gone,
    )


def describe(m: TrajectorySpectrum, preset: Preset) -> Description:
    n = m.numbers
    measured = [
        f"{m.times.size} dense spectra (log- and linearly spaced in time) of D at the moving states; {n.pairs0} "
        f"complex pairs at t = 0.",
        _vanishing(n),
        compare(
            "mean_after",
            ">",
            "pairs0",
            "After the second instability's onset (t = {t_second:.0f}) D has {mean_after:.3g} pairs on average, "
            "more than the {pairs0:.0f} at t = 0: pairs are born, as in the paper.",
            "After the second instability's onset (t = {t_second:.0f}) D has {mean_after:.3g} pairs on average, "
            "not more than the {pairs0:.0f} at t = 0 (the paper: many pairs are born).",
            when_missing="No second instability in this run; after the end of the growth D has "
            "{mean_after_end:.3g} pairs on average.",
            mean_after=n.mean_after,
            pairs0=n.pairs0,
            t_second=n.t_second,
            mean_after_end=n.mean_after_end,
        ),
        f"At most {n.max_pairs} pairs (t = {n.t_max_pairs:.0f}); {n.pairs_end} at the end.",
    ]
    return Description(measured, [])
