"""granstab.spectrum: reduction, threshold, dense / shift-invert / slicing
agreement, eigenvectors, the paper's scalar product, input errors.

Reference values come from independent computations (numpy's dense eig of the
full, unreduced D; analytic zero modes), never from the module's own output."""

import numpy as np
import pytest
import scipy.sparse as sp

import granstab as gs
from granstab import linalg
from granstab import spectrum as S

_REF = {}


def full_dense(p):
    """Eigenvalues of the whole (unreduced) 3N x 3N D, numpy only (cached per packing)."""
    key = id(p)
    if key not in _REF:
        _REF[key] = (p, np.linalg.eigvals(p.dynamical_matrix().toarray()))
    return _REF[key][1]


def match(a, b):
    """Max distance of an optimal one-to-one matching of two eigenvalue lists."""
    from scipy.optimize import linear_sum_assignment

    assert a.size == b.size, (a.size, b.size)
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return cost[r, c].max()


@pytest.fixture(scope="module")
def sheared200():
    """200 disks, friction on, sheared 3 x 2e-3 with FIRE to 1e-13: histories
    are loaded and D has complex pairs."""
    p = gs.random_packing(200, phi=0.88, seed=5)
    for _ in range(3):
        p.shear(2e-3)
        p.relax("fire", tol=1e-13)
    return p


@pytest.fixture(scope="module")
def rattler_packing():
    """A jammed packing plus one small disk far from every other (a rattler)."""
    base = gs.random_packing(64, phi=0.88, seed=3)
    xy = base.wrapped_positions()
    L = base.box_side
    # the point farthest from every disk centre (on a grid), periodic distances
    g = np.linspace(0, L, 60, endpoint=False)
    pts = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    d = pts[:, None, :] - xy[None, :, :]
    d -= L * np.round(d / L)
    gap = (np.sqrt((d**2).sum(-1)) - base.radii[None, :]).min(1)
    spot = pts[np.argmax(gap)]
    r_small = 0.5 * gap.max()
    assert r_small > 0.02
    p = gs.Packing(np.vstack([base.positions, spot]), np.append(base.radii, r_small), L, model=base.model)
    assert p.contact_numbers()[-1] == 0
    return p


# ------------------------------------------------------------ reduce_problem
def test_reduce_problem_drops_rattler_and_frictionless_spins(rattler_packing):
    p = rattler_packing
    n = p.n
    K, m = p.stiffness_matrix(), S.mass_vector(p)
    red = S.reduce_problem(K, m)
    rattlers = np.flatnonzero(p.contact_numbers() == 0)
    dropped = np.setdiff1d(np.arange(3 * n), red.kept)
    expected = np.sort(np.concatenate([3 * rattlers + a for a in range(3)]))
    assert np.array_equal(dropped, expected)
    assert red.zero_modes == 3 * rattlers.size
    assert red.K.shape == (3 * n - red.zero_modes,) * 2
    assert np.allclose(red.mass, m[red.kept])
    # frictionless: every rotation goes too
    f = p.with_model(gs.Model(mu=0.0))
    red0 = S.reduce_problem(f.stiffness_matrix(), S.mass_vector(f))
    assert red0.zero_modes == n + 2 * rattlers.size
    assert not np.any(red0.kept % 3 == 2)
    # the spectrum: removed zeros plus the reduced problem = numpy's eigenvalues of the full D
    spec = S.dense_spectrum(p)
    assert spec.zero_modes == red.zero_modes
    assert match(spec.eigenvalues, full_dense(p)) < 1e-10


def test_mass_vector_is_the_documented_diagonal():
    p = gs.random_packing(8, phi=0.88, seed=0)
    m = S.mass_vector(p)
    K = p.stiffness_matrix()
    D = p.dynamical_matrix()
    assert np.allclose(sp.diags(1 / m) @ K.toarray(), D.toarray(), rtol=1e-14, atol=0)


