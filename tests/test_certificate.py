"""The deflated Bendixson floor (spectrum.certificate) against dense LAPACK:
its counts in random regions Re lambda < tau, a boundary through an
eigenvalue moved, the exact zero modes counted outside the solve, and the
proof failing whenever an eigenvalue is taken out of the list by hand."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import granstab as gs
from granstab import linalg
from granstab import spectrum as S
from granstab.spectrum import certificate as C
from granstab.spectrum import lowest as LO

TOL = 1e-13


def sheared(n: int, seed: int) -> S.StabilityProblem:
    """A frictional packing (mu = 10, phi = 0.86, with rattlers: exact zero
    modes) sheared in AQS steps until complex pairs exist."""
    p = gs.random_packing(n, phi=0.86, seed=seed, model=gs.Model(mu=10))
    for _ in range(3):
        p.shear(1e-3)
        p.relax("fire", tol=1e-12)
    return S.StabilityProblem.of(p)


@pytest.fixture(scope="module", params=[(64, 3), (300, 5)], ids=["N64", "N300"])
def case(request):
    prob = sheared(*request.param)
    lam = np.linalg.eigvals(prob.A.toarray())
    return prob, lam


def dense_below(prob, lam, tau):
    """Eigenvalues of D with Re < tau by LAPACK, the dropped DOFs' zeros included."""
    return int(np.count_nonzero(lam.real < tau)) + (prob.reduced.zero_modes if tau > 0 else 0)


def certified(prob, k, **kwargs):
    res = LO.lowest_by_slicing(prob, k, tol=TOL, certify=True, **kwargs)
    return res, res.info["certificate"]


