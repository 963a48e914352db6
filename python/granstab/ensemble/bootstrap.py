"""The bootstrap of an ensemble's statistics: resamples of the runs of a
group drawn with replacement (a run's events, pairs and onset stay
together), RESAMPLES of them, from a seeded generator, so the same run files
give the same errors. An error is the standard deviation of the statistic
over the resamples where it is defined (docs/ensemble.md)."""

from __future__ import annotations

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


def error(replicates) -> float:
    """Standard error from a statistic's replicates (NaN: undefined ones
    left out; NaN with fewer than 2 defined)."""
    r = np.asarray(replicates, float)
    r = r[np.isfinite(r)]
    return float(np.std(r, ddof=1)) if r.size > 1 else float("nan")


def bootstrap(samples, statistic, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """Standard deviation of statistic(list of samples) over resamples of
    the samples drawn with replacement (NaN with fewer than 2 samples)."""
    samples = list(samples)
    if len(samples) < 2:
        return np.asarray(np.nan * np.asarray(statistic(samples)))
    idx = draws(len(samples), np.random.default_rng(seed), resamples)
    values = np.array([statistic([samples[i] for i in row]) for row in idx], float)
    return np.nanstd(values, axis=0, ddof=1)
