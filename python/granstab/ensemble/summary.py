"""Statistics over the run files of an ensemble, per group of identical
parameters (the runs DIR/runs/<group>_seed<k>.h5 of one group differ only
in their seed), with bootstrap error bars, written to DIR/summary.h5 and
reported in DIR/report.md with PNG plots (granstab.ensemble.report).

Every error bar is the standard deviation of the statistic over bootstrap
resamples of the runs of a group (runs drawn with replacement; a run's
events and pairs stay together), with a fixed seed, so a summary is the
same each time it is made. Only finished runs are counted.

Per group: the first-birth strain gamma_c1 of each run (NaN: no birth);
per AQS step the mean (and spread) over runs of sigma_xy, pressure, z, the
sliding fraction of contacts, complex pairs per mode (n_pairs / 3N) and the
largest omega_i; births and deaths per unit strain and per mode; the
square-root exponents of the events (real and complex side: median and
the 16-84 % half-width); the omega_i of every pair found. Across groups
that differ only in N: mean gamma_c1 vs N, a log-log fit and the
bootstrap error of its exponent.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..bracketing import EVENT_BIRTH, EVENT_DEATH
from ..storage import RunFile
from .sweep import group_hash

SUMMARY = "summary.h5"
RESAMPLES = 1000
BOOTSTRAP_SEED = 0
CURVES = ("sigma_xy", "pressure", "z", "sliding_fraction", "pairs_per_mode", "max_omega_i")


def bootstrap(samples, statistic, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """Standard deviation of statistic(list of samples) over resamples of
    the samples drawn with replacement (NaN with fewer than 2 samples)."""
    samples = list(samples)
    if len(samples) < 2:
        return np.asarray(np.nan * np.asarray(statistic(samples)))
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(samples), size=(resamples, len(samples)))
    values = np.array([statistic([samples[i] for i in row]) for row in idx], float)
    return np.nanstd(values, axis=0, ddof=1)


def _mean(xs):
    xs = np.asarray(xs, float)
    xs = xs[np.isfinite(xs)]
    return float(xs.mean()) if xs.size else math.nan


def _pooled(per_run, stat):
    pooled = np.concatenate([np.asarray(x, float) for x in per_run]) if per_run else np.zeros(0)
    return stat(pooled) if pooled.size else math.nan


def _half_width(x):
    lo, hi = np.percentile(x, [16, 84])
    return 0.5 * (hi - lo)


@dataclass
class Group:
    """The finished runs of one group and their statistics."""

    name: str
    scene: dict
    protocol: dict
    seeds: list = field(default_factory=list)
    runs: list = field(default_factory=list)  # RunFile.read() of each run
    stats: dict = field(default_factory=dict)
    curves: dict = field(default_factory=dict)
    pooled: dict = field(default_factory=dict)

    @property
    def modes(self) -> int:
        return 3 * int(self.scene["n"])


def first_birth(run: dict) -> float:
    """gamma_c of the first birth of a complex pair (NaN: none)."""
    ev = run["events"]
    if not len(ev.get("kind", [])):
        return math.nan
    births = np.asarray(ev["gamma_c"])[np.asarray(ev["kind"]) == EVENT_BIRTH]
    return float(births.min()) if births.size else math.nan


def rates(run: dict, modes: int) -> tuple[float, float]:
    """Births and deaths per unit strain and per mode over the run's strain range."""
    rec, ev = run["records"], run["events"]
    span = float(rec["gamma"][-1] - rec["gamma"][0])
    kinds = np.asarray(ev.get("kind", []))
    per = span * modes
    return float(np.sum(kinds == EVENT_BIRTH)) / per, float(np.sum(kinds == EVENT_DEATH)) / per


def step_columns(run: dict, modes: int) -> dict:
    """The per-step quantities of CURVES for one run."""
    rec = run["records"]
    contacts = np.asarray(rec["contacts"], float)
    return {
        "gamma": np.asarray(rec["gamma"], float),
        "sigma_xy": np.asarray(rec["sigma_xy"], float),
        "pressure": np.asarray(rec["pressure"], float),
        "z": np.asarray(rec["z"], float),
        "sliding_fraction": np.divide(
            np.asarray(rec["sliding"], float), contacts, out=np.zeros_like(contacts), where=contacts > 0
        ),
        "pairs_per_mode": np.asarray(rec["n_pairs"], float) / modes,
        "max_omega_i": np.asarray(rec["max_omega_i"], float),
    }


def _finite(x):
    x = np.asarray(x, float)
    return x[np.isfinite(x)]


