"""granstab.linalg: sparse LU solves (faer, SuperLU, SuperLU on a METIS
order with static pivots) and the shift-invert operator for eigs, on
K - sigma M of real packings."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

import granstab as gs
from granstab import linalg
from granstab.linalg import ORDERINGS, factorize, metis_order, shift_invert_operator
from granstab.spectrum import mass_vector

CASES = [
    (method, ordering) for method, orderings in ORDERINGS.items() for ordering in orderings if ordering != "NATURAL"
]


def sheared(n: int, tol: float):
    """A jammed packing of n disks, sheared once by 1e-3 and relaxed to tol."""
    p = gs.random_packing(n, phi=0.88, seed=1)
    p.shear(1e-3)
    p.relax("fire", tol=tol)
    return p


@pytest.fixture(scope="module")
def sheared200():
    return sheared(200, 1e-12)


@pytest.fixture(scope="module")
def frictionless200():
    return gs.random_packing(200, phi=0.88, seed=2, model=gs.Model(mu=0.0))


@pytest.mark.parametrize("method, ordering", CASES)
def test_solve_agrees_with_spsolve(sheared200, method, ordering):
    K, m = sheared200.stiffness_matrix(), mass_vector(sheared200)
    A = (K - 1e-3 * sp.diags(m)).tocsc()
    rng = np.random.default_rng(0)
    b = rng.standard_normal(A.shape[0])
    lu = factorize(A, method, ordering)
    x = lu.solve(b)
    ref = sla.spsolve(A, b)
    assert np.max(np.abs(x - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert np.max(np.abs(A @ x - b)) / (sla.norm(A, np.inf) * np.max(np.abs(x))) < 1e-12
    B = rng.standard_normal((A.shape[0], 3))
    X = lu.solve(B)
    assert X.shape == B.shape
    assert np.max(np.abs(A @ X - B)) <= 1e-10 * np.max(np.abs(X)) * sla.norm(A, np.inf)
    assert lu.nnz >= A.nnz


def test_frictionless_k_has_empty_rows_yet_k_minus_sigma_m_solves(frictionless200):
    K, m = frictionless200.stiffness_matrix(), mass_vector(frictionless200)
    assert np.all(np.diff(K.indptr)[2::3] == 0)  # rotational rows are empty
    for method in ORDERINGS:
        A = K - 1e-2 * sp.diags(m)
        b = np.ones(A.shape[0])
        x = factorize(A, method).solve(b)
        assert np.max(np.abs(A @ x - b)) < 1e-9
        with pytest.raises(gs.SingularMatrixError, match="singular"):
            factorize(K, method)


@pytest.mark.parametrize("method", list(ORDERINGS))
def test_eigs_shift_invert_matches_dense_eigenvalues(sheared200, method):
    p = sheared200
    K, m = p.stiffness_matrix(), mass_vector(p)
    D = sp.diags(1.0 / m) @ K
    lam = np.linalg.eigvals(D.toarray())
    # a shift inside the spectrum, away from any eigenvalue
    sigma = float(np.quantile(lam.real, 0.3))
    sigma += 0.5 * np.min(np.abs(lam - sigma))
    k = 6
    op = shift_invert_operator(K, m, sigma, method=method)
    found = sla.eigs(D, k=k, sigma=sigma, OPinv=op, return_eigenvectors=False)
    near = lam[np.argsort(np.abs(lam - sigma))]
    assert np.abs(near[k] - sigma) > np.abs(near[k - 1] - sigma) * (1 + 1e-6), "ambiguous k-th neighbour"
    for z in found:
        nearest = near[:k][np.argmin(np.abs(near[:k] - z))]
        assert abs(z - nearest) <= 1e-9 * abs(nearest), (z, nearest)
    assert sorted(np.abs(found - sigma)) == pytest.approx(np.abs(near[:k] - sigma), rel=1e-9)


def test_operator_is_d_minus_sigma_inverse(sheared200):
    K, m = sheared200.stiffness_matrix(), mass_vector(sheared200)
    op = shift_invert_operator(K, m, 0.05)
    x = np.random.default_rng(1).standard_normal(K.shape[0])
    y = op @ x
    D = sp.diags(1.0 / m) @ K
    assert np.max(np.abs(D @ y - 0.05 * y - x)) < 1e-9 * np.max(np.abs(x)) * sla.norm(D, np.inf) * 10
    Y = op @ np.c_[x, 2 * x]
    assert np.max(np.abs(Y[:, 1] - 2 * y)) <= 1e-12 * np.max(np.abs(y))


def test_bad_input_raises():
    A = sp.csr_matrix(np.array([[2.0, 1.0], [1.0, 3.0]]))
    with pytest.raises(gs.InvalidInput, match="square"):
        factorize(sp.csr_matrix(np.ones((2, 3))))
    with pytest.raises(gs.InvalidInput, match="scipy.sparse"):
        factorize(np.eye(2))
    with pytest.raises(gs.InvalidInput, match="real"):
        factorize(A.astype(complex))
    bad = A.copy()
    bad.data[0] = np.nan
    for method in ORDERINGS:
        with pytest.raises(gs.InvalidInput, match="finite"):
            factorize(bad, method)
        lu = factorize(A, method)
        with pytest.raises(gs.InvalidInput, match="shape"):
            lu.solve(np.ones(3))
        with pytest.raises(gs.InvalidInput, match="shape"):
            lu.solve(np.ones((3, 2)))
        with pytest.raises(gs.InvalidInput, match="finite"):
            lu.solve(np.array([1.0, np.nan]))
        with pytest.raises(gs.InvalidInput, match="real"):
            lu.solve(np.array([1.0, 1j]))
        with pytest.raises(gs.SingularMatrixError, match="singular"):
            factorize(sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 4.0]])), method)
    with pytest.raises(gs.InvalidInput, match="method"):
        factorize(A, "umfpack")
    with pytest.raises(gs.InvalidInput, match="ordering"):
        factorize(A, "faer", "MMD_AT_PLUS_A")
    with pytest.raises(gs.InvalidInput, match="ordering"):
        factorize(A, "superlu", "nested")
    with pytest.raises(gs.InvalidInput, match="mass_diagonal"):
        shift_invert_operator(A, np.ones(3), 0.1)
    with pytest.raises(gs.InvalidInput, match="mass_diagonal"):
        shift_invert_operator(A, np.array([1.0, -1.0]), 0.1)
    with pytest.raises(gs.InvalidInput, match="sigma"):
        shift_invert_operator(A, np.ones(2), np.nan)
    with pytest.raises(gs.InvalidInput, match="sigma"):
        shift_invert_operator(A, np.ones(2), "0.1")


def test_core_refuses_malformed_csr():
    with pytest.raises(gs.InvalidInput, match="unsorted"):
        gs._core.SparseLU(np.ones(2), np.array([1, 0]), np.array([0, 2, 2]), 2)
    with pytest.raises(gs.InvalidInput, match=r"ordering: unknown \"metis\" \(use one of \[\"colamd\", \"amd\"\]\)"):
        gs._core.SparseLU(np.ones(1), np.array([0]), np.array([0, 1]), 1, "metis")


def test_faer_orderings_are_the_cores():
    """ORDERINGS["faer"] lists the core's orders by name, its default first."""
    names = gs._core.lu_orderings()
    assert ORDERINGS["faer"] == tuple(names) and len(names) == len(set(names)) >= 2
    one = (np.ones(1), np.array([0]), np.array([0, 1]), 1)
    assert gs._core.SparseLU(*one).ordering == names[0]
    for name in names:
        assert gs._core.SparseLU(*one, name).ordering == name
        assert factorize(sp.eye(3, format="csr"), "faer", name).ordering == name