# ------------------------------------------------------------ threshold
def test_threshold_is_monotone():
    base = S.complex_threshold(2.0, 1e-12, 1e-3)
    assert base > 0
    assert S.complex_threshold(4.0, 1e-12, 1e-3) > base
    assert S.complex_threshold(2.0, 1e-11, 1e-3) > base
    assert S.complex_threshold(2.0, 1e-12, 1e-2) < base
    assert S.complex_threshold(2.0, 0.0) < base
    assert S.complex_threshold(0.0) == 0.0
    # the rounding floor: a perfect equilibrium still gets c eps ||D||
    assert S.complex_threshold(1.0) >= np.finfo(float).eps
    with pytest.raises(gs.InvalidInput, match="force_scale"):
        S.complex_threshold(1.0, 1e-12)
    with pytest.raises(gs.InvalidInput, match="force_scale"):
        S.complex_threshold(1.0, 1e-12, 0.0)
    with pytest.raises(gs.InvalidInput, match="norm_D"):
        S.complex_threshold(float("nan"))
    with pytest.raises(gs.InvalidInput, match="norm_D: .*-1.0"):
        S.complex_threshold(-1.0)
    with pytest.raises(gs.InvalidInput, match="safety: .*0.0"):
        S.complex_threshold(1.0, safety=0.0)


def test_frictionless_has_no_pairs_and_frictional_sheared_has(sheared200):
    frictionless = sheared200.with_model(gs.Model(mu=0.0))
    spec0 = S.dense_spectrum(frictionless)
    assert spec0.pairs.size == 0
    # rounding leaves |Im| far below the threshold, not just below it
    assert np.abs(spec0.eigenvalues.imag).max() < 1e-3 * spec0.threshold
    spec = S.dense_spectrum(sheared200)
    pairs = spec.pairs
    assert pairs.size > 0
    # each pair member has its conjugate in the list (numpy's independent eig)
    ref = full_dense(sheared200)
    for lam in pairs:
        assert np.min(np.abs(ref - np.conj(lam))) < 1e-10
    # the genuine pairs are well separated from the threshold
    assert pairs.imag.min() > 100 * spec.threshold
    assert np.all(np.diff(pairs.real) >= 0)
    g = spec.growth_rates
    assert np.allclose(g, np.sqrt(pairs).imag) and np.all(g > 0)
    # pairs and growth_rates were methods: calling them still works, for one version
    with pytest.warns(DeprecationWarning, match="properties"):
        np.testing.assert_array_equal(spec.pairs(), pairs)
    with pytest.warns(DeprecationWarning, match="properties"):
        np.testing.assert_array_equal(spec.growth_rates(), g)


# ------------------------------------------------------------ dense and eigs_near
def test_dense_matches_numpy_on_full_matrix(sheared64):
    spec = S.dense_spectrum(sheared64)
    assert len(spec) == 3 * sheared64.n
    assert spec.band == (-np.inf, np.inf)
    assert match(spec.eigenvalues, full_dense(sheared64)) < 1e-10


@pytest.mark.parametrize("sigma", [0.05, 0.4, 1.0])
def test_eigs_near_agrees_with_dense(sheared200, sigma):
    p = sheared200
    ref = full_dense(p)
    K, m = p.stiffness_matrix(), S.mass_vector(p)
    k = 12
    res = S.eigs_near(K, m, sigma, k=k)
    lam, vec, used = res.eigenvalues, res.vectors, res.sigma
    assert used == sigma
    scale = np.abs(ref).max()
    for l in lam:
        assert np.min(np.abs(ref - l)) < 1e-9 * scale
    # they are the k nearest (distance profile equal to dense's)
    assert np.allclose(np.sort(np.abs(lam - sigma)), np.sort(np.abs(ref - sigma))[:k], rtol=0, atol=1e-9 * scale)
    D = p.dynamical_matrix()
    assert vec.shape == (3 * p.n, k)
    assert np.allclose(np.linalg.norm(vec, axis=0), 1)
    assert np.abs(D @ vec - vec * lam).max() < 1e-9 * scale


def test_eigs_near_zero_finds_translations_and_removed(rattler_packing):
    p = rattler_packing
    K, m = p.stiffness_matrix(), S.mass_vector(p)
    ref = full_dense(p)
    nzero = int(np.sum(np.abs(ref) < 1e-10))
    assert nzero >= 5  # 2 translations + 3 rattler DOFs
    res = S.eigs_near(K, m, 0.0, k=nzero + 3)
    lam, vec, used = res.eigenvalues, res.vectors, res.sigma
    assert used < 0  # moved below the spectrum
    assert np.sum(np.abs(lam) < 1e-10) == nzero
    assert np.allclose(np.sort(np.abs(lam)), np.sort(np.abs(ref))[: nzero + 3], atol=1e-10)
    D = p.dynamical_matrix()
    assert np.abs(D @ vec - vec * lam).max() < 1e-9


