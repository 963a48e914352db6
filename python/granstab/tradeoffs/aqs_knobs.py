"""The AQS knobs, measured with granstab.aqs on one scene: the strain step
dgamma and the relaxation method (whole runs to GAMMA_PAIRS: gamma_c of the
first birth and the pair count there), the path dependence of gamma_c
(the same event on different strain-step paths), the bracketing precision
(one event re-bracketed), the relaxation tolerance (one AQS step) and the
census method (one state)."""

from __future__ import annotations

import math
import os
import time

import numpy as np

from ..aqs import AQSRun, Protocol, Scene
from ..bracketing import EVENT_BIRTH, bracket_events, summarize_event
from ..model import Model
from ..packing import Packing
from ..spectrum import census
from ..stepping import Relaxation, step
from ..storage import RunFile
from .result import Knob, Setting

GAMMA_PAIRS = 0.003
"""The strain at which the pair counts are compared (every AQS run ends there)."""
LAM_MATCH = 1e-3
"""Two events of different runs are the same event when they are of one kind
and their Re lambda_c agree within this fraction (and are mutual nearest)."""


def relax_of(proto: Protocol) -> Relaxation:
    """The relaxation AQSRun applies after each step of `proto`."""
    return Relaxation(proto.relax, proto.tol)


def run_aqs(scene: Scene, proto: Protocol, path: str, progress) -> dict:
    """A fresh AQS run to `path` (an old file is replaced, so its cost is
    measured): the run file's scene, protocol, records, events and
    checkpoint, its `path` and `cpu`, the run's CPU seconds."""
    if os.path.exists(path):
        os.remove(path)
    t = time.process_time()
    data = AQSRun(path, scene, proto, progress=progress).run()
    cpu = time.process_time() - t
    parts = ("scene", "protocol", "records", "events", "checkpoint")
    return {**{k: data[k] for k in parts}, "cpu": cpu, "path": path}


def first_birth(data: dict) -> dict:
    """The birth with the smallest gamma_c of a run: its index, gamma_c, Re lambda_c, step."""
    ev = data["events"]
    births = [i for i, kind in enumerate(ev.get("kind", [])) if kind == EVENT_BIRTH]
    if not births:
        return {"index": -1, "gamma_c": math.nan, "lam_c": math.nan, "step": -1}
    i = min(births, key=lambda k: ev["gamma_c"][k])
    return {"index": i, "gamma_c": float(ev["gamma_c"][i]), "lam_c": float(ev["lam_c"][i]), "step": int(ev["step"][i])}


def _run_setting(label: str, data: dict, ref: dict) -> Setting:
    fb, fb_ref = first_birth(data), first_birth(ref)
    rec, rec_ref = data["records"], ref["records"]
    values = {
        "gamma_c_first_birth": fb["gamma_c"],
        "lam_c_first_birth": fb["lam_c"],
        "pairs_at_gamma": int(rec["n_pairs"][-1]),
        "sigma_xy_at_gamma": float(rec["sigma_xy"][-1]),
        "steps": len(rec["gamma"]) - 1,
        "events": len(data["events"].get("kind", [])),
        "relax_iterations": int(np.sum(rec["relax_iterations"])),
    }
    errors = {
        "gamma_c_first_birth": abs(fb["gamma_c"] - fb_ref["gamma_c"]),
        "pairs_at_gamma": abs(values["pairs_at_gamma"] - int(rec_ref["n_pairs"][-1])),
        "sigma_xy_rel": abs(values["sigma_xy_at_gamma"] / float(rec_ref["sigma_xy"][-1]) - 1.0),
    }
    return Setting(label, data["cpu"], errors, values)


def run_knob(key, title, runs: dict, reference: str, why: str, note: str = "") -> Knob:
    """A knob whose settings are whole AQS runs to GAMMA_PAIRS (label -> run data)."""
    ref = runs[reference]
    settings = [_run_setting(label, data, ref) for label, data in runs.items()]
    return Knob(key, title, reference, why, "gamma_c_first_birth", settings, note=note)