# ------------------------------------------------ METIS order, static pivots
@pytest.fixture(scope="module")
def sheared1000():
    return sheared(1000, 1e-10)


def test_metis_order_is_a_permutation_keeping_particles_together(sheared200):
    K = sheared200.stiffness_matrix()
    for merge in (True, False):
        p = metis_order(K - 1e-3 * sp.diags(mass_vector(sheared200)), merge_rows=merge)
        assert np.array_equal(np.sort(p), np.arange(K.shape[0]))
    # with merged rows the 3 DOFs of each particle in contact (their rows
    # share a pattern) are consecutive, in order; a rattler's rows do not
    where = np.empty(K.shape[0], dtype=int)
    where[metis_order(K + sp.identity(K.shape[0]))] = np.arange(K.shape[0])
    touching = np.flatnonzero(sheared200.contact_numbers() > 0)
    assert touching.size > 0.8 * sheared200.n
    first = where[3 * touching]
    assert np.array_equal(where[3 * touching + 1], first + 1) and np.array_equal(where[3 * touching + 2], first + 2)


@pytest.mark.parametrize("ordering", ["metis", "metis-dofs"])
def test_static_pivoting_solves_inside_the_spectrum_like_superlu(sheared1000, ordering):
    """Shifts at the bottom and in the middle of the spectrum (K - sigma M
    indefinite) and K itself plus a tiny shift: small residuals, the same
    solution as SuperLU's default (COLAMD, partial pivoting)."""
    K, m = sheared1000.stiffness_matrix(), mass_vector(sheared1000)
    b = np.random.default_rng(2).standard_normal((K.shape[0], 2))
    for sigma in (-1e-6, 1e-3, 0.3, 1.0):
        A = (K - sigma * sp.diags(m)).tocsc()
        lu = factorize(A, "superlu", ordering)
        x = lu.solve(b)
        ref = sla.splu(A).solve(b)
        scale = sla.norm(A, np.inf) * np.max(np.abs(x))
        assert np.max(np.abs(A @ x - b)) <= 1e-11 * scale, sigma
        assert lu.backward_error <= 1e3 * linalg.REFINE_ABOVE
        assert np.max(np.abs(x - ref)) <= 1e-7 * np.max(np.abs(ref)), sigma
    # nested dissection keeps the fill of a symmetric order (MMD on A + A^T, no row pivoting)
    mmd = sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    assert lu.nnz <= 1.2 * mmd.nnz  # both SuperLU's supernodal storage