def compute(group: Group) -> Group:
    """Fill group.stats, .curves and .pooled from group.runs."""
    runs, modes, s = group.runs, group.modes, group.stats
    g1 = [first_birth(r) for r in runs]
    s["runs"] = len(runs)
    s["runs_with_birth"] = int(np.sum(np.isfinite(g1)))
    # runs without a birth up to gamma_max are censored: the mean is over those with one
    s["gamma_c1_mean"], s["gamma_c1_err"] = _mean(g1), float(bootstrap(_finite(g1), _mean))
    s["gamma_c1_median"] = float(np.median(_finite(g1))) if s["runs_with_birth"] else math.nan
    rd = np.array([rates(r, modes) for r in runs])
    for k, name in enumerate(("birth_rate", "death_rate")):
        s[name], s[name + "_err"] = float(rd[:, k].mean()), float(bootstrap(rd[:, k], np.mean))
    exps = {side: [_finite(r["events"].get(f"x_{side}", [])) for r in runs] for side in ("real", "complex")}
    for side, per_run in exps.items():
        med = lambda xs: _pooled(xs, np.median)
        s[f"x_{side}_median"], s[f"x_{side}_median_err"] = med(per_run), float(bootstrap(per_run, med))
        s[f"x_{side}_spread"] = _pooled(per_run, _half_width)
        group.pooled[f"x_{side}"] = np.concatenate(per_run) if per_run else np.zeros(0)
    group.pooled["omega_i"] = np.concatenate([np.asarray(r["pairs"].get("omega_i", []), float) for r in runs])
    group.pooled["gamma_c1"] = np.asarray(g1, float)
    cols = [step_columns(r, modes) for r in runs]
    steps = min(len(c["gamma"]) for c in cols)  # runs stopped early (births) end sooner
    group.curves["gamma"] = cols[0]["gamma"][:steps]
    for name in CURVES:
        table = np.array([c[name][:steps] for c in cols])
        group.curves[name + "_mean"] = table.mean(axis=0)
        group.curves[name + "_std"] = table.std(axis=0, ddof=1) if len(cols) > 1 else np.full(steps, np.nan)
        group.curves[name + "_err"] = bootstrap(list(table), lambda rows: np.mean(rows, axis=0))
    return group


def load_groups(out) -> list[Group]:
    """The finished runs under DIR/runs, grouped by their file names."""
    groups: dict[str, Group] = {}
    for path in sorted((Path(out) / "runs").glob("*_seed*.h5")):
        try:
            run = RunFile(str(path)).read()
        except (OSError, ValueError, KeyError):
            continue  # corrupt: granstab.ensemble.runs reports it
        if not (run["checkpoint"] or {}).get("finished"):
            continue
        name = path.stem.rsplit("_seed", 1)[0]
        g = groups.setdefault(name, Group(name, run["scene"], run["protocol"]))
        g.seeds.append(int(run["scene"]["seed"]))
        g.runs.append(run)
    return [compute(g) for g in groups.values()]


def _family(g: Group) -> str:
    """Groups that differ only in N form a family."""
    return group_hash({k: v for k, v in g.scene.items() if k != "n"}, g.protocol)


def scaling(groups: list[Group]) -> list[dict]:
    """Per family with >= 2 values of N: mean gamma_c1 vs N and the fit
    log gamma_c1 = log A + b log N, with the bootstrap error of b (runs
    resampled within each group)."""
    families: dict[str, list[Group]] = {}
    for g in groups:
        if g.stats["runs_with_birth"]:
            families.setdefault(_family(g), []).append(g)
    out = []
    for fam, members in families.items():
        members.sort(key=lambda g: int(g.scene["n"]))
        ns = np.array([int(g.scene["n"]) for g in members], float)
        if len(set(ns)) < 2:
            continue
        samples = [_finite(g.pooled["gamma_c1"]) for g in members]
        b, log_a = np.polyfit(np.log(ns), np.log([g.stats["gamma_c1_mean"] for g in members]), 1)
        rng = np.random.default_rng(BOOTSTRAP_SEED)
        slopes = []
        for _ in range(RESAMPLES):
            means = [_mean(x[rng.integers(0, len(x), len(x))]) for x in samples]
            if all(np.isfinite(means)) and min(means) > 0:
                slopes.append(np.polyfit(np.log(ns), np.log(means), 1)[0])
        out.append(
            {
                "family": fam,
                "groups": [g.name for g in members],
                "n": ns,
                "gamma_c1_mean": np.array([g.stats["gamma_c1_mean"] for g in members]),
                "gamma_c1_err": np.array([g.stats["gamma_c1_err"] for g in members]),
                "exponent": float(b),
                "exponent_err": float(np.std(slopes, ddof=1)) if len(slopes) > 1 else math.nan,
                "prefactor": float(np.exp(log_a)),
            }
        )
    return out


def _attrs(h, d: dict):
    for k, v in d.items():
        h.attrs[k] = v


def write(out, groups: list[Group], fits: list[dict]) -> Path:
    """DIR/summary.h5: /groups/<group>/{scene, protocol attrs; stats attrs;
    seeds, curves/<name>, pooled/<name>} and /scaling/<family>."""
    path = Path(out) / SUMMARY
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = "granstab-ensemble-summary-1"
        f.attrs["resamples"], f.attrs["bootstrap_seed"] = RESAMPLES, BOOTSTRAP_SEED
        for g in groups:
            h = f.create_group(f"groups/{g.name}")
            _attrs(h.create_group("scene"), g.scene)
            _attrs(h.create_group("protocol"), g.protocol)
            _attrs(h, g.stats)
            h["seeds"] = np.asarray(g.seeds)
            for sub, d in (("curves", g.curves), ("pooled", g.pooled)):
                for k, v in d.items():
                    h[f"{sub}/{k}"] = v
        for fit in fits:
            h = f.create_group(f"scaling/{fit['family']}")
            h.attrs["groups"] = fit["groups"]
            for k in ("exponent", "exponent_err", "prefactor"):
                h.attrs[k] = fit[k]
            for k in ("n", "gamma_c1_mean", "gamma_c1_err"):
                h[k] = fit[k]
    os.replace(tmp, path)
    return path


def summarize(out) -> Path:
    """DIR/summary.h5, DIR/report.md and DIR/plots/*.png from the finished
    run files under DIR/runs; returns the path of summary.h5."""
    from .report import write_report

    groups = load_groups(out)
    fits = scaling(groups)
    path = write(out, groups, fits)
    write_report(out, groups, fits)
    return path