# ------------------------------------------------------- path dependence
def match_events(a: dict, b: dict) -> list:
    """Pairs (i, j) of events of runs a and b that are the same event: same
    kind, mutual nearest Re lambda_c, agreeing within LAM_MATCH."""
    ea, eb = a["events"], b["events"]
    ka, kb = np.asarray(ea.get("kind", []), int), np.asarray(eb.get("kind", []), int)
    la, lb = np.asarray(ea.get("lam_c", []), float), np.asarray(eb.get("lam_c", []), float)

    def nearest(i, lam, kinds, lams, kind):
        cand = np.flatnonzero(kinds == kind)
        return int(cand[np.argmin(np.abs(lams[cand] - lam))]) if cand.size else -1

    out = []
    for i in range(ka.size):
        j = nearest(i, la[i], kb, lb, ka[i])
        if j >= 0 and nearest(j, lb[j], ka, la, kb[j]) == i and abs(la[i] - lb[j]) <= LAM_MATCH * abs(la[i]):
            out.append((i, j))
    return out


def path_dependence(runs: dict, reference: str, precision: float, name: str) -> dict:
    """How far gamma_c of the same event moves between paths (`name`: what
    differs between them, e.g. the strain step): for each run (label ->
    data) against `reference`, the events matched (match_events) and
    |delta gamma_c| (median, max, the worst event), also in steps of the
    finer path and in units of the bracketing precision."""
    ref = runs[reference]
    against: dict = {}
    out = {"name": name, "reference": reference, "precision": precision, "lam_match": LAM_MATCH, "against": against}
    for label, data in runs.items():
        if label == reference:
            continue
        pairs = match_events(ref, data)
        g_ref, g = np.asarray(ref["events"].get("gamma_c", []), float), np.asarray(data["events"].get("gamma_c", []))
        d = np.array([abs(g_ref[i] - g[j]) for i, j in pairs])
        finer = min(float(ref["protocol"]["dgamma"]), float(data["protocol"]["dgamma"]))
        row = {
            "events_reference": int(g_ref.size),
            "events": int(g.size),
            "matched": len(pairs),
            "finer_step": finer,
            "median": float(np.median(d)) if d.size else math.nan,
            "max": float(d.max()) if d.size else math.nan,
            "gamma_c": [float(g_ref[i]) for i, _ in pairs],
            "delta": d.tolist(),
        }
        if d.size:
            i, j = pairs[int(np.argmax(d))]
            row.update(
                worst_kind="birth" if int(ref["events"]["kind"][i]) == EVENT_BIRTH else "death",
                worst_gamma_reference=float(g_ref[i]),
                worst_gamma=float(g[j]),
                worst_lam_c=float(ref["events"]["lam_c"][i]),
                max_in_steps=row["max"] / finer,
                max_in_precision=row["max"] / precision,
            )
        against[label] = row
    return out


# ------------------------------------------------------------ one event
def replay_step(data: dict, step_no: int, proto: Protocol):
    """The AQSStep `step_no` of a run, recomputed from its initial state with
    granstab.stepping.step as AQSRun made it, and whether the replay equals
    the records bit for bit."""
    rf = RunFile(data["path"])
    model = Model.from_attrs(data["scene"])
    p = Packing.from_state(rf.state("initial"), model)
    relax = relax_of(proto)
    for _ in range(step_no - 1):
        p = step(p, proto.dgamma, relax).after
    s = step(p, proto.dgamma, relax)
    rec = data["records"]
    same = bool(s.after.shear_stress() == rec["sigma_xy"][step_no] and s.after.pressure() == rec["pressure"][step_no])
    return s, same


