"""Spectrum slicing's completeness checks and the k lowest eigenvalues.

References are independent: numpy's slogdet for determinant signs, dense
LAPACK (numpy.linalg.eigvals / eigvalsh) for eigenvalue counts and lists."""

import contextlib

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import linear_sum_assignment

import granstab as gs
from granstab import linalg
from granstab import spectrum as S
from granstab.spectrum import lowest as LO
from granstab.spectrum import slicing as SL

#: solver accuracy (relative to ||D||) of the comparisons: 1e-13 ||D|| keeps the
#: smallest eigenvalues (~2e-3 ||D||) within 1e-10 of their own size.
TOL = 1e-13


@pytest.fixture(scope="module")
def states():
    """Two consecutive AQS states of 300 frictional disks (mu = 10, sheared
    3 x 1e-3, then one more step of 1e-4 with FIRE to 1e-12): pairs exist,
    one of them with |Im| ~ 1e-2 ||D||. The uniform start: the checks below
    were tuned on this state (a pair above 40-per-shift discs), which the
    compressed start's seeds 0-2 do not give."""
    p = gs.random_packing(300, phi=0.88, seed=5, model=gs.Model(mu=10), start="uniform")
    for _ in range(3):
        p.shear(1e-3)
        p.relax("fire", tol=1e-12)
    q = p.copy()
    q.shear(1e-4)
    q.relax("fire", tol=1e-12)
    return S.StabilityProblem.of(p), S.StabilityProblem.of(q)


def dense_reduced(prob):
    """Every eigenvalue of the reduced D (numpy), the translations included."""
    return np.linalg.eigvals(prob.A.toarray())


def lowest_dense(prob, k):
    lam = dense_reduced(prob)
    lam = np.delete(lam, np.argsort(np.abs(lam))[: prob.translations.shape[1]])
    return lam[np.lexsort((lam.imag, lam.real))][:k]


def match(a, b):
    """Largest relative distance of the optimal one-to-one matching."""
    assert a.size == b.size, (a.size, b.size)
    cost = np.abs(a[:, None] - b[None, :]) / np.maximum(np.abs(b[None, :]), 1e-300)
    r, c = linear_sum_assignment(cost)
    return cost[r, c].max()


# ------------------------------------------------------------ determinant sign
def test_determinant_sign_matches_slogdet():
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(60):
        n = int(rng.integers(3, 40))
        A = (sp.random(n, n, density=0.25, random_state=rng) + sp.diags(rng.standard_normal(n))).tocsc()
        ref = np.linalg.slogdet(A.toarray())[0]
        if ref == 0:
            continue
        facs = [spla.splu(A, permc_spec="COLAMD"), linalg.superlu(A), spla.splu(A, permc_spec="NATURAL")]
        with contextlib.suppress(ValueError):  # a zero static pivot: that back end refuses the matrix
            facs.append(linalg.factorize(A, method="superlu", ordering="metis"))
        for fac in facs:
            assert SL.determinant_sign(fac) == ref
            checked += 1
    assert checked > 150
    assert SL.determinant_sign(linalg.factorize(sp.identity(3, format="csr"), method="faer")) is None


@pytest.mark.parametrize("which", ["sheared64", "states"])
def test_parity_matches_dense_count_between_random_shifts(which, request):
    """sign det(K_r - a M_r) sign det(K_r - b M_r) = (-1)^(real eigenvalues in (a, b))."""
    fixture = request.getfixturevalue(which)
    prob = S.StabilityProblem.of(fixture) if which == "sheared64" else fixture[0]
    lam = dense_reduced(prob)
    real = np.sort(lam.real[lam.imag == 0])
    rng = np.random.default_rng(2)
    shifts = np.sort(rng.uniform(-0.01, 0.3, 8) * prob.norm)
    signs = [SL.determinant_sign(prob.reduced.shift_invert(a, prob.norm)) for a in shifts]
    counts = np.searchsorted(real, shifts)
    assert np.all(np.diff(counts) > 0) and len(set(np.diff(counts) % 2)) == 2  # both parities occur
    for i in range(len(shifts)):
        assert signs[i] == (-1) ** counts[i]  # nothing below the Gershgorin bound: sign +
        for j in range(i + 1, len(shifts)):
            assert signs[i] * signs[j] == (-1) ** (counts[j] - counts[i])


