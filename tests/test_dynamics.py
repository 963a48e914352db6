"""Integrators and observables through the Python API."""

import numpy as np
import pytest

import granstab as gs


def test_fire_relaxes_frictionless_500_to_1e13():
    p = gs.random_packing(500, phi=0.88, seed=11, model=gs.Model(mu=0.0), tol=1e-13)
    assert p.max_force() < 1e-13
    assert p.pressure() > 0 and 3.9 < p.contact_numbers().mean() < 6.0


def test_relaxed_forces_balance_and_stress_is_consistent(sheared64):
    p = sheared64
    f = p.forces()
    assert np.abs(f).max() < 1e-11
    s = p.stress()
    # torque balance on every particle (sum_j ft = 0) leaves the stress
    # asymmetric only because the two contact points lie delta apart:
    # sigma_xy - sigma_yx = (1/L^2) sum_c delta_c ft_c
    c = p.contact_table()
    assert s[0, 1] - s[1, 0] == pytest.approx(np.sum(c["delta"] * c["ft"]) / p.box_side**2, rel=1e-6)
    assert p.pressure() == pytest.approx(p.particle_pressure().sum(), rel=1e-12)
    assert p.pressure() == pytest.approx(-0.5 * np.trace(s), rel=1e-12)
    assert p.shear_stress() > 0, "positive shear loads the packing"
    z = p.contact_numbers()
    assert z.sum() == 2 * len(p.contacts[0])


def test_newtonian_momentum_and_frictionless_energy(jammed64):
    rng = np.random.default_rng(0)
    p = jammed64.with_model(gs.Model(mu=0.0))
    v = 1e-3 * rng.standard_normal((p.n, 2))
    p.set_velocities(v - v.mean(0))
    e0 = p.kinetic_energy() + p.potential_energy()
    m0 = (p.masses[:, None] * p.velocities).sum(0)
    p.run(5000)
    m1 = (p.masses[:, None] * p.velocities).sum(0)
    assert np.abs(m1 - m0).max() < 1e-15
    assert abs(p.kinetic_energy() + p.potential_energy() - e0) < 1e-3 * e0


def test_too_large_dt_is_reported_with_its_step(jammed64):
    p = jammed64.copy()
    p.set_velocities(np.full((p.n, 2), 1e-3))
    with pytest.raises(gs.SimulationError, match="step"):
        p.run(10000, dt=50 * p.default_dt())


def test_damped_relaxation_and_fire_both_converge_but_follow_different_paths(jammed64):
    a, b = jammed64.copy(), jammed64.copy()
    for p, method in ((a, "fire"), (b, "damped")):
        p.shear(1e-3)
        r = p.relax(method, tol=1e-12)
        assert r.converged and p.max_force() < 1e-12
    assert not np.allclose(a.positions, b.positions, rtol=0, atol=1e-12), "two paths, two equilibria"


def test_convergence_error_when_budget_runs_out(jammed64):
    p = jammed64.copy()
    p.shear(1e-2)
    with pytest.raises(gs.ConvergenceError):
        p.relax("fire", tol=1e-14, max_iter=3)
    r = p.relax("fire", tol=1e-14, max_iter=3, check=False)
    assert not r.converged


def test_thread_count_does_not_change_results(jammed64):
    runs = []
    for threads in (1, 2):
        p = gs.Packing(jammed64.positions, jammed64.radii, jammed64.box_side, model=jammed64.model, threads=threads)
        p.set_velocities(np.full((p.n, 2), 1e-3) * np.arange(p.n)[:, None] / p.n)
        p.run(300)
        runs.append((p.positions, p.forces(), p.contacts[2]))
    for x, y in zip(*runs):
        assert np.array_equal(x, y)


def test_contacts_round_trip_restores_the_state(sheared64):
    p = sheared64
    args = (p.wrapped_positions(), p.radii, p.box_side, p.gamma, p.model)
    q = gs.Packing(*args, angles=p.angles, contacts=p.contacts, images=p.images)
    np.testing.assert_array_equal(q.positions, p.positions)
    np.testing.assert_array_equal(q.forces(), p.forces())
    np.testing.assert_array_equal(q.contacts[2], p.contacts[2])
    np.testing.assert_array_equal(q.stiffness_matrix().toarray(), p.stiffness_matrix().toarray())


def test_wrapped_positions_are_images_in_the_primary_cell(sheared64):
    p = sheared64.copy()
    w = p.wrapped_positions()
    L = p.box_side
    # the primary cell is the square [0, L)^2 (docs/physics.md §2); images restore the positions
    assert np.all((w >= 0) & (w < L))
    assert np.issubdtype(p.images.dtype, np.integer) and p.images.shape == (p.n, 2)
    np.testing.assert_allclose(p.cell.unwrap(w, p.images), p.positions, rtol=0, atol=1e-12 * L)
    q = gs.Packing(w, p.radii, p.box_side, p.gamma, p.model, angles=p.angles, contacts=p.contacts)
    np.testing.assert_allclose(q.forces(), p.forces(), atol=1e-15)
