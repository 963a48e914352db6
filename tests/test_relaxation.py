"""Every relaxation method reaches the paper's tolerance (5e-14) after an AQS
step, and Newton with the exact K converges in a few solves."""

import inspect
import math

import numpy as np
import pytest
import scipy.sparse

import granstab as gs
from granstab.newton import NEWTON_PARAMS, newton_relax


@pytest.fixture(scope="module")
def stepped():
    p = gs.random_packing(128, phi=0.88, seed=5, model=gs.Model(mu=0.5))
    for _ in range(3):
        p.shear(1e-4)
        p.relax("fire", tol=1e-12)
    p.shear(1e-5)
    return p


@pytest.mark.parametrize("method", ["fire", "damped", "newton"])
def test_each_method_reaches_the_paper_tolerance(stepped, method):
    p = stepped.copy()
    assert p.max_force() > 1e-8
    r = p.relax(method, tol=5e-14)
    assert r.converged and p.max_force() < 5e-14 and r.max_force == p.max_force()


def test_newton_finishes_damped_dynamics_quadratically(stepped):
    p = stepped.copy()
    rep = newton_relax(p, tol=5e-14, pre="damped", pre_tol=1e-8)
    assert rep.converged, rep.reason
    assert rep.iterations <= 3 and rep.pre_iterations > 0
    # quadratic: the first Newton step takes 1e-8 at least to ~1e-12
    assert rep.history[0] < 1e-11


def test_newton_finisher_stays_on_the_damped_path(stepped):
    """Finishing by Newton from 1e-9 moves the equilibrium by ~ pre_tol / k_soft,
    far less than FIRE's different path does."""
    a, b, c = stepped.copy(), stepped.copy(), stepped.copy()
    a.relax("damped", tol=5e-14)
    b.relax("newton", tol=5e-14, pre="damped", pre_tol=1e-9)
    c.relax("fire", tol=5e-14)
    d_newton = np.abs(a.positions - b.positions).max()
    d_fire = np.abs(a.positions - c.positions).max()
    assert d_newton < 0.1 * d_fire


def test_newton_reports_what_it_cannot_do(stepped):
    p = stepped.copy()
    rep = newton_relax(p, tol=5e-14, pre=None, max_iter=1)
    assert not rep.converged and "max_iter" in rep.reason
    with pytest.raises(gs.ConvergenceError, match="newton"):
        stepped.copy().relax("newton", tol=5e-14, pre=None, max_iter=1)
    with pytest.raises(gs.InvalidInput, match="rounding floor"):  # unreachable: refused before any step
        stepped.copy().relax("newton", tol=1e-30, pre=None)
    with pytest.raises(ValueError, match="pre"):
        newton_relax(stepped.copy(), 5e-14, pre="nope")
    with pytest.raises(TypeError, match="unknown Newton"):
        stepped.copy().relax("newton", bogus=1)


def test_newton_passes_its_own_settings_and_its_pre_relaxations(stepped):
    """Packing.relax("newton") hands NEWTON_PARAMS to newton_relax (they are
    its keywords) and the rest to the pre-relaxation, refused up front by the
    names that relaxation takes, even where it would not run."""
    keywords = [n for n, p in inspect.signature(newton_relax).parameters.items() if p.kind is p.POSITIONAL_OR_KEYWORD]
    assert set(NEWTON_PARAMS) <= set(keywords) and "eta" not in keywords
    r = stepped.copy().relax("newton", pre="fire", pre_tol=1e-8, max_step=0.05, abc=False)
    assert r.converged
    for pre, bad in ((None, "eta"), ("damped", "abc"), ("fire", "eta")):
        with pytest.raises(gs.InvalidInput, match=f"unknown Newton parameters \\['{bad}'\\].*pre={pre!r}"):
            stepped.copy().relax("newton", pre=pre, **{bad: 0.1})
    for bad in (dict(eta=-1.0), dict(max_halvings=10**6), dict(pre="fire", f_inc=0.5)):
        with pytest.raises(gs.InvalidInput, match=next(iter(bad)) if "pre" not in bad else "f_inc"):
            stepped.copy().relax("newton", **bad)