def precision_knob(data: dict, proto: Protocol, precisions, progress) -> Knob:
    """The first birth of a run re-bracketed at each precision from the same
    step: probes, CPU seconds and |gamma_c - gamma_c(finest)|."""
    fb = first_birth(data)
    if fb["index"] < 0:
        raise ValueError(f"precision knob: the run at dgamma = {proto.dgamma:g} has no birth up to {GAMMA_PAIRS}")
    s, same = replay_step(data, fb["step"], proto)
    before, after = s.before, s.after
    c = census(after, method="dense", vectors=True)
    k = int(np.argmin(np.abs(c.pairs.real - fb["lam_c"])))
    assert c.vectors is not None  # asked for
    lam, u = c.pairs[k], c.vectors[:, k]
    found = {}
    bar = progress.bar(len(precisions), "bracketing precision", unit="setting") if progress else None
    for prec in precisions:
        t = time.process_time()
        b = bracket_events(before, after.gamma, prec, s.relax, [(lam, u, True)], after=after)[0]
        cpu = time.process_time() - t
        step = (before.gamma, after.gamma)
        row = summarize_event(EVENT_BIRTH, 0, fb["step"], b.lo, b.hi, b.probes, step, precision=prec)
        found[prec] = (cpu, row.gamma_c, len(b.probes), b.hi - b.lo)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    finest = min(precisions)
    settings = [
        Setting(
            f"{prec:.0e}",
            cpu,
            {"gamma_c": abs(g - found[finest][1])},
            {"gamma_c": g, "probes": n, "bracket_width": w, "bound": 0.5 * (w + found[finest][3])},
        )
        for prec, (cpu, g, n, w) in found.items()
    ]
    again = found.get(proto.bracket_precision, (0, math.nan))[1]
    note = (
        f"the first birth (step {fb['step']} of the dgamma = {proto.dgamma:g} run) bracketed again from the "
        f"same step (replayed bit for bit: {same}); at the run's precision {proto.bracket_precision:.0e} "
        f"gamma_c = {again:.12g} against the run's {fb['gamma_c']:.12g} (the pair's vector comes from a "
        f"fresh census here, so the probes differ slightly)"
    )
    return Knob(
        "bracket_precision", "bracketing precision", f"{finest:.0e}", "the finest", "gamma_c", settings, note=note
    )


# ------------------------------------------------------------ one state
def tolerance_knob(p: Packing, dgamma: float, method: str, tols) -> Knob:
    """One AQS step of dgamma from `p`, relaxed by `method` to each tol:
    iterations, CPU seconds, and the errors of sigma_xy, of the spectrum of D
    and of the pair count against the tightest tol."""
    runs = {}
    for tol in tols:
        q = p.copy()
        q.shear(dgamma)
        t = time.process_time()
        r = Relaxation(method, tol).bind(p)(q)
        cpu = time.process_time() - t
        c = census(q, method="dense")
        runs[tol] = (cpu, r.iterations, q.shear_stress(), c.eigenvalues, int(c.pairs.size))
    tight = min(tols)
    _, _, s_ref, lam_ref, n_ref = runs[tight]
    settings = []
    for tol, (cpu, iters, s, lam, npairs) in runs.items():
        errors = {
            "sigma_xy_rel": abs(s / s_ref - 1.0),
            "spectrum_rel": float(np.abs(lam - lam_ref).max() / np.abs(lam_ref).max()),
            "pairs": abs(npairs - n_ref),
        }
        settings.append(Setting(f"{tol:.0e}", cpu, errors, {"iterations": iters, "pairs": npairs}))
    note = f"one AQS step of {dgamma:g} from the state at gamma = {p.gamma:.4g}, {method} relaxation"
    return Knob(
        "tol", "relaxation tolerance max|f|", f"{tight:.0e}", "the tightest", "sigma_xy_rel", settings, note=note
    )


def census_knob(p: Packing, k: int) -> Knob:
    """The complex pairs of one state by each census method against dense
    LAPACK: CPU seconds, pairs missed, and the largest error of those found."""
    ref = census(p, method="dense")
    want = ref.pairs
    ways: dict[str, dict] = {
        "dense": dict(method="dense"),
        "slicing": dict(method="slicing"),
        f"shift-invert k={k} near 0": dict(method="shift-invert", near=0.0, k=k),
    }
    settings = []
    for label, kw in ways.items():
        t = time.process_time()
        c = census(p, **kw)
        cpu = time.process_time() - t
        got = c.pairs
        dist = np.array([np.abs(got - w).min() for w in want]) if got.size else np.full(want.size, np.inf)
        tol = 1e3 * max(ref.threshold, c.threshold)
        missed = int(np.count_nonzero(dist > tol))
        found = dist[dist <= tol]
        errors = {"pairs_missed": missed, "eigenvalue_abs": float(found.max()) if found.size else 0.0}
        settings.append(Setting(label, cpu, errors, {"pairs": int(got.size), "complete": bool(c.complete)}))
    note = f"the state at gamma = {p.gamma:.4g}, {want.size} complex pairs by dense LAPACK"
    return Knob("census", "census method", "dense", "dense LAPACK (exact)", "pairs_missed", settings, note=note)
