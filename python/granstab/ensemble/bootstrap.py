"""The bootstrap of an ensemble's statistics: resamples of the runs of a
group drawn with replacement (a run's events, pairs and onset stay
together), RESAMPLES of them, from a seeded generator, so the same run files
give the same errors. An error is the standard deviation of the statistic
over the resamples where it is defined (error(); docs/ensemble.md)."""

from __future__ import annotations

import warnings

import numpy as np

RESAMPLES = 1000
BOOTSTRAP_SEED = 0


def generator(key: int = 0, seed: int = BOOTSTRAP_SEED) -> np.random.Generator:
    """The resampling generator of one group (key: a number of the group):
    groups get independent resamples, which a fit across groups needs."""
    return np.random.default_rng([seed, key])


def draws(n: int, rng: np.random.Generator, resamples: int = RESAMPLES) -> np.ndarray:
    """(resamples, n) indices of the samples in each resample."""
    return rng.integers(0, n, size=(resamples, n))


def counts(n: int, rng: np.random.Generator, resamples: int = RESAMPLES) -> np.ndarray:
    """(resamples, n): how often each of n samples is drawn in each resample
    (the same resamples as draws() from the same generator state)."""
    idx = draws(n, rng, resamples)
    flat = (idx + n * np.arange(resamples)[:, None]).ravel()
    return np.bincount(flat, minlength=resamples * n).reshape(resamples, n)


def error(replicates, axis: int = 0):
    """Standard deviation of a statistic's replicates along `axis` (NaN
    replicates, where it is undefined, left out; NaN where fewer than 2
    are left)."""
    r = np.asarray(replicates, float)
    r = np.where(np.isfinite(r), r, np.nan)
    defined = np.sum(~np.isnan(r), axis=axis) >= 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # slices with < 2 values
        out = np.where(defined, np.nanstd(r, axis=axis, ddof=1), np.nan)
    return float(out) if out.ndim == 0 else out


def bootstrap(samples, statistic, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """The error() of statistic(list of samples) over resamples of the
    samples drawn with replacement (NaN with fewer than 2 samples)."""
    samples = list(samples)
    if len(samples) < 2:
        return np.asarray(np.nan * np.asarray(statistic(samples)))
    idx = draws(len(samples), np.random.default_rng(seed), resamples)
    values = np.array([statistic([samples[i] for i in row]) for row in idx], float)
    return np.asarray(error(values, axis=0))
