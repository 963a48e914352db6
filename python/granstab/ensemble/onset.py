"""The strain of the first birth of a complex pair, gamma_c1, over the runs
of a group, as a survival analysis: a run that reached its last strain
without a birth is a right-censored observation there (its onset is later
than that, by an unknown amount), not a missing one. Averaging only the
runs that had a birth is biased low exactly where onsets are late.

The estimator is Kaplan-Meier's (scipy.stats.ecdf on scipy.stats.
CensoredData) with its pointwise confidence band (Greenwood's variance on
the log(-log S) scale); a quantile q of gamma_c1 is the first strain where
S <= 1 - q, and its band the same quantile of the band's curves. With every
censored run at the same gamma_max, the median is undefined (NaN) exactly
when more than half of the runs are censored. Bootstrap replicates of a
quantile come from resampled_quantile(), the same product-limit estimate
for many resamples at once."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .bootstrap import RESAMPLES, counts, error

CONFIDENCE = 0.95
# S <= 1 - q is tested with this slack: the product of KM factors that
# reaches 1/2 exactly can land a rounding error above it
_SLACK = 1e-12
# the censored share beyond which warn_censoring proposes a gamma_max: one
# that would give this share of runs with a birth at the observed rate
TARGET_BORN = 0.75


@dataclass(frozen=True)
class Onsets:
    """strain: each run's gamma_c1, or the strain it reached without a birth;
    born: True where a birth was seen (False: censored at `strain`)."""

    strain: np.ndarray
    born: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "strain", np.asarray(self.strain, float))
        object.__setattr__(self, "born", np.asarray(self.born, bool))

    @property
    def runs(self) -> int:
        return int(self.strain.size)

    @property
    def censored_fraction(self) -> float:
        return float(np.mean(~self.born)) if self.runs else math.nan

    def rate(self) -> float:
        """Births per unit strain at risk: the maximum-likelihood rate of an
        exponential onset with censoring (0 without births)."""
        exposure = float(self.strain.sum())
        return float(self.born.sum()) / exposure if exposure > 0 else math.nan


@dataclass(frozen=True)
class Survival:
    """The Kaplan-Meier survival S(gamma) = P(gamma_c1 > gamma) as a step
    function: its value after each strain of `strain`, with the band's
    lower and upper curves (confidence CONFIDENCE)."""

    strain: np.ndarray
    survival: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def quantile(self, q: float, curve: str = "survival") -> float:
        """The first strain where `curve` <= 1 - q (NaN: never within the
        runs' strains). q = 0.5 on 'low' and 'high': the median's band."""
        return _first_at_or_below(self.strain, getattr(self, curve), 1.0 - q)


def _first_at_or_below(strain: np.ndarray, survival: np.ndarray, level: float) -> float:
    k = np.flatnonzero(survival <= level + _SLACK)
    return float(strain[k[0]]) if k.size else math.nan


def kaplan_meier(onsets: Onsets, confidence: float = CONFIDENCE) -> Survival:
    """The survival function of gamma_c1 and its band. Where the band is
    undefined (S = 1 before any birth, S = 0 after the last run's birth)
    it is taken as S itself."""
    from scipy import stats

    if not onsets.runs:
        empty = np.zeros(0)
        return Survival(empty, empty, empty, empty)
    data = stats.CensoredData(uncensored=onsets.strain[onsets.born], right=onsets.strain[~onsets.born])
    sf = stats.ecdf(data).sf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # scipy: "undefined at some observations"
        band = sf.confidence_interval(confidence, method="log-log")
    s = sf.probabilities
    low, high = band.low.probabilities, band.high.probabilities
    return Survival(
        np.asarray(sf.quantiles, float),
        np.asarray(s, float),
        np.where(np.isfinite(low), low, s),
        np.where(np.isfinite(high), high, s),
    )


def resampled_quantile(onsets: Onsets, counts: np.ndarray, q: float = 0.5) -> np.ndarray:
    """The Kaplan-Meier quantile q of each resample, a resample given by how
    often it draws each run (a row of granstab.ensemble.bootstrap.counts):
    the product-limit estimate over the runs in order of strain (a birth
    before a censoring at the same strain), with the drawn counts as
    multiplicities. NaN where the resample's S stays above 1 - q."""
    order = np.lexsort((~onsets.born, onsets.strain))
    strain, born, w = onsets.strain[order], onsets.born[order], counts[:, order]
    at_risk = w[:, ::-1].cumsum(axis=1)[:, ::-1]
    factor = np.where(born & (at_risk > 0), 1.0 - w / np.maximum(at_risk, 1), 1.0)
    below = np.cumprod(factor, axis=1) <= 1.0 - q + _SLACK
    first = below.argmax(axis=1)
    return np.where(below.any(axis=1), strain[first], np.nan)


@dataclass(frozen=True)
class Needed:
    """A gamma_max that would give TARGET_BORN of the runs a birth, at the
    observed rate; lower_bound: no birth was seen, so only a bound (from
    the rate's one-sided 95 % upper limit, 3 births over the strain at
    risk)."""

    gamma_max: float
    lower_bound: bool


def needed_gamma_max(onsets: Onsets) -> Needed:
    rate = onsets.rate()
    lower_bound = onsets.born.sum() == 0
    if lower_bound:
        rate = 3.0 / float(onsets.strain.sum())
    return Needed(math.log(1.0 / (1.0 - TARGET_BORN)) / rate, bool(lower_bound))


class CensoredOnsetWarning(RuntimeWarning):
    """A group's runs are too often censored for the median of gamma_c1 to
    be estimated."""


def statistics(
    onsets: Onsets, rng: np.random.Generator, resamples: int = RESAMPLES
) -> tuple[dict, Survival, np.ndarray]:
    """A group's onset statistics (summary.h5 attribute -> value), its
    survival curve, and the bootstrap replicates of its median (runs
    resampled, censored ones included)."""
    km = kaplan_meier(onsets)
    stats = {
        "censored_fraction": onsets.censored_fraction,
        "gamma_c1_survival_median": km.quantile(0.5),
        "gamma_c1_survival_median_lo": km.quantile(0.5, "low"),
        "gamma_c1_survival_median_hi": km.quantile(0.5, "high"),
        "gamma_c1_survival_q25": km.quantile(0.25),
        "gamma_c1_survival_q75": km.quantile(0.75),
        "gamma_c1_rate": onsets.rate(),
    }
    replicates = (
        resampled_quantile(onsets, counts(onsets.runs, rng, resamples))
        if onsets.runs > 1
        else np.full(resamples, np.nan)
    )
    stats["gamma_c1_survival_median_err"] = error(replicates)
    stats["gamma_c1_survival_median_undefined"] = float(np.mean(~np.isfinite(replicates)))
    return stats, km, replicates


def censoring_warning(label: str, onsets: Onsets, stats: dict) -> str | None:
    """The warning for a group whose median is not defined (more than half
    its runs censored), with the gamma_max that would be needed; None if
    the median is defined."""
    if math.isfinite(stats["gamma_c1_survival_median"]):
        return None
    censored = int((~onsets.born).sum())
    need = needed_gamma_max(onsets)
    at = (
        f"no birth was seen: a gamma_max of at least {need.gamma_max:.2g}"
        if need.lower_bound
        else f"at the observed rate of {onsets.rate():.2g} births per unit strain, a gamma_max of {need.gamma_max:.2g}"
    )
    return (
        f"{label}: {censored} of {onsets.runs} runs had no birth up to gamma_max = {onsets.strain.max():.2g}, "
        f"so the median of gamma_c1 is not defined; {at} would give {TARGET_BORN:.0%} of the runs a birth"
    )


def fit_power_law(n, values, replicates) -> dict:
    """values = A n^b by least squares in log-log, and the error() of b over
    the replicate columns of `replicates` ((len(n), resamples): a bootstrap
    replicate of every value) where every value is defined and positive."""
    x = np.log(np.asarray(n, float))
    xc = x - x.mean()
    sxx = float(xc @ xc)
    y = np.log(np.asarray(values, float))
    b = float(xc @ y / sxx)
    reps = np.asarray(replicates, float).T
    ok = np.all(np.isfinite(reps) & (reps > 0), axis=1)
    logs = np.log(reps[ok])
    slopes = (logs - logs.mean(axis=1, keepdims=True)) @ xc / sxx
    return {
        "exponent": b,
        "exponent_err": error(slopes),
        "prefactor": float(np.exp(y.mean() - b * x.mean())),
        "resamples_defined": float(ok.mean()) if ok.size else math.nan,
    }