def test_symmetric_inertia_counts_the_symmetric_pencil(states):
    prob = states[0]
    s = prob.scale
    H = s[:, None] * (0.5 * (prob.reduced.K + prob.reduced.K.T)).toarray() * s[None, :]
    h = np.linalg.eigvalsh(H)
    for a in (-1e-3, 0.5 * (h[2] + h[3]), 0.05, 0.2):
        assert SL.symmetric_inertia(prob, a) == np.count_nonzero(h < a)
    lam = dense_reduced(prob)
    assert lam.real.min() >= h[0] - 1e-12  # Bendixson, the floor's argument


# ------------------------------------------------------------ block Arnoldi (delayed CGS2)
def _arnoldi_state(n=240, b=4, steps=12, seed=3):
    """A random non-symmetric T and a block Arnoldi basis of `steps` blocks
    built by krylov._arnoldi_block from a random start."""
    from granstab.spectrum import krylov as KR

    rng = np.random.default_rng(seed)
    T = rng.standard_normal((n, n)) / np.sqrt(n) + np.diag(np.linspace(1.0, 3.0, n))
    V = np.zeros((n, (steps + 1) * b), order="F")
    G = np.zeros(((steps + 1) * b, steps * b), order="F")
    V[:, :b] = np.linalg.qr(rng.standard_normal((n, b)))[0]
    for j in range(steps):
        KR._arnoldi_block(lambda X: T @ X, V, G, j * b, b, rng)
    return KR, T, V, G, rng


def _relation_error(T, V, G, m, b):
    """||T V_m - V_{m+b} G|| / ||T V_m|| and ||V_m^T V_m - I|| (V_m: the first m columns)."""
    Vm = V[:, :m]
    rel = np.linalg.norm(T @ Vm - V[:, : m + b] @ G[: m + b, :m]) / np.linalg.norm(T @ Vm)
    return rel, np.linalg.norm(Vm.T @ Vm - np.eye(m))


def test_delayed_gram_schmidt_keeps_the_arnoldi_relation():
    """Each step leaves V[:, :m+b] orthonormal and T V_m = V_{m+b} G exact, with
    the last block's second pass (finish_cycle) folded into G."""
    KR, T, V, G, _ = _arnoldi_state()
    b, m = 4, 48
    rel, orth = _relation_error(T, V, G, m, b)
    assert rel < 1e-13 and orth < 1e-13
    KR._finish_cycle(V, G, m, b)
    Vc = V[:, : m + b]
    assert np.linalg.norm(Vc.T @ Vc - np.eye(m + b)) < 1e-13
    assert _relation_error(T, V, G, m, b)[0] < 1e-13


@pytest.mark.parametrize("stretch, refused", [(1.0, False), (10.0, True)])
def test_delayed_gram_schmidt_repairs_a_block_not_orthogonal(stretch, refused):
    """A current block Q' = Q M + V_m N not orthogonal to the basis: its second
    pass enters G (the delayed path), or, when Q' is far from orthonormal (the
    Pythagorean Gram matrix is refused), the explicit path does; either way
    the relation holds and the basis is orthonormal after the step."""
    KR, T, V, G, rng = _arnoldi_state()
    b, m = 4, 44  # the block V[:, 44:48] is the current one after 11 steps
    c = m + b
    V[:, c:], G[c:, :], G[:, m:] = 0.0, 0.0, 0.0  # forget the last step
    Mi, N = np.diag([1.0, 1.0, 1.0, stretch]), 0.1 * rng.standard_normal((m, b))
    Q = V[:, m:c].copy()
    V[:, m:c] = Q @ np.linalg.inv(Mi) + V[:, :m] @ N  # Q' = Q M + V_m N with M = Mi^-1
    G[:m, :m] -= N @ Mi @ G[m:c, :m]
    G[m:c, :m] = Mi @ G[m:c, :m]
    assert _relation_error(T, V, G, m, b)[0] < 1e-13  # still a valid relation, with a bad block
    assert (KR._second_pass(V[:, :c].T @ V[:, m:c], m) is None) == refused
    KR._arnoldi_block(lambda X: T @ X, V, G, m, b, rng)
    rel, orth = _relation_error(T, V, G, c, b)
    assert rel < 1e-12 and orth < 1e-12


