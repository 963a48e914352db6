"""The states of the main AQS run worth a kick along their dominant pair,
ranked by the length of the linear regime the kick would have."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ...dynamics import linear_horizon
from ...packing import Packing
from ...progress import Stages
from ...spectrum import eigenvector
from ...state import PackingState
from ..presets import Preset
from ..runs import read_run, replay, replay_steps

DOMINANCE = 0.8  # the next pair's omega_i is at most this fraction of the dominant one's
MIN_EFOLDS = 4.0  # e-folds of linear regime a candidate needs, to fit a growth rate
DISTINCT = 0.2  # candidates' omega_i differ by more than this in log


@dataclass(frozen=True)
class KickCandidate:
    """One AQS step and its dominant pair (the largest omega_i = Im sqrt(lambda))."""

    step: int
    lam_table: complex  # the pair's eigenvalue in the run's pairs table
    omega_i: float
    ratio: float  # omega_i / omega_r
    second: float  # the next pair's omega_i over this one's
    n_pairs: int
    state: PackingState  # the packing at the step
    identical: bool  # the replay matched the records bit for bit up to this step
    efolds: float = float("nan")  # omega_i times the linear horizon
    why: str = ""  # how the candidates were chosen


def _dominant_pair(p: Packing, step: int, pairs: dict, identical: bool) -> tuple[KickCandidate, complex] | None:
    m = pairs["step"] == step
    if not m.any():
        return None
    lam = pairs["re"][m] + 1j * pairs["im"][m]
    w = np.sqrt(lam)
    k = int(np.argmax(w.imag))
    rest = np.sort(w.imag)[::-1]
    second = float(rest[1]) if rest.size > 1 else 0.0
    om = w[k]
    cand = KickCandidate(
        step=step,
        lam_table=complex(lam[k]),
        omega_i=float(om.imag),
        ratio=float(om.imag / om.real),
        second=second / float(om.imag),
        n_pairs=int(m.sum()),
        state=p.state,
        identical=identical,
    )
    return cand, lam[k]


def _slow_dominant_steps(run_path: str, preset: Preset, prog: Stages | None):
    """(steps whose dominant pair is a slow spiral, clearly dominant, with its
    e-folds of linear regime; the step of the largest omega_i)."""
    d = read_run(run_path)
    pairs, rec = d["pairs"], d["records"]
    if not len(pairs.get("step", [])):
        raise ValueError("dynamics: the main AQS run has no complex pair at any step")
    found, best_any = [], None
    identical = True
    bar = (prog if prog is not None else Stages(enabled=False)).bar(
        len(rec["gamma"]), "replay for the kick states", whole=False
    )
    for step, p, same in replay_steps(run_path):
        identical &= same
        found_here = _dominant_pair(p, step, pairs, identical)
        bar.update(1)
        if found_here is None:
            continue
        entry, lam = found_here
        if best_any is None or entry.omega_i > best_any.omega_i:
            best_any = entry
        if entry.ratio > preset.max_ratio or entry.second > DOMINANCE:
            continue
        ep = eigenvector(p, None, lam)
        h = linear_horizon(p, ep.value, ep.right, preset.kick_amplitude)
        found.append(dataclasses.replace(entry, efolds=float(h.t * entry.omega_i)))
    bar.close()
    return found, best_any


def rank_kick_states(run_path: str, preset: Preset, prog: Stages | None = None) -> list[KickCandidate]:
    """Candidate states for the kick, from a replay of the AQS run: the steps
    whose dominant pair (largest omega_i) is a slow spiral (omega_i / omega_r
    <= preset.max_ratio; the paper's is 6e-5) and clearly dominant (the next
    pair's omega_i <= 0.8 of it), ranked by the number of e-folds omega_i t_h
    of its linear regime, t_h from dynamics.linear_horizon (the time at which
    a contact's overlap or slip margin has changed by 10 %, for the preset's
    kick amplitude). Up to `kicks` candidates with distinct omega_i (20 %
    apart) are returned, best first; if no step qualifies, the step with the
    largest omega_i."""
    found, best_any = _slow_dominant_steps(run_path, preset, prog)
    # the linear regime must end well inside the longest run, with enough e-folds to fit
    t_limit = 0.25 * preset.t_long_max
    fits = [e for e in found if e.efolds >= MIN_EFOLDS and e.efolds / e.omega_i <= t_limit]
    if fits:
        found = sorted(fits, key=lambda e: (-e.efolds, e.step))
    else:  # none ends in time: the shortest linear regimes
        found = sorted(found, key=lambda e: (e.efolds / e.omega_i, e.step))
    chosen: list[KickCandidate] = []
    for e in found:
        if all(abs(math.log(e.omega_i / c.omega_i)) > DISTINCT for c in chosen):
            chosen.append(e)
        if len(chosen) == preset.kicks:
            break
    if not chosen:
        chosen = [dataclasses.replace(best_any, efolds=float("nan"))]
    why = (
        (
            f"{len(found)} steps with ω_i/ω_r <= {preset.max_ratio}, a clearly dominant pair and a linear regime "
            f"(linear_horizon) of at least 4 e-folds ending before t = {t_limit:g}; ranked by its "
            f"e-folds, up to {preset.kicks} with distinct ω_i"
        )
        if found
        else "largest omega_i (no step met the ratio and dominance criteria)"
    )
    return [dataclasses.replace(c, why=why) for c in chosen]


def fewest_pairs_state(run_path: str, preset: Preset) -> KickCandidate:
    """The paper's start for Fig. 8: a state of the main AQS run with a
    single complex pair (else with the fewest), among those the one whose
    pair grows fastest (the shortest run to the end of its growth), as a
    replay of the run to that step."""
    pairs = read_run(run_path)["pairs"]
    if not len(pairs.get("step", [])):
        raise ValueError("dynamics: the main AQS run has no complex pair at any step")
    steps, counts = np.unique(pairs["step"], return_counts=True)
    fewest = steps[counts == counts.min()]
    rate = {int(s): float(np.max(pairs["omega_i"][pairs["step"] == s])) for s in fewest}
    step = max(rate, key=lambda s: (rate[s], -s))
    p, identical = replay(run_path, step)
    found = _dominant_pair(p, step, pairs, identical)
    if found is None:
        raise ValueError(f"dynamics: step {step} of the main AQS run has no pair in its replay")
    why = (
        f"the step of the main run with {int(counts.min())} complex pair(s), the fewest of any step "
        f"({fewest.size} such steps; the one whose pair grows fastest)"
    )
    return dataclasses.replace(found[0], why=why)