def test_near_limit_is_what_eigs_near_returns_at_most(rattler_packing):
    """The rattler's 3 DOFs are dropped (its stored zeros eliminated first),
    so a shift-invert solve gives at most 3N - 3 - 2 - 2 eigenvalues."""
    p = rattler_packing
    K = p.stiffness_matrix().tocsr()
    prob = S.StabilityProblem.of(p)
    rattler = np.arange(3 * (p.n - 1), 3 * p.n)
    stored_zero = sp.csr_matrix((np.array([1.0, 0.0]), np.array([0, 1]), np.array([0, 1, 2, 2])), shape=(3, 3))
    assert S.live_dofs(stored_zero).tolist() == [0, 1]  # a stored entry counts, zero or not
    nonzero = K.copy()
    nonzero.eliminate_zeros()
    assert np.array_equal(S.live_dofs(nonzero), prob.reduced.kept) and not np.isin(rattler, prob.reduced.kept).any()
    assert prob.near_limit() == 3 * p.n - 3 - 2 - 2 and prob.near_limit(block=4) == prob.near_limit() - 4
    assert S.eigs_near(prob, None, 0.5, k=prob.near_limit()).eigenvalues.size == prob.near_limit()
    with pytest.raises(gs.InvalidInput, match=f"at most {prob.near_limit()} eigenvalues"):
        S.eigs_near(prob, None, 0.5, k=prob.near_limit() + 1)
    with pytest.raises(gs.InvalidInput, match=f"at most {prob.near_limit()}\\)"):
        S.slice_spectrum(prob, None, k=prob.near_limit() + 1, solver="arpack")


def test_eigs_near_is_deterministic(sheared64):
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    a = S.eigs_near(K, m, 0.2, k=6, seed=4)
    b = S.eigs_near(K, m, 0.2, k=6, seed=4)
    assert np.array_equal(a.eigenvalues, b.eigenvalues)
    assert np.array_equal(a.vectors, b.vectors)


def test_pluggable_factorization_is_used(sheared64):
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    calls = []

    def factorize(A):
        calls.append(A.shape)
        return linalg.superlu(A)

    lam = S.eigs_near(K, m, 0.3, k=4, factorize=factorize).eigenvalues
    assert len(calls) == 1
    ref = S.eigs_near(K, m, 0.3, k=4).eigenvalues
    assert np.allclose(lam, ref, atol=1e-12)


def test_singular_shift_is_nudged():
    # K with an exactly known eigenvalue 2 (M = 1): K - 2 M is exactly singular
    K = sp.diags([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]).tocsr()
    m = np.ones(8)
    res = S.eigs_near(K, m, 2.0, k=3)
    lam, used = res.eigenvalues, res.sigma
    assert used != 2.0 and abs(used - 2.0) < 1e-6
    assert np.allclose(np.sort(lam.real), [1.0, 2.0, 3.0])


# ------------------------------------------------------------ eigenvectors
def test_eigenvector_of_a_complex_pair(sheared200):
    p = sheared200
    K, m = p.stiffness_matrix(), S.mass_vector(p)
    D = p.dynamical_matrix()
    spec = S.dense_spectrum(p)
    lam = spec.pairs[np.argmax(spec.pairs.imag)]
    ep = S.eigenvector(K, m, lam)
    u = ep.right
    assert abs(np.linalg.norm(u) - 1) < 1e-12
    assert np.linalg.norm(D @ u - ep.value * u) < 1e-9
    assert abs(ep.value - lam) < 1e-10
    # the conjugate member: conj(u) is its eigenvector, and the paper's product is 1
    assert np.linalg.norm(D @ np.conj(u) - np.conj(ep.value) * np.conj(u)) < 1e-9
    assert S.scalar_product(u, np.conj(u)) == pytest.approx(1.0, abs=1e-12)
    # a genuinely complex mode: u and conj(u) are independent (Hermitian overlap < 1)
    assert S.overlap(u, np.conj(u)) < 1 - 1e-6
    # left vector: z^T D = lambda z^T
    z = ep.left
    assert np.linalg.norm(D.T @ z - ep.value * z) < 1e-9
    assert ep.condition >= 1