# ------------------------------------------------------------ the k lowest
def test_lowest_equals_dense_with_pairs(states):
    prob = states[0]
    k = 300
    ref = lowest_dense(prob, k)
    res = SL.lowest_by_slicing(prob, k, tol=TOL)
    assert res.complete and res.info["parity_ok"] and res.info["floor"]["proven"]
    assert res.eigenvalues.size == k
    assert match(res.eigenvalues, ref) < 1e-10
    tau = prob.threshold(accuracy=TOL)
    pairs = ref[ref.imag > tau]
    assert pairs.size >= 10 and np.abs(pairs.imag).max() > 5e-3 * prob.norm
    assert match(res.eigenvalues[res.eigenvalues.imag > tau], pairs) < 1e-10
    checks = res.info["parity"]
    assert len(checks) == res.info["slices"] and all(c["ok"] for c in checks)
    wide = SL.lowest_by_slicing(prob, k, tol=TOL, alpha_max=0.95)  # discs trusted further out
    assert wide.complete and match(wide.eigenvalues, ref) < 1e-10 and wide.info["alphas"].max() > 0.9


def test_a_pair_above_every_disc_is_what_no_check_sees(states):
    """The documented blind spot: with small discs (40 per shift) the pair
    with |Im| ~ 1e-2 ||D|| lies above them; no check fires, and
    info["height"] says up to which |Im| the list was covered."""
    prob = states[0]
    res = SL.lowest_by_slicing(prob, 150, per_shift=40, tol=TOL)
    ref = lowest_dense(prob, 150)
    missing = ref[np.abs(ref[:, None] - res.eigenvalues[None, :]).min(axis=1) > 1e-8]
    assert missing.size == 2 and np.all(np.abs(missing.imag) > res.info["height"])
    assert res.complete  # what the checks cannot know


def test_the_proof_locates_the_pair_above_every_disc(states, monkeypatch):
    """The same blind spot with the proof (certify=True): it counts the pair
    missing, bisection of its count finds where, and only the slices there
    are redone, after which the list is LAPACK's, at fewer solves than
    redoing the whole chain (LOCATE_ROUNDS = 0) takes."""
    prob = states[0]
    res = SL.lowest_by_slicing(prob, 150, per_shift=40, tol=TOL, certify=True)
    assert res.info["certificate"].complete and res.info["located_rounds"] >= 1
    assert match(res.eigenvalues, lowest_dense(prob, 150)) < 1e-10
    monkeypatch.setattr(LO, "LOCATE_ROUNDS", 0)
    whole = SL.lowest_by_slicing(prob, 150, per_shift=40, tol=TOL, certify=True)
    assert whole.info["certificate"].complete and whole.info["located_rounds"] == 0
    assert res.info["solves"] < whole.info["solves"] and res.info["runs"] < whole.info["runs"]