def test_static_pivoting_falls_back_to_partial_pivoting(sheared200, monkeypatch):
    K, m = sheared200.stiffness_matrix(), mass_vector(sheared200)
    A = K - 0.1 * sp.diags(m)
    monkeypatch.setattr(linalg.factorization, "REFINE_ABOVE", 1e-40)  # every probe is now "poor"
    lu = factorize(A, "superlu", "metis")
    assert (lu.method, lu.ordering) == ("faer", "colamd")
    b = np.ones(A.shape[0])
    assert np.max(np.abs(A @ lu.solve(b) - b)) < 1e-10
    monkeypatch.setattr(linalg.factorization, "REFINE_ABOVE", 1.0)
    assert not factorize(A, "superlu", "metis").refined


def test_static_pivoting_refuses_singular_and_bad_input(frictionless200):
    K = frictionless200.stiffness_matrix()
    for ordering in ("metis", "metis-dofs"):
        with pytest.raises(gs.SingularMatrixError, match="singular"):
            factorize(K, "superlu", ordering)  # the empty rotational rows
        with pytest.raises(gs.SingularMatrixError, match="singular"):
            factorize(sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 4.0]])), "superlu", ordering)
        with pytest.raises(gs.InvalidInput, match="A: expected a square"):
            factorize(sp.csr_matrix(np.ones((3, 2))), "superlu", ordering)
        bad = sp.csr_matrix(np.array([[1.0, np.nan], [0.0, 1.0]]))
        with pytest.raises(gs.InvalidInput, match="A: values must be finite"):
            factorize(bad, "superlu", ordering)
    with pytest.raises(gs.InvalidInput, match="A: expected a square"):
        metis_order(sp.csr_matrix(np.ones((3, 2))))
    one = factorize(sp.csr_matrix(np.array([[4.0]])), "superlu", "metis")
    assert one.solve(np.array([2.0])) == pytest.approx([0.5])


def test_eigenvalues_through_metis_agree_with_scipy_default_eigs(sheared1000):
    """k = 20 nearest 0.3 at 3N = 3e3: the METIS / static-pivot operator in
    ARPACK against scipy's own shift-invert (SuperLU COLAMD, partial pivoting)."""
    K, m = sheared1000.stiffness_matrix(), mass_vector(sheared1000)
    D = (sp.diags(1.0 / m) @ K).tocsr()
    k, sigma = 20, 0.3
    op = shift_invert_operator(K, m, sigma, method="superlu", ordering="metis")
    v0 = np.random.default_rng(0).standard_normal(K.shape[0])
    found = sla.eigs(D, k=k, sigma=sigma, OPinv=op, v0=v0, tol=1e-12, return_eigenvectors=False)
    assert op.solves >= k
    ref = sla.eigs(D, k=k + 2, sigma=sigma, return_eigenvectors=False)
    ref = ref[np.argsort(np.abs(ref - sigma))]
    assert np.abs(ref[k] - sigma) > np.abs(ref[k - 1] - sigma) * (1 + 1e-6), "ambiguous k-th neighbour"
    for z in found:
        assert np.min(np.abs(ref[:k] - z)) <= 1e-10 * abs(z), z
    assert sorted(np.abs(found - sigma)) == pytest.approx(np.abs(ref[:k] - sigma), rel=1e-9)


