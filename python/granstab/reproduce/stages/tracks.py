"""Which complex pair of an AQS run Fig. 3 follows: one born and dead inside
the run, with clean square-root collisions and a smooth eigenvalue."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...bracketing import EVENT_BIRTH, EVENT_DEATH
from ...storage import RunData

SQUARE_ROOT_SLACK = 0.15  # a collision is square-root like when its fitted exponent is within this of 1/2
MIN_LIFE_STEPS = 6  # grid steps a chosen pair lives at least


@dataclass(frozen=True)
class PairChoice:
    """The pair followed by Fig. 3: its track id, its birth and death (rows of
    the run's event table), whether both collisions are square-root like, and
    its largest step-to-step change of lambda relative to its largest Im lambda."""

    track: int
    birth: dict
    death: dict
    clean: bool
    jump: float


def event_rows(run: RunData) -> list[dict]:
    """The run's event table as one dict (column -> value) per event."""
    ev = run["events"]
    if not ev:
        return []
    cols = list(ev.keys())
    return [
        {c: ev[c][k].item() if hasattr(ev[c][k], "item") else ev[c][k] for c in cols} for k in range(len(ev["kind"]))
    ]


def _square_root_like(x) -> bool:
    return bool(np.isfinite(x) and abs(x - 0.5) < SQUARE_ROOT_SLACK)


@dataclass(frozen=True)
class _Candidate:
    choice: PairChoice
    life: float  # in strain
    steps: int  # grid steps lived


def _candidate(run: RunData, track: int, birth: dict, death: dict) -> _Candidate:
    """One pair born and dead in the run."""
    xs = [birth["x_real"], birth["x_complex"], death["x_real"], death["x_complex"]]
    clean = all(_square_root_like(x) for x in xs if np.isfinite(x)) and sum(np.isfinite(xs)) >= 3
    pairs = run["pairs"]
    sel = pairs["track"] == track
    lam = pairs["re"][sel] + 1j * pairs["im"][sel]
    jump = float(np.max(np.abs(np.diff(lam))) / np.max(lam.imag)) if lam.size >= 2 else np.inf
    choice = PairChoice(int(track), birth, death, bool(clean), jump)
    return _Candidate(choice, death["gamma_c"] - birth["gamma_c"], int(lam.size))


def choose_pair_track(run: RunData) -> PairChoice:
    """Fig. 3: a pair born and dead inside the run, both collisions square-root
    like (the fitted exponents within 0.15 of 1/2), living at least 6 grid
    steps, whose eigenvalue moves most smoothly from step to step (the largest
    step-to-step change of lambda relative to its largest Im lambda: jumps
    come from contacts opening or closing); else the longest-lived pair."""
    rows = event_rows(run)
    births = {r["track"]: r for r in rows if r["kind"] == EVENT_BIRTH}
    deaths = {r["track"]: r for r in rows if r["kind"] == EVENT_DEATH}
    cands = [_candidate(run, t, b, deaths[t]) for t, b in births.items() if t in deaths]
    if not cands:
        raise ValueError("Fig. 3: no pair is both born and dead within the main AQS run; raise gamma_max")
    good = [c for c in cands if c.choice.clean and c.steps >= MIN_LIFE_STEPS]
    if good:
        return min(good, key=lambda c: (c.choice.jump, -c.life)).choice
    return max(cands, key=lambda c: (c.choice.clean, c.life)).choice
