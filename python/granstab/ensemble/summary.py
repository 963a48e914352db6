"""Statistics over the run files of an ensemble, per group of identical
parameters (the runs DIR/runs/<group>_seed<k>.h5 of one group differ only
in their seed), with bootstrap error bars (granstab.ensemble.bootstrap),
written to DIR/summary.h5 and reported in DIR/report.md with PNG plots
(granstab.ensemble.report). Only finished runs are counted; groups are
listed in the order of their parameters (N first).

Per group: the first-birth strain gamma_c1 as a censored survival analysis
(granstab.ensemble.onset: Kaplan-Meier median, band, quartiles, the
censored fraction); per AQS step the mean (and spread) over runs of
sigma_xy, pressure, z, the sliding fraction of contacts, complex pairs per
mode (n_pairs / 3N) and the largest omega_i; births and deaths per unit
strain and per mode; the square-root exponents of the events (real and
complex side: median and the 16-84 % half-width); the omega_i of every
pair found. Across groups that differ only in N: the Kaplan-Meier median
of gamma_c1 vs N, a log-log fit and the bootstrap error of its exponent.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..bracketing import EVENT_BIRTH, EVENT_DEATH
from ..storage import RunFile
from .bootstrap import BOOTSTRAP_SEED, RESAMPLES, bootstrap, generator
from .onset import CensoredOnsetWarning, Onsets, Survival, censoring_warning, fit_power_law, statistics
from .report import write_report
from .sweep import group_hash

SUMMARY = "summary.h5"
FORMAT = "granstab-ensemble-summary-2"
CURVES = ("sigma_xy", "pressure", "z", "sliding_fraction", "pairs_per_mode", "max_omega_i")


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
    survival: Survival | None = None
    replicates: dict = field(default_factory=dict)  # statistic -> its bootstrap replicates
    warning: str | None = None

    @property
    def modes(self) -> int:
        return 3 * int(self.scene["n"])

    def parameter(self, key: str):
        """A scene or protocol parameter, as a plain comparable value."""
        v = self.scene[key] if key in self.scene else self.protocol[key]
        if isinstance(v, np.ndarray):
            return tuple(v.tolist())
        return v.item() if isinstance(v, np.generic) else v

    def label(self, keys: list[str]) -> str:
        return ", ".join(f"{k}={self.parameter(k)}" for k in keys)


def varying(groups: list[Group]) -> list[str]:
    """The parameters whose value differs between groups (seed aside), N
    first, then by name: the order groups are listed in."""
    values: dict[str, set] = {}
    for g in groups:
        for k in [*g.scene, *g.protocol]:
            if k != "seed":
                values.setdefault(k, set()).add(str(g.parameter(k)))
    keys = sorted(k for k, vals in values.items() if len(vals) > 1 and k != "n")
    return ["n", *keys]


def onsets(runs: list[dict]) -> Onsets:
    """Each run's gamma_c1, or (censored) the last strain it reached."""
    g1 = np.array([first_birth(r) for r in runs], float)
    last = np.array([float(r["records"]["gamma"][-1]) for r in runs], float)
    born = np.isfinite(g1)
    return Onsets(np.where(born, g1, last), born)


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


def _onset_stats(group: Group):
    """group.stats of gamma_c1 (granstab.ensemble.onset.statistics), its
    survival curve, bootstrap replicates and censoring warning."""
    obs = onsets(group.runs)
    s, group.survival, group.replicates["gamma_c1_survival_median"] = statistics(obs, generator(int(group.name, 16)))
    group.stats.update(s)
    group.stats["runs_with_birth"] = int(obs.born.sum())
    group.stats["gamma_max"] = float(group.protocol["gamma_max"])
    # for comparison only: the mean over the runs with a birth, biased low under censoring
    births = obs.strain[obs.born]
    group.stats["gamma_c1_mean_of_births"] = float(births.mean()) if births.size else math.nan
    group.pooled["gamma_c1"] = np.where(obs.born, obs.strain, np.nan)
    group.warning = censoring_warning(f"N = {group.scene['n']} (group {group.name})", obs, group.stats)


