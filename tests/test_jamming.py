"""The Newton finisher of a preparation (granstab.jamming): the frictionless
K is the energy's Hessian, the sparse Cholesky solves and refuses what it
must, and a packing finished by Newton is a true minimum, bit for bit the
same for any thread count."""

import numpy as np
import pytest
import scipy.sparse as sp

import granstab as gs
from granstab import _core
from granstab.errors import InvalidInput
from granstab.jamming import MIN_CONTACTS, backbone, cholesky, minimize_energy, reduced_hessian


def relaxed(n, tol, seed=2, phi=0.88):
    return gs.random_packing(n, phi=phi, seed=seed, model=gs.Model(mu=0.0), tol=tol)


def test_the_frictionless_stiffness_is_the_hessian_of_the_energy():
    p = relaxed(64, 1e-3)  # forces well above the differences' error
    k = p.stiffness_matrix().toarray()
    assert np.abs(k - k.T).max() <= 1e-14 * np.abs(k).max()
    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(3):
        dq = np.zeros((p.n, 3))
        dq[:, :2] = rng.normal(size=(p.n, 2))
        forward, backward = p.copy(), p.copy()
        forward.displace(h * dq)
        backward.displace(-h * dq)
        # f = -dE/dq, K = -df/dq (central differences)
        de = (forward.potential_energy() - backward.potential_energy()) / (2 * h)
        assert de == pytest.approx(-np.sum(p.forces() * dq), rel=1e-6)
        df = (forward.forces() - backward.forces()).ravel() / (2 * h)
        np.testing.assert_allclose(-df, k @ dq.ravel(), rtol=0, atol=1e-7 * np.abs(k @ dq.ravel()).max())


def test_the_cholesky_matches_a_direct_solve_and_refuses_indefinite_matrices():
    p = relaxed(120, 1e-10)
    h, _ = reduced_hessian(p, backbone(p))
    llt = cholesky(h)
    assert llt is not None and llt.n == h.shape[0] and llt.nnz_factor >= h.shape[0]
    b = np.random.default_rng(1).normal(size=h.shape[0])
    x = llt.solve(b)
    np.testing.assert_allclose(h @ x, b, atol=1e-9 * np.abs(b).max())
    assert cholesky(-h) is None
    assert cholesky((h - 2.0 * abs(h.diagonal()).max() * sp.identity(h.shape[0])).tocsr()) is None


def test_bad_input_to_the_cholesky_is_refused():
    a = sp.csr_matrix(np.array([[2.0, 1.0], [0.0, 2.0]]))
    with pytest.raises(InvalidInput, match="not symmetric"):
        cholesky(a)
    with pytest.raises(InvalidInput, match="indptr"):
        _core.sparse_cholesky(np.ones(1), np.zeros(1, dtype=np.int64), np.array([0, 1], dtype=np.int64), 2)
    llt = cholesky(sp.identity(3, format="csr"))
    with pytest.raises(InvalidInput, match="b"):
        llt.solve(np.ones(2))
    with pytest.raises(InvalidInput, match="finite"):
        llt.solve(np.array([1.0, np.nan, 0.0]))


def test_minimize_energy_needs_a_frictionless_model():
    p = gs.random_packing(32, phi=0.88, seed=1, tol=1e-8)
    with pytest.raises(InvalidInput, match="frictionless"):
        minimize_energy(p)


def test_a_packing_finished_by_newton_is_a_true_minimum():
    tol = 5e-14
    p = gs.random_packing(256, phi=0.86, seed=0, model=gs.Model(mu=0.0), finish="newton", tol=tol)
    assert p.max_force() < tol
    alive = backbone(p)
    i, j, _ = p.contacts
    kept = alive[i] & alive[j]
    z = np.bincount(i[kept], minlength=p.n) + np.bincount(j[kept], minlength=p.n)
    assert z[alive].min() >= MIN_CONTACTS
    assert alive.sum() > 0.8 * p.n
    # the pruned disks carry no force: every one of them has left its contacts
    assert np.abs(p.forces()[~alive]).max(initial=0.0) < tol
    h, _ = reduced_hessian(p, alive)
    eig = np.linalg.eigvalsh(h.toarray())
    assert eig.min() > 1e-10 * eig.max()
    # the same minimum FIRE finds from the same start, to the finisher's precision
    q = gs.random_packing(256, phi=0.86, seed=0, model=gs.Model(mu=0.0), tol=tol)
    assert p.potential_energy() == pytest.approx(q.potential_energy(), rel=1e-8)


def test_newton_preparation_is_the_same_for_any_thread_count():
    # 8000 disks have ~3 candidate pairs each: above the 16384 pairs from
    # which the core's force pass runs on the pool (system.rs PARALLEL_MIN_PAIRS)
    kw = dict(phi=0.9, seed=3, start="compressed", finish="newton", tol=1e-12)  # the quicker start
    one = gs.random_packing(8000, threads=1, **kw)
    two = gs.random_packing(8000, threads=2, **kw)
    np.testing.assert_array_equal(one.wrapped_positions(), two.wrapped_positions())
    np.testing.assert_array_equal(one.forces(), two.forces())


def test_finish_is_validated():
    with pytest.raises(InvalidInput, match="finish"):
        gs.random_packing(16, finish="cg")


def test_fire_in_pieces_takes_the_steps_of_one_run():
    whole = gs.prepare.initial_packing(200, 0.86, 4, (0.5, 0.7), gs.Model())
    pieces = whole.copy()
    r = whole.relax("fire", tol=1e-10)
    state, iterations = None, 0
    while pieces.max_force() >= 1e-10:
        piece, state = pieces.fire_resume(1e-10, 777, state)
        iterations += piece.iterations
    assert iterations == r.iterations
    np.testing.assert_array_equal(whole.wrapped_positions(), pieces.wrapped_positions())
    with pytest.raises(InvalidInput, match="missing"):
        pieces.fire_resume(1e-12, 10, {"dt": 0.1})


def test_the_default_preparation_reports_progress(capsys):
    p = gs.random_packing(64, phi=0.88, seed=1, progress=True)
    assert p.max_force() < 5e-14
    err = capsys.readouterr().err
    assert "prepare N = 64" in err and "FIRE:" in err


def test_newton_needs_fire_before_it():
    with pytest.raises(InvalidInput, match="relax='fire'"):
        gs.random_packing(16, relax="damped", finish="newton")
