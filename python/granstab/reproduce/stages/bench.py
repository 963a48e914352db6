"""Per-step costs at the full run's N (the quick preset measures them), and
the full run's time estimated from them."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

import numpy as np

from ...bracketing import probe_pair
from ...dynamics import follow, kick, kick_direction
from ...newton import mass_diagonal
from ...prepare import random_packing
from ...progress import Stages
from ...spectrum import dense_spectrum, eigenvector, eigs_near
from ..presets import PRESETS, SceneSpec
from ..runs import relax_to_tol, strain_step

#: relaxed probes per bracketed event at N = 500 (root-find ~6.4 + fit ~3.5,
#: benchmarks/bench_bracketing.py)
PROBES_PER_EVENT = 10
BENCH_TIME = 100.0  # time units of dynamics measured (each of full and sparse contact records)


def _timed(fn):
    t = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - t


def _measure(n: int, spec_full: SceneSpec, bar) -> dict:
    out = {"n": n, "load_before": list(os.getloadavg())}
    t = time.perf_counter()
    p = random_packing(n, phi=spec_full.phi, seed=spec_full.seed, model=spec_full.model())
    relax_to_tol(p)
    out["prepare"] = time.perf_counter() - t
    bar.update(1, postfix="prepared")
    step_seconds = []
    for _ in range(3):
        t = time.perf_counter()
        p = strain_step(p, spec_full.dgamma)
        step_seconds.append(time.perf_counter() - t)
    out["relax_step"] = float(np.mean(step_seconds))
    bar.update(1, postfix="relaxation")
    S, out["dense_spectrum"] = _timed(lambda: dense_spectrum(p))
    bar.update(1, postfix="dense spectrum")
    K, m = p.stiffness_matrix(), mass_diagonal(p)
    pairs = S.pairs
    lam = complex(pairs[0]) if pairs.size else complex(S.eigenvalues.real[S.eigenvalues.size // 2])
    ep, out["eigenvector"] = _timed(lambda: eigenvector(K, m, lam, left=False))
    bar.update(1, postfix="eigenvector")
    _, out["probe"] = _timed(lambda: probe_pair(p, lam, ep.right))
    bar.update(1, postfix="bracketing probe")
    _, out["eigs_near"] = _timed(lambda: eigs_near(K, m, lam.real, k=8))
    bar.update(1, postfix="eigs_near")
    q = p.copy()
    kick(q, kick_direction(q, mode="random", seed=0), 1e-8)
    tr = follow(q, BENCH_TIME, record_every=0.5)
    out["follow_per_time"] = tr.meta["seconds"] / BENCH_TIME
    tr = follow(q, BENCH_TIME, record_every=0.5, full_every=20)
    out["follow_per_time_light"] = tr.meta["seconds"] / BENCH_TIME
    bar.update(1, postfix="dynamics")
    out["pairs"] = int(pairs.size)
    return out


def stage_bench(n: int, path: str, prog: Stages, spec_full: SceneSpec) -> None:
    """Per-step costs at the full run's N, for its time estimate, into the
    JSON file `path`: a prepared packing, AQS steps (relaxation), one dense
    spectrum, one inverse-iteration eigenvector (the census does one per
    pair), one bracketing probe (bracketing.probe_pair: a sparse LU and a few
    solves), one eigs_near, and 2 x 100 time units of dynamics (full and
    sparse contact records)."""
    bar = prog.bar(7, "measurements", unit="measurement")  # updated between the timed parts
    out = _measure(n, spec_full, bar)
    bar.close()
    out["load_after"] = list(os.getloadavg())
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
    prog.say(
        f"  N = {n}: relax step {out['relax_step']:.3f} s, dense spectrum {out['dense_spectrum']:.2f} s, "
        f"eigenvector {out['eigenvector']:.3f} s, probe {out['probe']:.3f} s, "
        f"follow {out['follow_per_time'] * 1e3:.2f} ms per time unit (load average {out['load_before'][0]:.1f})"
    )


@dataclass(frozen=True)
class FullRunEstimate:
    """Seconds of each part of the full preset, and the per-step counts behind them."""

    aqs: float
    laws: float
    fig3: float
    dynamics: float
    total: float
    pairs_per_step: float
    events_per_step: float
    bracket_per_step: float
    step: float


def estimate_full(
    bench: dict, quick_pairs_per_step: float, quick_events_per_step: float, quick_n: int
) -> FullRunEstimate:
    """Seconds of the full preset from the per-step costs measured at its N
    (stage_bench), with the numbers of pairs and events per AQS step scaled
    from the quick run by N:
      AQS (2 runs): steps x (relax + dense spectrum + pairs x eigenvector
        + events x (PROBES_PER_EVENT x (probe + relax) + 2 probes)) [the
        root-find's and the fit's probes each relax one sub-step from the
        state before the step; the two step ends need no relaxation];
      Fig. 12: steps x (2 relaxations + 3 dense spectra);
      Fig. 3: points x (relax + eigs_near);
      the larger AQS run (Fig. 4): its steps at the main run's cost per step
        scaled by (N_large / N)^2.5 (dense spectra grow as N^3, relaxations
        and events more slowly);
      dynamics: kicks x (t_long_max x follow + spectra x dense spectrum) +
        1.5 x t_long_max x follow with sparse records (spiral, damped and
        harmonic runs) + the single-pair run (t_single_max x follow + spectra
        x dense spectrum)."""
    full = PRESETS["full"]
    steps = full.main.steps
    scale = full.main.n / max(quick_n, 1)
    pairs, events = quick_pairs_per_step * scale, quick_events_per_step * scale
    relax, dense = bench["relax_step"], bench["dense_spectrum"]
    step = relax + dense + pairs * bench["eigenvector"]
    bracket = events * (PROBES_PER_EVENT * (bench["probe"] + relax) + 2 * bench["probe"])
    aqs = 2 * steps * (step + bracket)
    if full.large is not None:
        aqs += full.large.steps * (step + bracket) * (full.large.n / full.main.n) ** 2.5
    laws = steps * (2 * relax + 3 * dense)
    fig3 = full.fig3_points * (relax + bench["eigs_near"])
    dyn = (
        full.kicks * (full.t_long_max * bench["follow_per_time"] + full.spectra * dense)
        + 1.5 * full.t_long_max * bench["follow_per_time_light"]
        + full.t_single_max * bench["follow_per_time"]
        + full.spectra * dense
    )
    total = aqs + laws + fig3 + dyn + 60.0
    return FullRunEstimate(aqs, laws, fig3, dyn, total, pairs, events, bracket, step)