def test_transposed_solves(sheared200, monkeypatch):
    K, m = sheared200.stiffness_matrix(), mass_vector(sheared200)
    A = (K - 0.3 * sp.diags(m)).tocsc()
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    ref = sla.spsolve(A.T.tocsc(), b)
    for ordering in ("MMD_AT_PLUS_A", "metis"):
        x = factorize(A, "superlu", ordering).solve_transposed(b)
        assert np.max(np.abs(x - ref)) <= 1e-9 * np.max(np.abs(ref)), ordering
    # a threshold just under this probe's backward error turns refinement on
    monkeypatch.setattr(linalg.factorization, "REFINE_ABOVE", 0.5 * factorize(A, "superlu", "metis").backward_error)
    lu = factorize(A, "superlu", "metis")
    assert lu.refined and lu.method == "superlu"
    assert np.max(np.abs(lu.solve_transposed(b) - ref)) <= 1e-9 * np.max(np.abs(ref))
    faer = factorize(A, "faer")
    assert lu.transposed and not faer.transposed  # the capability is explicit
    with pytest.raises(gs.InvalidInput, match="solve_transposed"):
        faer.solve_transposed(b)


def test_one_shift_invert_in_both_frames_and_exact_only_when_asked(sheared200):
    """linalg.ShiftInvert is the one shift-invert operator: its dynamical frame
    (D - s)^-1 and its scaled frame (A - s)^-1 = M^1/2 (D - s)^-1 M^-1/2 agree,
    each solves D y - s y = x; K itself (singular: the translations) is
    refused at exactly 0 and factored at a shift moved below 0 otherwise."""
    K, m = sheared200.stiffness_matrix(), mass_vector(sheared200)
    si = linalg.ShiftInvert(K, m, 0.05, norm=1.0)
    x = np.random.default_rng(3).standard_normal(K.shape[0])
    y = si.dynamical(x)
    D = sp.diags(1.0 / m) @ K
    assert np.max(np.abs(D @ y - 0.05 * y - x)) < 1e-8 * np.max(np.abs(x)) * sla.norm(D, np.inf)
    sq = np.sqrt(m)
    assert np.allclose(si.scaled(sq * x) / sq, y, rtol=1e-10, atol=1e-12 * np.max(np.abs(y)))
    assert si.solves == 2 and si.attempts == 0 and si.shift == 0.05
    with pytest.raises(gs.SingularMatrixError, match="singular at sigma = 0"):
        linalg.ShiftInvert(K, m, 0.0, exact=True)
    with pytest.raises(gs.SingularMatrixError, match="singular"):
        shift_invert_operator(K, m, 0.0)
    moved = linalg.ShiftInvert(K, m, 0.0, norm=2.0)
    assert moved.requested == moved.shift == -linalg.ZERO_SHIFT * 2.0


def test_the_superlu_defaults_refuse_a_singular_matrix_by_class():
    singular = sp.csc_matrix(np.array([[1.0, 2.0], [2.0, 4.0]]))
    for lu in (linalg.superlu, linalg.superlu_pivoting, linalg.metis_superlu):
        with pytest.raises(gs.SingularMatrixError, match="singular"):
            lu(singular)
    assert np.allclose(linalg.superlu(sp.csc_matrix(np.array([[2.0, 1.0], [1.0, 3.0]]))).solve(np.ones(2)), [0.4, 0.2])


@pytest.mark.parametrize(
    ("method", "ordering"), [("faer", "colamd"), ("faer", "amd"), ("superlu", None), ("superlu", "metis")]
)
def test_factorize_refuses_a_packings_own_k(sheared200, method, ordering):
    """K itself is singular (the two translations; rattlers): every back end
    raises SingularMatrixError (an exact zero pivot, or the probe's growth), never a solution of
    norm 1e17 (issue of the factorization contract)."""
    K = sheared200.stiffness_matrix()
    with pytest.raises(gs.SingularMatrixError, match="singular"):
        factorize(K, method, ordering)


def test_a_reused_metis_order_gives_the_same_solve(sheared200):
    """factorize(..., permutation=metis_order(...)) of a matrix with the same
    pattern equals the factorization that orders it itself; a permutation
    that is not one is refused by name."""
    K = sheared200.stiffness_matrix()
    m = mass_vector(sheared200)
    A = K - 0.05 * sp.diags(m)
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    own = factorize(A, "superlu", "metis").solve(b)
    reused = factorize(A, "superlu", "metis", permutation=metis_order(A)).solve(b)
    assert np.array_equal(own, reused)
    with pytest.raises(gs.InvalidInput, match="permutation"):
        factorize(A, "superlu", "metis", permutation=np.zeros(A.shape[0], int))
    with pytest.raises(gs.InvalidInput, match="permutation"):
        factorize(A, "faer", permutation=metis_order(A))