def compute(group: Group) -> Group:
    """Fill group.stats, .curves, .pooled and the onset statistics from group.runs."""
    runs, modes, s = group.runs, group.modes, group.stats
    s["runs"] = len(runs)
    _onset_stats(group)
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
    return [compute(g) for g in in_parameter_order(list(groups.values()))]


def in_parameter_order(groups: list[Group]) -> list[Group]:
    """Sorted by the parameters that vary (varying()): N, then the others
    by name; numbers by value, other values by their text."""
    keys = varying(groups)

    def comparable(v):
        return (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))

    return sorted(groups, key=lambda g: tuple(comparable(g.parameter(k)) for k in keys))


def _family(g: Group) -> str:
    """Groups that differ only in N form a family."""
    return group_hash({k: v for k, v in g.scene.items() if k != "n"}, g.protocol)


def scaling(groups: list[Group]) -> list[dict]:
    """Per family with >= 2 values of N whose median gamma_c1 is defined:
    the Kaplan-Meier medians vs N and the fit gamma_c1 = A N^b in log-log,
    with the bootstrap error of b (the runs of each group resampled,
    censored ones included: the groups' own replicates of their median)."""
    families: dict[str, list[Group]] = {}
    for g in groups:
        families.setdefault(_family(g), []).append(g)
    out = []
    for fam, members in families.items():
        members.sort(key=lambda g: int(g.scene["n"]))
        fitted = [g for g in members if math.isfinite(g.stats["gamma_c1_survival_median"])]
        ns = np.array([int(g.scene["n"]) for g in fitted], float)
        if len(set(ns)) < 2:
            continue
        medians = np.array([g.stats["gamma_c1_survival_median"] for g in fitted])
        fit = fit_power_law(ns, medians, [g.replicates["gamma_c1_survival_median"] for g in fitted])
        out.append(
            {
                "family": fam,
                "groups": [g.name for g in fitted],
                "left_out": [g.name for g in members if g not in fitted],
                "n": ns,
                "gamma_c1_survival_median": medians,
                "gamma_c1_survival_median_err": np.array([g.stats["gamma_c1_survival_median_err"] for g in fitted]),
                **fit,
            }
        )
    return out


def _attrs(h, d: dict):
    for k, v in d.items():
        h.attrs[k] = v


def write(out, groups: list[Group], fits: list[dict]) -> Path:
    """DIR/summary.h5: /groups/<group> in parameter order, each with
    {scene, protocol attrs; stats attrs; seeds, curves/<name>,
    pooled/<name>, survival/<curve>, bootstrap/<statistic>}, and
    /scaling/<family>."""
    path = Path(out) / SUMMARY
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["resamples"], f.attrs["bootstrap_seed"] = RESAMPLES, BOOTSTRAP_SEED
        every = f.create_group("groups", track_order=True)
        for g in groups:
            h = every.create_group(g.name)
            _attrs(h.create_group("scene"), g.scene)
            _attrs(h.create_group("protocol"), g.protocol)
            _attrs(h, g.stats)
            h["seeds"] = np.asarray(g.seeds)
            survival = vars(g.survival) if g.survival is not None else {}
            for sub, d in (
                ("curves", g.curves),
                ("pooled", g.pooled),
                ("survival", survival),
                ("bootstrap", g.replicates),
            ):
                for k, v in d.items():
                    h[f"{sub}/{k}"] = v
        for fit in fits:
            h = f.create_group(f"scaling/{fit['family']}")
            h.attrs["groups"], h.attrs["left_out"] = fit["groups"], fit["left_out"]
            for k in ("exponent", "exponent_err", "prefactor", "resamples_defined"):
                h.attrs[k] = fit[k]
            for k in ("n", "gamma_c1_survival_median", "gamma_c1_survival_median_err"):
                h[k] = fit[k]
    os.replace(tmp, path)
    return path


def summarize(out) -> Path:
    """DIR/summary.h5, DIR/report.md and DIR/plots/*.png from the finished
    run files under DIR/runs; returns the path of summary.h5."""
    groups = load_groups(out)
    for g in groups:
        if g.warning is not None:
            warnings.warn(g.warning, CensoredOnsetWarning, stacklevel=2)
    fits = scaling(groups)
    path = write(out, groups, fits)
    keys = varying(groups)
    write_report(out, groups, fits, {g.name: g.label(keys) for g in groups})
    return path