def test_missing_real_eigenvalue_fails_the_parity_check(states, monkeypatch):
    prob = states[0]
    real_merge = LO.merge_slices

    def lossy(*args, **kwargs):
        lam, end, mism = real_merge(*args, **kwargs)
        drop = np.flatnonzero((lam.imag == 0) & (lam.real > 0.02 * prob.norm))
        return (np.delete(lam, drop[0]) if drop.size else lam), end, mism

    monkeypatch.setattr(LO, "merge_slices", lossy)  # where lowest_by_slicing looks it up
    res = SL.lowest_by_slicing(prob, 150, per_shift=40, max_repairs=1)
    assert not res.complete and not res.info["parity_ok"]
    assert sum(c["ok"] is False for c in res.info["parity"]) >= 1
    assert res.info["repaired"] == 1  # the slices around the failed check were redone


def test_band_parity_flags_a_missing_real_eigenvalue(states, monkeypatch):
    prob = states[0]
    band = (0.01 * prob.norm, 0.04 * prob.norm)
    good = S.slice_spectrum(prob, band=band, k=30)
    assert good.complete and good.info["parity_ok"] and len(good.info["parity"]) >= 2
    ref = dense_reduced(prob)
    ref = ref[(ref.real >= band[0]) & (ref.real <= band[1])]
    assert match(good.eigenvalues, ref) < 1e-9
    real_merge = SL.merge_slices
    mid = 0.5 * (band[0] + band[1])

    def lossy(*args, **kwargs):
        lam, end, mism = real_merge(*args, **kwargs)
        drop = np.flatnonzero((lam.imag == 0) & (lam.real > mid))
        return (np.delete(lam, drop[0]) if drop.size else lam), end, mism

    monkeypatch.setattr(SL, "merge_slices", lossy)
    with pytest.warns(S.SliceIncompleteWarning, match="parity"):
        bad = S.slice_spectrum(prob, band=band, k=30)
    assert not bad.complete and bad.info["repaired"] >= 1


def test_warm_start_equals_cold(states):
    p0, p1 = states
    first = SL.lowest_by_slicing(p0, 100, per_shift=40, tol=TOL)
    cold = SL.lowest_by_slicing(p1, 100, per_shift=40, tol=TOL)
    warm = SL.lowest_by_slicing(p1, 100, plan=first.info, tol=TOL)
    assert cold.complete and warm.complete
    assert match(warm.eigenvalues, cold.eigenvalues) < 1e-10
    assert warm.info["planned"] >= 2 and np.isin(first.info["shifts"][0], warm.info["shifts"])  # the plan was used
    with pytest.raises(gs.InvalidInput, match="plan"):
        SL.lowest_by_slicing(p1, 10, plan={"shifts": [np.nan], "radii": [1.0]})


def test_lowest_bad_input(states):
    prob = states[0]
    with pytest.raises(gs.InvalidInput, match="k: must be"):
        SL.lowest_by_slicing(prob, 0)
    with pytest.raises(gs.InvalidInput, match="k: .* exceeds"):
        SL.lowest_by_slicing(prob, prob.n_full)
    with pytest.raises(gs.InvalidInput, match="per_shift: .* too large"):
        SL.lowest_by_slicing(prob, 10, per_shift=prob.n_free)
    with pytest.raises(gs.InvalidInput, match="basis"):
        SL.lowest_by_slicing(prob, 10, basis=1.0)


def test_the_census_finds_what_the_checks_miss(states):
    """Through granstab.census the same request is proved: the missed pair
    stays in the deflated matrix, whose symmetric part then has eigenvalues
    below Re lambda_k (the deflated Bendixson floor), and the failed proof
    redoes the chain with taller discs until the pair is found."""
    prob = states[0]
    ref = lowest_dense(prob, 150)
    once = SL.lowest_by_slicing(prob, 150, per_shift=40, tol=TOL, certify=True, max_repairs=0)
    cert = once.info["certificate"]
    assert not cert.complete and cert.expected > cert.found and "below tau" in cert.reason
    low = gs.census(prob, k=150, per_shift=40, method="slicing")
    assert low.complete and low.info["proof_rounds"] > 2  # raised discs
    assert low.certificate.method == "deflated-bendixson" and low.certificate.expected == low.certificate.found
    assert match(low.eigenvalues, ref) < 1e-9
