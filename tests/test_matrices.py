"""The stability matrix through the Python API: exact against central
differences of the code's own forces + history update, orders, D = M^-1 K,
zero modes, and dense vs sparse (shift-invert ARPACK) eigenvalues."""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import granstab as gs


def fd_stiffness(p, eps):
    n = p.n
    k = np.zeros((3 * n, 3 * n))
    for col in range(3 * n):
        dq = np.zeros((n, 3))
        dq[col // 3, col % 3] = eps
        fp = p.trial_forces(dq)
        fm = p.trial_forces(-dq)
        k[:, col] = -(fp - fm).ravel() / (2 * eps)
    return k


def test_stiffness_matches_finite_differences_with_history(sheared64):
    """Moderate overlaps (>= 1e-4 here): eps = 1e-8 makes truncation ~1e-8 and
    rounding ~1e-8 of max|K| (see rust/core/tests/jacobian_fd.rs); the smooth
    law's C1 points (tau = 0, s = 1) add O(eps/t*), hence 1e-5."""
    p = sheared64
    assert p.contact_table()["delta"].min() > 1e-4
    k = p.stiffness_matrix().toarray()
    kfd = fd_stiffness(p, 1e-8)
    assert np.abs(k - kfd).max() < 1e-5 * np.abs(k).max()
    assert np.abs(k - k.T).max() > 1e-4 * np.abs(k).max(), "history makes K non-symmetric"


def test_frictionless_stiffness_is_symmetric(jammed64):
    p = jammed64.with_model(gs.Model(mu=0.0))
    k = p.stiffness_matrix()
    assert abs(k - k.T).max() <= 1e-15 * abs(k).max()
    kfd = fd_stiffness(p, 1e-7)
    assert np.abs(k.toarray() - kfd).max() < 1e-6 * abs(k).max()


def test_orders_masses_and_zero_modes(sheared64):
    p = sheared64
    n = p.n
    kp = p.stiffness_matrix("particle").toarray()
    kq = p.stiffness_matrix("paper").toarray()
    perm = np.array([(r % 3) * n + r // 3 for r in range(3 * n)])
    assert np.array_equal(kq[np.ix_(perm, perm)], kp)
    m = np.repeat(p.masses, 3) * np.tile([1.0, 1.0, p.model.I0], n)
    d = p.dynamical_matrix().toarray()
    np.testing.assert_allclose(d, kp / m[:, None], rtol=1e-15, atol=0)
    for a in range(2):
        u = np.zeros(3 * n)
        u[a::3] = 1.0
        assert np.abs(d @ u).max() < 1e-13 * np.abs(d).max()
    assert isinstance(p.dynamical_matrix(), sp.csr_matrix)


def test_dense_and_shift_invert_eigenvalues_agree(sheared64):
    d = sheared64.dynamical_matrix()
    dense = np.linalg.eigvals(d.toarray())
    sigma = 0.05
    sparse = spla.eigs(d.tocsc(), k=8, sigma=sigma, return_eigenvectors=False)
    for lam in sparse:
        assert np.min(np.abs(dense - lam)) < 1e-9 * np.abs(dense).max()
    # the 8 dense eigenvalues nearest sigma are the ones ARPACK found
    nearest = dense[np.argsort(np.abs(dense - sigma))[:8]]
    assert np.allclose(np.sort(np.abs(nearest - sigma)), np.sort(np.abs(sparse - sigma)), atol=1e-9)


def test_translations_are_the_zero_modes_of_a_relaxed_packing(jammed64):
    p = jammed64.with_model(gs.Model(mu=0.0))
    lam = np.linalg.eigvalsh(p.dynamical_matrix().toarray()[np.ix_(*[np.r_[0 : 3 * p.n]] * 2)])
    # frictionless: rotations are free (n zeros), plus 2 translations and rattlers
    z = p.contact_numbers()
    rattlers = np.sum(z < 3)
    assert lam.min() > -1e-12
    assert np.sum(np.abs(lam) < 1e-12) >= p.n + 2
    assert np.sum(np.abs(lam) < 1e-12) <= p.n + 2 + 2 * rattlers


def test_default_time_step_bounds_the_spectrum(sheared64):
    """default_dt = fraction * 2 / omega_max with omega_max^2 a Gershgorin bound:
    it must lie above every |lambda| of D, and not absurdly far above."""
    p = sheared64
    bound = (2 * gs.packing._core.DYNAMICS_DT_FRACTION / p.default_dt()) ** 2
    lam_max = np.abs(np.linalg.eigvals(p.dynamical_matrix().toarray())).max()
    assert lam_max <= bound < 20 * lam_max