def test_preparation_is_reproducible_from_the_seed():
    a = gs.random_packing(64, phi=0.86, seed=11)
    b = gs.random_packing(64, phi=0.86, seed=11)
    c = gs.random_packing(64, phi=0.86, seed=12)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.radii, b.radii)
    assert not np.allclose(a.positions, c.positions)
    assert a.max_force() < 5e-14  # the paper's tolerance, frictionless
    assert a.model.frictional and np.all(a.contacts[2] == 0.0)  # friction on, zero history
    assert a.contacts[0].size > 64  # jammed: a contact network


def _tangent_step(p, dgamma, **kw):
    from granstab.stepping import TangentRelax

    q = p.copy()
    relax = TangentRelax(p, 5e-14, **kw)
    q.shear(dgamma)
    return q, relax(q)


def test_tangent_relaxation_reaches_the_tolerance_in_few_newton_steps(stepped):
    """From a relaxed state, one AQS step of 1e-4 relaxed along the linear
    response: max|f| < 5e-14 in a few dozen chord steps at most, bit-identical
    when repeated from the same PackingState (as every AQS step starts), and
    the equilibrium of FIRE's path to ~1e-6 in the stress (the two paths
    differ by the history they accumulate, not by the state)."""
    p = stepped.copy()
    p.relax("fire", tol=5e-14)
    p = gs.Packing.from_state(p.state, p.model)
    q, r = _tangent_step(p, 1e-4)
    assert r.converged and r.method == "tangent" and q.max_force() < 5e-14 and r.iterations <= 40
    again, _ = _tangent_step(gs.Packing.from_state(p.state, p.model), 1e-4)
    assert again.state == q.state
    f = p.copy()
    f.shear(1e-4)
    f.relax("fire", tol=5e-14)
    assert abs(q.shear_stress() - f.shear_stress()) <= 1e-6 * abs(f.shear_stress())
    assert np.abs(q.positions - f.positions).max() < 1e-6


def test_tangent_relaxation_falls_back_to_fire(stepped):
    """With a Newton budget of one step, FIRE finishes from there: still an
    equilibrium to the tolerance, with the iterations of both counted."""
    p = stepped.copy()
    p.relax("fire", tol=5e-14)
    q, r = _tangent_step(p, 1e-4, max_iter=1)
    assert r.converged and q.max_force() < 5e-14 and r.iterations > 1


def test_tangent_relaxation_on_one_metis_order_ends_where_minimum_degree_does(stepped):
    """The tangent relaxation factors every LU of a step on the METIS order
    of the state before it (newton.OrderedFactorize); with scipy's
    minimum-degree order instead it reaches the same equilibrium (the same
    contacts, positions within 1e-9, both to the tolerance). A matrix of
    another size gets the default factorization, which solves it too."""
    from granstab.newton import OrderedFactorize, _default_factorize, factor_state
    from granstab.stepping import TangentRelax

    p = stepped.copy()
    p.relax("fire", tol=5e-14)
    p = gs.Packing.from_state(p.state, p.model)
    ordered, r = _tangent_step(p, 1e-4)
    relax = TangentRelax(p, 5e-14)
    relax.factorize = _default_factorize
    relax.start = factor_state(p)
    mmd = p.copy()
    mmd.shear(1e-4)
    r_mmd = relax(mmd)
    assert relax.start is not None and TangentRelax(p, 5e-14).start is not None
    for res in (r, r_mmd):  # Newton's chords did it (FIRE's fallback reports its time step)
        assert res.converged and math.isnan(res.dt) and res.iterations <= 40
    assert ordered.max_force() < 5e-14 and mmd.max_force() < 5e-14
    for a, b in zip(ordered.contacts[:2], mmd.contacts[:2]):  # the same contacts (i, j)
        assert np.array_equal(a, b)
    assert np.abs(ordered.positions - mmd.positions).max() < 1e-9
    order = OrderedFactorize(p)
    a = scipy.sparse.csc_matrix(p.stiffness_matrix()[:30, :30] + 1e3 * scipy.sparse.identity(30))
    b = np.arange(30.0)
    assert np.allclose(a @ order(a).solve(b), b)