def test_eigenvector_of_a_real_eigenvalue(sheared64):
    p = sheared64
    D = p.dynamical_matrix()
    ref = full_dense(p)
    real = np.sort(ref[(np.abs(ref.imag) == 0) & (ref.real > 0.1)].real)
    lam = real[len(real) // 2]
    ep = S.eigenvector(p.stiffness_matrix(), S.mass_vector(p), lam)
    assert np.linalg.norm(D @ ep.right - ep.value * ep.right) < 1e-9
    assert np.abs(ep.right.imag).max() < 1e-12


def test_scalar_product_and_overlap():
    rng = np.random.default_rng(0)
    u = rng.standard_normal(12) + 1j * rng.standard_normal(12)
    u /= np.linalg.norm(u)
    assert S.scalar_product(u, np.conj(u)) == pytest.approx(1.0)
    assert S.scalar_product(u, u) == pytest.approx(abs(np.sum(u * u)))
    assert S.overlap(u, 1j * u) == pytest.approx(1.0)
    v = rng.standard_normal(12)
    assert S.scalar_product(3 * v, v) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="shapes"):
        S.scalar_product(u, u[:5])


# ------------------------------------------------------------ slicing
def test_slice_spectrum_equals_dense(sheared200):
    p = sheared200
    ref = full_dense(p)
    spec = S.slice_spectrum(p, k=40, strict=True)
    assert spec.complete and spec.band == (-np.inf, np.inf)
    assert spec.info["slices"] > 3
    assert match(spec.eigenvalues, ref) < 1e-9 * np.abs(ref).max()
    dense = S.dense_spectrum(p)
    assert spec.pairs.size == dense.pairs.size > 0
    assert np.abs(spec.pairs - dense.pairs).max() < 1e-9


def test_slice_spectrum_arpack_inner_solver(sheared64):
    ref = full_dense(sheared64)
    spec = S.slice_spectrum(sheared64, k=20, solver="arpack", strict=True)
    assert match(spec.eigenvalues, ref) < 1e-9 * np.abs(ref).max()


def test_slice_spectrum_band(sheared200):
    p = sheared200
    ref = full_dense(p)
    lo, hi = 0.3, 0.5
    spec = S.slice_spectrum(p, band=(lo, hi), k=30)
    want = ref[(ref.real >= lo) & (ref.real <= hi)]
    assert spec.band == (lo, hi)
    assert match(spec.eigenvalues, want) < 1e-9


def test_slice_spectrum_frictionless_with_rattler(rattler_packing):
    p = rattler_packing.with_model(gs.Model(mu=0.0))
    ref = full_dense(p)
    spec = S.slice_spectrum(p, k=16, strict=True)
    assert spec.pairs.size == 0
    assert match(spec.eigenvalues, ref) < 1e-9


def test_slice_spectrum_reports_a_missing_eigenvalue(sheared64, monkeypatch):
    """The completeness check must notice one eigenvalue lost in the merge."""
    real_merge = S.slicing.merge_slices

    def lossy(*args, **kwargs):
        lam, end, mism = real_merge(*args, **kwargs)
        return lam[1:], end, mism

    monkeypatch.setattr(S.slicing, "merge_slices", lossy)
    with pytest.warns(S.SliceIncompleteWarning, match="found"):
        spec = S.slice_spectrum(sheared64, k=20)
    assert not spec.complete and spec.band != (-np.inf, np.inf)
    with pytest.raises(ValueError, match="found"):
        S.slice_spectrum(sheared64, k=20, strict=True)


