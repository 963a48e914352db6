"""granstab.census against dense LAPACK along AQS runs, its completeness flag,
and its refusal of bad requests.

The reference is numpy's eigvals of the whole, unreduced 3N x 3N D (no
reduction, scaling or deflation): an independent path to the same numbers."""

import importlib

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import granstab as gs
from granstab import spectrum as S

RELATIVE = 1e-10


def reference(p):
    return np.linalg.eigvals(p.dynamical_matrix().toarray())


def matched(a, b):
    """Largest distance of the optimal one-to-one matching of two lists."""
    assert a.size == b.size, (a.size, b.size)
    if a.size == 0:
        return 0.0
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].max())


def assert_same_pairs(c, ref):
    """The census's pairs are the reference's eigenvalues with Im above the
    census threshold, one to one, to RELATIVE of max |lambda|."""
    scale = np.abs(ref).max()
    unclear = (0.5 * c.threshold < np.abs(ref.imag)) & (np.abs(ref.imag) < 2.0 * c.threshold)
    assert not unclear.any(), "an eigenvalue sits at the threshold: the comparison is moot"
    want = ref[ref.imag > c.threshold]
    assert matched(c.pairs, want) <= RELATIVE * scale


def aqs_states(n, steps, dgamma, skip=0):
    p = gs.random_packing(n, phi=0.88, seed=1, model=gs.Model(mu=10.0))
    p.relax("fire", tol=1e-13)
    for step in range(steps):
        p.shear(dgamma)
        p.relax("fire", tol=1e-13)
        if step >= skip:
            yield p


@pytest.mark.parametrize(
    "n, steps, dgamma, skip, method",
    [(64, 22, 1e-4, 9, "slicing"), (64, 22, 1e-4, 9, "auto"), (256, 6, 2e-4, 2, "slicing")],
)
def test_whole_census_equals_dense_lapack_at_every_step(n, steps, dgamma, skip, method):
    counts = []
    for p in aqs_states(n, steps, dgamma, skip):
        ref = reference(p)
        c = gs.census(p, method=method)
        assert c.complete and len(c) == 3 * n
        assert matched(c.eigenvalues, ref) <= RELATIVE * np.abs(ref).max()
        assert_same_pairs(c, ref)
        counts.append(c.pairs.size)
    # the run crosses births and deaths, so the sets change under the census's eyes
    assert np.any(np.diff(counts) > 0) and np.any(np.diff(counts) < 0), counts


@pytest.fixture(scope="module")
def sheared():
    return list(aqs_states(96, 12, 2e-4))[-1]


def test_partial_requests_equal_dense(sheared):
    p = sheared
    ref = reference(p)
    scale = np.abs(ref).max()
    exact = np.sort(np.abs(ref))[:2]  # the two translations
    assert exact.max() < 1e-10 * scale
    nonzero = ref[np.argsort(np.abs(ref))[2:]]
    lowest = nonzero[np.lexsort((nonzero.imag, nonzero.real))][:25]
    for method in ("dense", "slicing"):
        c = gs.census(p, k=25, method=method)
        assert c.complete and matched(c.eigenvalues, lowest) <= RELATIVE * scale
    band = ref[(ref.real >= 0.2) & (ref.real <= 0.45)]
    for method in ("dense", "slicing"):
        c = gs.census(p, band=(0.2, 0.45), method=method)
        assert c.complete and matched(c.eigenvalues, band) <= RELATIVE * scale
        assert_same_pairs(c, band)
    near = ref[np.argsort(np.abs(ref - 0.3))[:12]]
    for method in ("dense", "shift-invert"):
        c = gs.census(p, near=0.3, k=12, method=method)
        assert c.complete and matched(c.eigenvalues, near) <= RELATIVE * scale


def test_pair_vectors_are_eigenvectors(sheared):
    p = sheared
    D = p.dynamical_matrix()
    for expected in (0, None):  # inverse iteration, LAPACK's eigendecomposition
        c = gs.census(p, vectors=True, expected_pairs=expected)
        assert c.vectors.shape == (3 * p.n, c.pairs.size) and c.pairs.size > 0
        res = np.linalg.norm(D @ c.vectors - c.vectors * c.pairs, axis=0)
        assert res.max() < 1e-9 * np.abs(c.eigenvalues).max()


def test_singular_shifts_are_handled(sheared):
    """sigma = 0 (the translations make K singular) and sigma at an
    eigenvalue (K - sigma M singular) still give the k nearest."""
    p = sheared
    ref = reference(p)
    scale = np.abs(ref).max()
    real = np.sort(ref[np.abs(ref.imag) == 0].real)
    for sigma in (0.0, float(real[40])):
        c = gs.census(p, near=sigma, k=8, method="shift-invert")
        want = ref[np.argsort(np.abs(ref - sigma))[:8]]
        assert c.complete and matched(c.eigenvalues, want) <= RELATIVE * scale


def test_incomplete_where_something_can_be_missing(sheared, monkeypatch):
    real_merge = S.slicing.merge_slices

    def lossy(*args, **kwargs):  # a slicing that loses one eigenvalue
        lam, end, mism = real_merge(*args, **kwargs)
        return lam[1:], end, mism

    monkeypatch.setattr(S.slicing, "merge_slices", lossy)
    assert not gs.census(sheared, method="slicing").complete
    assert gs.census(sheared, method="dense").complete


def test_bad_requests_name_the_problem(sheared, monkeypatch):
    p = sheared
    cases = [
        (dict(band=(1.0, 0.5)), "band"),
        (dict(band=(float("nan"), 1.0)), "band"),
        (dict(band=(0.1,)), "band"),
        (dict(band="ab"), "band"),
        (dict(near=0.3), "near: needs k"),
        (dict(near=float("nan"), k=3), "near"),
        (dict(near=0.3 + 1j, k=3), "near"),
        (dict(k=0), "k"),
        (dict(k=-2), "k"),
        (dict(k=2.5), "k"),
        (dict(k=True), "k"),
        (dict(k=10**6), "k: .* exceeds"),
        (dict(band=(0.1, 0.2), k=5), "band"),
        (dict(method="lapack"), "method"),
        (dict(band=(0.1, 0.2), method="shift-invert"), "shift-invert"),
        (dict(near=0.2, k=4, method="slicing"), "slicing"),
        (dict(per_shift=1), "per_shift"),
        (dict(tol=0.0, method="slicing"), "tol"),
    ]
    for kwargs, message in cases:
        with pytest.raises(gs.InvalidInput, match=message):
            gs.census(p, **kwargs)
    with pytest.raises(gs.InvalidInput, match="packing"):
        gs.census("not a packing")
    monkeypatch.setattr(importlib.import_module("granstab.budget"), "DENSE_LIMIT", 10)
    with pytest.raises(gs.InvalidInput, match="dense"):
        gs.census(p, method="dense")