def test_counts_equal_dense_in_random_regions(case):
    prob, lam = case
    rng = np.random.default_rng(1)
    pairs = 0
    for k in sorted(rng.integers(10, int(0.7 * prob.n_free), size=3)):
        res, cert = certified(prob, int(k), per_shift=min(40, prob.n_free // 4))
        assert cert.complete, cert.reason
        assert cert.expected == cert.found == dense_below(prob, lam, cert.region[1])
        assert cert.region[1] > res.eigenvalues[-1].real  # the k lowest lie inside the region
        pairs = max(pairs, np.count_nonzero((lam.real < cert.region[1]) & (lam.imag > prob.threshold(accuracy=TOL))))
    assert pairs > 0  # complex pairs are inside the proof, whatever their height


def test_a_boundary_through_an_eigenvalue_is_moved(case):
    prob, lam = case
    res, cert = certified(prob, 30, per_shift=min(40, prob.n_free // 4))
    sl_lam = res.eigenvalues
    on = float(sl_lam[10].real)  # a listed eigenvalue exactly on the boundary
    slices, merged = slicing_of(prob, 30)
    again = C.certify_below(prob, slices, merged, on, 1e-9 * prob.norm)
    tau = again.region[1]
    assert tau != on and again.details["asked"] == on
    assert np.abs(lam.real - tau).min() > 1e-10 * prob.norm
    assert again.complete and again.found == dense_below(prob, lam, tau)


def test_removing_an_eigenvalue_by_hand_fails(case):
    prob, lam = case
    thr = prob.threshold(accuracy=TOL)
    order = lam[np.lexsort((lam.imag, lam.real))]
    k = int(np.flatnonzero(order.imag > thr)[0]) + 10  # past the lowest pair
    slices, full = slicing_of(prob, k)
    tau = 0.5 * (full[k - 1].real + full[k].real)
    good = C.certify_below(prob, slices, full, tau, 1e-9 * prob.norm)
    assert good.complete
    real = np.flatnonzero((full.imag == 0) & (full.real < tau) & (full.real > 0))
    pair = np.flatnonzero((full.imag > thr) & (full.real < tau))
    assert real.size and pair.size
    conj = np.argmin(np.abs(full - np.conj(full[pair[0]])))
    for drop in ([real[-1]], [pair[0], conj]):
        bad = C.certify_below(prob, slices, np.delete(full, drop), tau, 1e-9 * prob.norm)
        assert not bad.complete and bad.expected > bad.found, bad
    half = C.certify_below(prob, slices, np.delete(full, pair[0]), tau, 1e-9 * prob.norm)
    assert not half.complete and "conjugate" in half.reason


def test_a_lossy_merge_fails_through_the_census(monkeypatch):
    prob = sheared(300, 5)
    real_merge = LO.merge_slices

    def lossy(*args, **kwargs):  # the slicing loses its lowest positive real eigenvalue
        lam, end, mism = real_merge(*args, **kwargs)
        drop = np.flatnonzero((lam.imag == 0) & (lam.real > 1e-3 * prob.norm))
        return (np.delete(lam, drop[np.argmin(lam.real[drop])]) if drop.size else lam), end, mism

    monkeypatch.setattr(LO, "merge_slices", lossy)
    c = gs.census(prob, k=80, method="slicing")
    assert not c.complete and c.certificate.method == "deflated-bendixson"
    assert c.certificate.expected > c.certificate.found


def test_other_methods_say_how():
    prob = sheared(64, 3)
    assert gs.census(prob).certificate.method == "dense"
    whole = gs.census(prob, method="slicing")
    assert whole.complete and whole.certificate.method == "count"
    assert whole.certificate.found == whole.certificate.expected == prob.n_free


def slicing_of(prob, k):
    """(slices with kept subspaces, the whole merged list) of a slicing covering k + 20."""
    sl = LO._LowestSlicer(prob, 40, 4, 3.0, TOL, 0, linalg.superlu, None, keep_basis=True)
    s0 = sl.solve(0.0)
    r = LO._repaired_rounds(sl, s0.sigma - s0.alpha * s0.radius, k + 20, [], True, 3)
    return sl.slices, r.eigenvalues


def test_paper_scene_at_n1000_equals_dense():
    """The paper's scene (phi = 0.86, mu = 10) at N = 1000, as the census
    answers it by default past DENSE_UP_TO: certified, and the list is LAPACK's."""
    prob = sheared(1000, 1)
    lam = np.linalg.eigvals(prob.A.toarray())
    c = gs.census(prob, k=400, method="slicing")
    cert = c.certificate
    assert c.complete and cert.method == "deflated-bendixson"
    assert cert.found == cert.expected == dense_below(prob, lam, cert.region[1])
    ref = np.delete(lam, np.argsort(np.abs(lam))[: prob.translations.shape[1]])
    ref = ref[np.lexsort((ref.imag, ref.real))][:400]
    assert c.eigenvalues.size == ref.size
    cost = np.abs(c.eigenvalues[:, None] - ref[None, :])
    rows, cols = linear_sum_assignment(cost)
    assert cost[rows, cols].max() < 1e-10 * prob.norm
    assert np.count_nonzero(ref.imag > prob.threshold(accuracy=TOL)) > 0


def test_a_failed_proof_is_not_repeated_on_an_unchanged_list(case, monkeypatch):
    """When the first proof fails and the repair round changes nothing, the
    same proof is not run again: the next one follows the raised round."""
    prob, lam = case
    real_certificate, calls = LO._certificate, []

    def failing_first(sl, r, k):
        calls.append(r.eigenvalues.size)
        cert = real_certificate(sl, r, k)
        return cert if len(calls) > 1 else C.Certificate(cert.method, cert.region, None, cert.found, False, "forced")

    monkeypatch.setattr(LO, "_certificate", failing_first)
    res, cert = certified(prob, 30, per_shift=min(40, prob.n_free // 4))
    assert cert.complete and cert.found == dense_below(prob, lam, cert.region[1])
    assert len(calls) == res.info["proof_rounds"] == 2 and res.info["located_rounds"] == 0


def test_locating_stops_when_it_lowers_no_count(case, monkeypatch):
    """A deficit that raising the located slices does not lower (the proof's
    own slack, not a missing eigenvalue) ends the located rounds after two."""
    prob, _ = case
    real_certificate = LO._certificate

    def short_by_two(sl, r, k):
        cert = real_certificate(sl, r, k)
        return C.Certificate(cert.method, cert.region, cert.found + 2, cert.found, False, "forced")

    monkeypatch.setattr(LO, "_certificate", short_by_two)
    res, cert = certified(prob, 30, per_shift=min(40, prob.n_free // 4))
    assert not cert.complete and res.info["located_rounds"] == 2