# ------------------------------------------------------------ bad input
def test_bad_input_names_the_problem(sheared64):
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    with pytest.raises(gs.InvalidInput, match="mass_diagonal"):
        S.reduce_problem(K, m[:-1])
    with pytest.raises(gs.InvalidInput, match="K: expected a square matrix"):
        S.reduce_problem(K[:-1], m)
    bad = K.copy().tolil()
    bad[3, 4] = np.nan
    with pytest.raises(gs.InvalidInput, match="K: values must be finite"):
        S.eigs_near(bad.tocsr(), m, 0.1)
    mm = m.copy()
    mm[2] = np.nan
    with pytest.raises(gs.InvalidInput, match="mass_diagonal"):
        S.dense_spectrum((K, mm))
    with pytest.raises(gs.InvalidInput, match="mass_diagonal: must be positive"):
        S.eigs_near(K, -m, 0.1)
    with pytest.raises(gs.InvalidInput, match="k: .* too large"):
        S.eigs_near(K, m, 0.1, k=3 * sheared64.n)
    with pytest.raises(gs.InvalidInput, match="k: must be"):
        S.eigs_near(K, m, 0.1, k=0)
    with pytest.raises(gs.InvalidInput, match="sigma"):
        S.eigs_near(K, m, float("nan"))
    with pytest.raises(gs.InvalidInput, match="k: .* too large"):
        S.slice_spectrum(K, m, k=3 * sheared64.n)
    with pytest.raises(gs.InvalidInput, match="band"):
        S.slice_spectrum(K, m, band=(1.0, 0.5))
    with pytest.raises(gs.InvalidInput, match="lam"):
        S.eigenvector(K, m, complex("nan"))
    with pytest.raises(gs.InvalidInput, match="packing_or_matrices"):
        S.dense_spectrum(K)


def test_a_shift_singular_after_every_nudge_raises_singular_matrix_error(sheared64):
    """A factorization that fails at the shift and at each of its nudges is a
    SingularMatrixError (a numpy LinAlgError and a ValueError too)."""
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    tried = []

    def always_singular(C):
        tried.append(C)
        raise RuntimeError("Factor is exactly singular")

    with pytest.raises(gs.SingularMatrixError, match="singular at sigma"):
        S.eigs_near(K, m, 0.2, k=3, factorize=always_singular)
    assert len(tried) == 4  # the shift and its three nudges
    assert issubclass(gs.SingularMatrixError, np.linalg.LinAlgError) and issubclass(gs.SingularMatrixError, ValueError)


def test_records_are_frozen_and_near_results_still_unpack_with_a_warning(sheared64):
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    res = S.eigs_near(K, m, 0.2, k=4)
    with pytest.warns(DeprecationWarning, match=r"NearResult .*\(eigenvalues, vectors, sigma\)"):
        lam, vec, sigma = res
    assert lam is res.eigenvalues and vec is res.vectors and sigma == res.sigma
    red = S.reduce_problem(K, m)
    assert red.kept.size + red.zero_modes == K.shape[0] and red.mass.size == red.kept.size
    with pytest.raises(TypeError):
        iter(red)  # a record with named fields, no tuple
    with pytest.raises(AttributeError):
        res.sigma = 0.0  # type: ignore[misc]


def test_large_problems_use_metis_and_agree(monkeypatch, sheared64):
    """From METIS_FROM DOFs on, shift-invert factors on a METIS order; the eigenvalues
    must be the same as with SuperLU."""
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    ref = S.eigs_near(K, m, 0.2, k=6).eigenvalues
    monkeypatch.setattr(linalg.backends, "METIS_FROM", 1)  # where default_factorize reads it
    assert linalg.default_factorize(10) is not linalg.superlu
    got = S.eigs_near(K, m, 0.2, k=6).eigenvalues
    assert np.allclose(np.sort_complex(got), np.sort_complex(ref), rtol=1e-9, atol=1e-12)
    assert linalg.default_factorize(10, complex_shift=True) is linalg.superlu  # the METIS LU is real only
    pairs = S.dense_spectrum(sheared64).pairs
    assert pairs.size  # a complex shift still factors (by SuperLU)
    ep = S.eigenvector(K, m, pairs[0], left=False)
    D = sheared64.dynamical_matrix()
    assert np.linalg.norm(D @ ep.right - ep.value * ep.right) < 1e-9 * abs(ep.value)


def test_one_matrix_check_for_dense_and_sparse_k(sheared64):
    """The spectrum's K goes through linalg.checked_matrix: a dense array is
    the same problem as its sparse form; complex, ragged and 1-D K are refused
    by name."""
    K, m = sheared64.stiffness_matrix(), S.mass_vector(sheared64)
    sparse = S.dense_spectrum((K, m)).eigenvalues
    dense = S.dense_spectrum((K.toarray(), m)).eigenvalues
    assert np.array_equal(sparse, dense)
    for bad, message in (
        (K.toarray() * 1j, "K: expected a real matrix"),
        (np.ones(4), "K: expected a 2-D"),
        (K[:-1], "K: expected a square"),
    ):
        with pytest.raises(gs.InvalidInput, match=message):
            S.StabilityProblem.of(bad, m)
