"""The census adapter of the AQS loop: the complex pairs of D at one state
with their eigenvectors, in the form the tracker needs (StepCensus), from
granstab.spectrum's census by the protocol's method."""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..spectrum import StabilityProblem, census, pair_vectors
from .protocol import Protocol


@dataclass(frozen=True)
class StepCensus:
    """The complex pairs of one AQS state, as the tracker needs them."""

    pairs: np.ndarray  # eigenvalues (Im > 0 member) of the complex pairs found
    vectors: list  # their right eigenvectors (3N, complex, unit)
    threshold: float
    eigenvalues: np.ndarray | None  # the whole list found (dense / slicing)
    seconds_assembly: float = 0.0
    seconds_spectrum: float = 0.0


def step_census(p, proto: Protocol, tracked=()) -> StepCensus:
    """The complex pairs of D at the packing's state, with their
    eigenvectors, by the protocol's method (granstab.census; `tracked`: the
    eigenvalues of the live tracks); empty when the protocol computes no
    spectrum."""
    if proto.spectrum == "none":
        return StepCensus(np.zeros(0, complex), [], 0.0, None)
    t0 = time.perf_counter()
    prob = StabilityProblem.of(p)
    t1 = time.perf_counter()
    if proto.spectrum in ("dense", "slicing"):
        c = census(
            prob,
            band=proto.band if proto.spectrum == "slicing" else None,
            method=proto.spectrum,
            vectors=True,
            expected_pairs=len(tracked),
            per_shift=proto.k if proto.spectrum == "slicing" else None,
        )
        assert c.vectors is not None  # asked for with vectors=True
        lams, vectors, thr, allv = c.pairs, list(c.vectors.T), c.threshold, c.eigenvalues
    else:
        targets = (list(proto.targets) or [0.0]) + [t.real for t in tracked]
        found = [census(prob, near=sigma, k=proto.k, method="shift-invert") for sigma in targets]
        allv = np.unique(np.concatenate([c.eigenvalues for c in found]))
        thr = max(c.threshold for c in found)
        lams = _dedupe(np.sort_complex(allv[allv.imag > thr]), thr)
        vectors = list(pair_vectors(prob, lams).T)
    t2 = time.perf_counter()
    return StepCensus(np.asarray(lams, complex), vectors, thr, allv, t1 - t0, t2 - t1)


def _dedupe(lams, thr):
    out = []
    for lam in lams:
        if not any(abs(lam - o) <= 10 * thr for o in out):
            out.append(lam)
    return np.asarray(out, complex)


def take_census(p, proto: Protocol, tracked=()) -> StepCensus:
    """The old name of step_census, accepted for one version."""
    warnings.warn("granstab.aqs.take_census is deprecated: use step_census", DeprecationWarning, stacklevel=2)
    return step_census(p, proto, tracked)
