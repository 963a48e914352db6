"""The paper's linearization (docs/physics.md §4): the stability matrix as
the paper's Appendix writes it, an existing tangential displacement that
does not turn with the contact, against an independent numpy model of that
statement (central differences of forces in which the vector t moves by
the projection (1 - n n^T) dd and the rotations, and never turns), and
against the exact K of the same scene."""

import numpy as np
import pytest

import granstab as gs
from granstab.errors import InvalidInput

K_N, K_T, MU = 1.0, 2.0 / 7.0, 0.5


def three_disks(taus):
    """Three overlapping disks in a large box (no image), with histories."""
    x = np.array([[5.0, 5.0], [6.15, 5.1], [5.3, 5.9]])
    r = np.array([0.5, 0.7, 0.5])
    p = gs.Packing(x, r, 20.0, model=gs.Model(mu=MU), angles=[0.3, -1.1, 2.0], masses=[1.0, 1.7, 0.6])
    i, j, _ = p.contacts
    assert i.size == 3
    return gs.Packing(
        x,
        r,
        20.0,
        model=gs.Model(mu=MU),
        angles=[0.3, -1.1, 2.0],
        masses=[1.0, 1.7, 0.6],
        contacts=(i, j, np.array(taus)),
    )


def paper_forces(x, theta_t, r, contacts, t0, n0):
    """Generalized forces of the paper's model at positions x and reduced
    angles theta_t (displaced from the reference), each contact's vector
    t = t0 + (1 - n0 n0^T) dd - (dtt_i + dtt_j) e0 (no turning): the
    Appendix's Eq. for dt, integrated along a straight step from the
    reference where the contact had normal n0."""
    f = np.zeros((x.shape[0], 3))
    for (i, j), tv0, nn0, (dd0, dth0) in zip(contacts[0], t0, n0, contacts[1]):
        d = x[i] - x[j]
        rr = np.linalg.norm(d)
        n = d / rr
        delta = r[i] + r[j] - rr
        dd = d - dd0
        e0 = np.array([-nn0[1], nn0[0]])
        tv = tv0 + dd - nn0 * (nn0 @ dd) - ((theta_t[i] + theta_t[j]) - dth0) * e0
        h = K_T * np.sqrt(delta)
        tstar = MU * K_N * delta / K_T
        s = np.linalg.norm(tv) / tstar
        assert s < 1
        ft = -h * (1 + s - s * s) * tv
        fn = K_N * delta**1.5 * n
        torque = -(n[0] * ft[1] - n[1] * ft[0])  # T~ = -(n x F_t)_z, the same for i and j
        f[i, :2] += fn + ft
        f[j, :2] -= fn + ft
        f[i, 2] += torque
        f[j, 2] += torque
    return f


def numpy_paper_k(p):
    """-df/dq of paper_forces by central differences (step 1e-7)."""
    x0 = p.positions.copy()
    th0 = p.angles * p.radii
    c = p.contact_table()
    pairs = list(zip(c.i, c.j))
    n0, t0 = [], []
    for (i, j), tau in zip(pairs, c.tau):
        d = x0[i] - x0[j]
        n = d / np.linalg.norm(d)
        n0.append(n)
        t0.append(tau * np.array([-n[1], n[0]]))
    ref = [(x0[i] - x0[j], th0[i] + th0[j]) for i, j in pairs]
    k = np.zeros((3 * p.n, 3 * p.n))
    h = 1e-7
    for col in range(3 * p.n):
        out = []
        for sign in (1, -1):
            dq = np.zeros((p.n, 3))
            dq[col // 3, col % 3] = sign * h
            out.append(paper_forces(x0 + dq[:, :2], th0 + dq[:, 2], p.radii, (pairs, ref), t0, n0).ravel())
        k[:, col] = -(out[0] - out[1]) / (2 * h)
    return k


def test_forces_of_the_numpy_model_are_the_packings():
    """The independent model is the code's force law at the reference state."""
    p = three_disks([0.004, -0.006, 0.002])
    c = p.contact_table()
    pairs = list(zip(c.i, c.j))
    x, th = p.positions, p.angles * p.radii
    n0 = [(x[i] - x[j]) / np.linalg.norm(x[i] - x[j]) for i, j in pairs]
    t0 = [tau * np.array([-n[1], n[0]]) for tau, n in zip(c.tau, n0)]
    ref = [(x[i] - x[j], th[i] + th[j]) for i, j in pairs]
    assert np.allclose(paper_forces(x, th, p.radii, (pairs, ref), t0, n0), p.forces(), rtol=1e-12, atol=1e-15)


def test_paper_k_is_the_appendix_model_and_differs_from_exact_by_the_turning():
    p = three_disks([0.004, -0.006, 0.002])
    kp = p.stiffness_matrix(linearization="paper").toarray()
    ke = p.stiffness_matrix().toarray()
    k_fd = numpy_paper_k(p)
    scale = np.abs(kp).max()
    assert np.abs(kp - k_fd).max() < 2e-6 * scale
    # the exact K is not the Appendix's model: the turning term is far above the FD error
    assert np.abs(ke - k_fd).max() > 1e-4 * scale
    # and D of the paper's linearization uses the scene's own masses and I0
    m = np.repeat(p.masses, 3) * np.tile([1.0, 1.0, p.model.I0], p.n)
    assert np.allclose(p.dynamical_matrix(linearization="paper").toarray(), kp / m[:, None], rtol=1e-14, atol=0)


def test_at_zero_history_both_linearizations_agree_exactly():
    p = three_disks([0.0, 0.0, 0.0])
    assert (p.stiffness_matrix(linearization="paper") != p.stiffness_matrix()).nnz == 0
    assert (p.dynamical_matrix("paper", linearization="paper") != p.dynamical_matrix("paper")).nnz == 0


def test_pair_free_scene_is_symmetric_only_under_the_paper_linearization():
    """Harmonic + constant k_t + abrupt cap, no contact sliding: symmetric K
    under "paper", an antisymmetric part ~ |F_t| / r under "exact"
    (docs/physics.md §4). Seed 0: no contact at the cap after 5 steps of
    2e-3 (seed 3's packing has one)."""
    p = gs.random_packing(64, phi=0.88, seed=0)
    for _ in range(5):
        p.shear(2e-3)
        p.relax("fire", tol=1e-12)
    q = p.with_model(gs.Model.scene("harmonic-abrupt", mu=10.0), keep_history=True)
    assert np.any(q.contact_table().tau != 0) and q.sliding_contacts() == 0
    kp = q.stiffness_matrix(linearization="paper")
    ke = q.stiffness_matrix()
    scale = abs(kp).max()
    assert abs(kp - kp.T).max() < 1e-14 * scale
    assert abs(ke - ke.T).max() > 1e-8 * scale


def test_census_and_problem_take_the_linearization(sheared64):
    from granstab.spectrum import StabilityProblem

    a = gs.census(sheared64, method="dense", linearization="paper").eigenvalues
    kp = sheared64.dynamical_matrix(linearization="paper").toarray()
    b = np.linalg.eigvals(kp)
    assert np.allclose(np.sort_complex(a), np.sort_complex(b), atol=1e-9 * np.abs(b).max())
    prob = StabilityProblem.of(sheared64, linearization="paper")
    assert abs(prob.K - sheared64.stiffness_matrix(linearization="paper")).max() == 0
    with pytest.raises(InvalidInput, match="linearization"):
        sheared64.stiffness_matrix(linearization="appendix")
    with pytest.raises(InvalidInput, match="linearization"):
        StabilityProblem.of((prob.K, prob.mass), linearization="paper")
