"""Pair tracking, event bisection and the square-root fit on synthetic matrix
families with known collisions (the two-degree-of-freedom model of paper
§III.C embedded among distractor modes by a fixed similarity transform)."""

import numpy as np
import pytest

from granstab.bracketing import Probe
from granstab.rootfind import find_event
from granstab.spectrum.matching import pair_overlap
from granstab.square_root_law import fit_square_root
from granstab.tracking import PairTracker

RNG = np.random.default_rng(7)
S = np.eye(7) + 0.3 * RNG.standard_normal((7, 7))  # fixed, well conditioned mixing
S_INV = np.linalg.inv(S)
DISTRACTORS = [0.3, 0.6, 2.5, 3.0, 3.6]


def two_dof(g):
    """c11 = 2, c22 = 1, c12 = 1/2, c21 = -4 g (1 - g): the discriminant
    (c11 - c22)^2 + 4 c12 c21 = 1 - 8 g (1 - g) vanishes at g = 1/2 -+ sqrt(2)/4."""
    return np.array([[2.0, 0.5], [-4.0 * g * (1.0 - g), 1.0]])


GAMMA_C1 = 0.5 - np.sqrt(2) / 4
GAMMA_C2 = 0.5 + np.sqrt(2) / 4


def family(g):
    block = np.zeros((7, 7))
    block[:2, :2] = two_dof(g)
    block[2:, 2:] = np.diag(DISTRACTORS)
    return S @ block @ S_INV


def pairs_of(a, thr=1e-12):
    lam, vec = np.linalg.eig(a)
    up = np.flatnonzero(lam.imag > thr)
    return lam[up], [vec[:, k] / np.linalg.norm(vec[:, k]) for k in up], lam, vec


def test_tracker_sees_one_birth_and_one_death_at_the_right_strains():
    tr = PairTracker()
    grid = np.linspace(0.0, 1.0, 41)
    births, deaths = [], []
    for k, g in enumerate(grid):
        lams, vecs, _, _ = pairs_of(family(g))
        m = tr.match(lams, vecs)
        births += [(grid[k - 1], g)] * len(m.born)
        deaths += [(grid[k - 1], g, t.id) for t in m.died]
        tr.apply(m, lams, vecs, [g] * len(lams))
    assert len(births) == 1 and len(deaths) == 1
    assert births[0][0] < GAMMA_C1 <= births[0][1]
    assert deaths[0][0] < GAMMA_C2 <= deaths[0][1]
    assert deaths[0][2] == 0  # the pair that died is the one that was born


def test_tracking_follows_identity_when_real_parts_cross():
    """Two pairs whose Re lambda cross: sorting by Re would swap them, the
    eigenvector overlap must not."""
    rng = np.random.default_rng(3)
    s = np.eye(4) + 0.2 * rng.standard_normal((4, 4))
    si = np.linalg.inv(s)

    def a(g):
        b = np.zeros((4, 4))
        b[:2, :2] = [[1.0 + g, 0.3], [-0.3, 1.0 + g]]  # 1 + g +- 0.3 i
        b[2:, 2:] = [[2.0 - g, 0.1], [-0.1, 2.0 - g]]  # 2 - g +- 0.1 i
        return s @ b @ si

    tr = PairTracker()
    ids_by_im = {}
    for g in np.linspace(0.0, 1.0, 21):
        lams, vecs, _, _ = pairs_of(a(g))
        m = tr.match(lams, vecs)
        assert not m.died and (not m.born or g == 0.0)
        tr.apply(m, lams, vecs, [g] * len(lams))
        for t in tr.tracks:
            ids_by_im.setdefault(round(t.lam.imag, 6), set()).add(t.id)
    # each pair (identified by its constant Im) kept a single id throughout
    assert all(len(v) == 1 for v in ids_by_im.values()) and len(ids_by_im) == 2


def synthetic_probe(lam_ref):
    def evaluate(g):
        lams, _, lam, _ = pairs_of(family(g))
        if lams.size:
            return Probe(g, True, complex(lams[0]), 2 * lams[0].imag)
        real = np.sort(lam.real)
        two = real[np.argsort(np.abs(real - lam_ref.real))[:2]]
        return Probe(g, False, complex(two.mean()), abs(two[0] - two[1]))

    return evaluate


@pytest.mark.parametrize("birth", [True, False])
def test_bisection_finds_gamma_c_and_the_square_root_law(birth):
    lo, hi = (0.125, 0.15) if birth else (0.85, 0.875)
    exact = GAMMA_C1 if birth else GAMMA_C2
    ends = synthetic_probe(1.5 + 0j)(lo), synthetic_probe(1.5 + 0j)(hi)
    b = find_event(lo, hi, synthetic_probe(1.5 + 0j), birth, 1e-11, method="bisect", ends=ends)
    lo_, hi_, probes = b.lo, b.hi, b.probes
    assert hi_ - lo_ <= 1e-11 and lo_ < exact <= hi_ + 1e-15
    g = np.array([p.gamma for p in probes])
    d = np.array([p.delta for p in probes])
    c = np.array([p.complex_ for p in probes])
    gc = 0.5 * (lo_ + hi_)
    for mask in (c, ~c):
        fit = fit_square_root(g[mask], d[mask], gc, min_distance=2 * (hi_ - lo_))
        assert fit is not None and fit.points >= 5
        assert abs(fit.exponent - 0.5) < 0.02, fit
        assert fit.exponent_err < 0.02
        assert abs(fit.gamma_c - exact) < 1e-6 and abs(fit.gamma_c - exact) < 10 * fit.gamma_c_err + 1e-9
        # alpha = |d discriminant / d gamma| at gamma_c = |8 (2 g - 1)|
        assert fit.alpha == pytest.approx(abs(8 * (2 * exact - 1)), rel=1e-3)


def test_fit_rejects_a_linear_law():
    g = np.geomspace(1e-8, 1e-3, 12)
    fit = fit_square_root(g, 3.0 * g, 0.0)
    assert abs(fit.exponent - 1.0) < 1e-9


def test_tracker_state_round_trips():
    tr = PairTracker()
    lams, vecs, _, _ = pairs_of(family(0.5))
    tr.apply(tr.match(lams, vecs), lams, vecs, [0.5])
    back = PairTracker.from_state(tr.state())
    assert back.next_id == tr.next_id and len(back.tracks) == 1
    assert back.tracks[0].lam == tr.tracks[0].lam
    assert np.array_equal(back.tracks[0].vector, tr.tracks[0].vector)
    assert pair_overlap(back.tracks[0].vector, np.conj(tr.tracks[0].vector)) == pytest.approx(1.0)
