"""granstab.linalg: sparse LU solves (faer, SuperLU) and the shift-invert
operator for eigs, on K - sigma M of real packings."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

import granstab as gs
from granstab.linalg import ORDERINGS, factorize, shift_invert_operator

CASES = [(method, ordering) for method, orderings in ORDERINGS.items() for ordering in orderings
         if ordering != "NATURAL"]


def mass_diagonal(p):
    """diag M = (m, m, I0 m) per particle, interleaved like K's rows."""
    return (p.masses[:, None] * np.array([1.0, 1.0, p.model.I0])).ravel()


@pytest.fixture(scope="module")
def sheared200():
    p = gs.random_packing(200, phi=0.88, seed=1)
    p.shear(1e-3)
    p.relax("fire", tol=1e-12)
    return p


@pytest.fixture(scope="module")
def frictionless200():
    return gs.random_packing(200, phi=0.88, seed=2, model=gs.Model(mu=0.0))


@pytest.mark.parametrize("method, ordering", CASES)
def test_solve_agrees_with_spsolve(sheared200, method, ordering):
    K, m = sheared200.stiffness_matrix(), mass_diagonal(sheared200)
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
    K, m = frictionless200.stiffness_matrix(), mass_diagonal(frictionless200)
    assert np.all(np.diff(K.indptr)[2::3] == 0)  # rotational rows are empty
    for method in ORDERINGS:
        A = K - 1e-2 * sp.diags(m)
        b = np.ones(A.shape[0])
        x = factorize(A, method).solve(b)
        assert np.max(np.abs(A @ x - b)) < 1e-9
        with pytest.raises(ValueError, match="singular"):
            factorize(K, method)


@pytest.mark.parametrize("method", list(ORDERINGS))
def test_eigs_shift_invert_matches_dense_eigenvalues(sheared200, method):
    p = sheared200
    K, m = p.stiffness_matrix(), mass_diagonal(p)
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
    K, m = sheared200.stiffness_matrix(), mass_diagonal(sheared200)
    op = shift_invert_operator(K, m, 0.05)
    x = np.random.default_rng(1).standard_normal(K.shape[0])
    y = op @ x
    D = sp.diags(1.0 / m) @ K
    assert np.max(np.abs(D @ y - 0.05 * y - x)) < 1e-9 * np.max(np.abs(x)) * sla.norm(D, np.inf) * 10
    Y = op @ np.c_[x, 2 * x]
    assert np.max(np.abs(Y[:, 1] - 2 * y)) <= 1e-12 * np.max(np.abs(y))


def test_bad_input_raises():
    A = sp.csr_matrix(np.array([[2.0, 1.0], [1.0, 3.0]]))
    with pytest.raises(ValueError, match="square"):
        factorize(sp.csr_matrix(np.ones((2, 3))))
    with pytest.raises(TypeError, match="scipy.sparse"):
        factorize(np.eye(2))
    with pytest.raises(TypeError, match="real"):
        factorize(A.astype(complex))
    bad = A.copy()
    bad.data[0] = np.nan
    for method in ORDERINGS:
        with pytest.raises(ValueError, match="finite"):
            factorize(bad, method)
        lu = factorize(A, method)
        with pytest.raises(ValueError, match="shape"):
            lu.solve(np.ones(3))
        with pytest.raises(ValueError, match="shape"):
            lu.solve(np.ones((3, 2)))
        with pytest.raises(ValueError, match="finite"):
            lu.solve(np.array([1.0, np.nan]))
        with pytest.raises(TypeError, match="real"):
            lu.solve(np.array([1.0, 1j]))
        with pytest.raises(ValueError, match="singular"):
            factorize(sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 4.0]])), method)
    with pytest.raises(ValueError, match="method"):
        factorize(A, "umfpack")
    with pytest.raises(ValueError, match="ordering"):
        factorize(A, "faer", "MMD_AT_PLUS_A")
    with pytest.raises(ValueError, match="mass_diagonal"):
        shift_invert_operator(A, np.ones(3), 0.1)
    with pytest.raises(ValueError, match="mass_diagonal"):
        shift_invert_operator(A, np.array([1.0, -1.0]), 0.1)
    with pytest.raises(ValueError, match="sigma"):
        shift_invert_operator(A, np.ones(2), np.nan)
    with pytest.raises(TypeError, match="sigma"):
        shift_invert_operator(A, np.ones(2), "0.1")


def test_core_refuses_malformed_csr():
    with pytest.raises(ValueError, match="unsorted"):
        gs._core.SparseLU(np.ones(2), np.array([1, 0]), np.array([0, 2, 2]), 2)
    with pytest.raises(ValueError, match="ordering"):
        gs._core.SparseLU(np.ones(1), np.array([0]), np.array([0, 1]), 1, "metis")
