"""The starts of a preparation (granstab.prepare): the compressed start is a
dilute random state freed of its overlaps and scaled to phi, and ends, like
the uniform start, in a true minimum of the frictionless energy, the same
bits for any thread count; the result of every preparation is checked."""

import numpy as np
import pytest

import granstab as gs
from granstab import prepare
from granstab.errors import InvalidInput
from granstab.jamming import MIN_CONTACTS, backbone, check_minimum, reduced_hessian


def test_the_compressed_start_is_the_relaxed_dilute_state_scaled_to_phi():
    n, phi = 400, 0.86
    p = prepare.initial_packing(n, phi, 7, (0.5, 0.7), gs.Model(), start="compressed")
    assert p.box_side == pytest.approx(prepare.box_side(p.radii, phi), rel=1e-14)
    # scaled back to the dilute box, no overlap exceeds the fraction asked
    scale = prepare.box_side(p.radii, prepare.DILUTE_PHI) / p.box_side
    dilute = gs.Packing(p.wrapped_positions() * scale, p.radii, box_side=p.box_side * scale, model=p.model)
    assert dilute.contact_table().delta.max() <= prepare.DILUTE_OVERLAP * 0.5
    # while the uniform start at the dilute fraction has overlaps of the order of the radii
    raw = prepare.initial_packing(n, prepare.DILUTE_PHI, 7, (0.5, 0.7), gs.Model())
    assert raw.contact_table().delta.max() > 20 * prepare.DILUTE_OVERLAP * 0.5
    # at phi, the compression made overlaps everywhere: the relaxation has a jammed state to find
    assert p.contact_numbers().mean() > 3


def test_below_the_dilute_fraction_both_starts_are_the_same():
    a = prepare.initial_packing(100, 0.5, 3, (0.5, 0.7), gs.Model(), start="compressed")
    b = prepare.initial_packing(100, 0.5, 3, (0.5, 0.7), gs.Model(), start="uniform")
    np.testing.assert_array_equal(a.wrapped_positions(), b.wrapped_positions())


def test_a_compressed_packing_is_a_true_minimum():
    tol = 5e-14
    p = gs.random_packing(256, phi=0.86, seed=0, model=gs.Model(mu=0.0), start="compressed", tol=tol)
    assert p.max_force() < tol
    assert check_minimum(p, tol) == ""
    alive = backbone(p)
    i, j, _ = p.contacts
    kept = alive[i] & alive[j]
    z = np.bincount(i[kept], minlength=p.n) + np.bincount(j[kept], minlength=p.n)
    assert z[alive].min() >= MIN_CONTACTS and alive.sum() > 0.8 * p.n
    assert np.abs(p.forces()[~alive]).max(initial=0.0) < tol  # the rattlers carry no force
    h, _ = reduced_hessian(p, alive)
    eig = np.linalg.eigvalsh(h.toarray())  # the dense spectrum: an independent check of the Cholesky's verdict
    assert eig.min() > 1e-10 * eig.max()


def test_check_minimum_names_what_fails():
    unrelaxed = prepare.initial_packing(64, 0.86, 1, (0.5, 0.7), gs.Model())
    assert check_minimum(unrelaxed, 5e-14).startswith("max|f|")
    loose = gs.random_packing(64, phi=0.5, seed=1, model=gs.Model(mu=0.0))  # far below jamming
    assert check_minimum(loose, 5e-14) == "no backbone: the packing is not jammed"


def test_the_preparation_reports_its_check():
    p = prepare.initial_packing(128, 0.86, 2, (0.5, 0.7), gs.Model(), start="compressed")
    assert prepare.jam(p).minimum == ""
    q = prepare.initial_packing(64, 0.5, 2, (0.5, 0.7), gs.Model())
    assert prepare.jam(q).minimum.startswith("no backbone")


def test_the_compressed_start_is_the_same_for_any_thread_count():
    # 8000 disks: above the candidate pairs from which the core's force pass
    # runs on the pool (the relaxation at phi is tested so in test_jamming)
    one = prepare.initial_packing(8000, 0.86, 3, (0.5, 0.7), gs.Model(), threads=1, start="compressed")
    two = prepare.initial_packing(8000, 0.86, 3, (0.5, 0.7), gs.Model(), threads=2, start="compressed")
    np.testing.assert_array_equal(one.wrapped_positions(), two.wrapped_positions())
    np.testing.assert_array_equal(one.forces(), two.forces())


def test_start_is_validated():
    with pytest.raises(InvalidInput, match="start"):
        gs.random_packing(16, start="grid")
    with pytest.raises(InvalidInput, match="start"):
        prepare.initial_packing(16, 0.86, 0, (0.5, 0.7), gs.Model(), start="lattice")


def test_auto_is_relax_for_small_packings_and_late_newton_for_large_ones():
    n = prepare.NEWTON_MIN_N
    assert [prepare.finish_method(k) for k in (n - 1, n)] == ["relax", "late-newton"]
    assert prepare.finish_method(n, relax="damped") == "relax"
    assert prepare.finish_method(n - 1, finish="newton") == "newton"
    with pytest.raises(InvalidInput, match="finish"):
        prepare.finish_method(16, finish="cholesky")
    with pytest.raises(InvalidInput, match="late-newton"):
        prepare.jam(prepare.initial_packing(64, 0.86, 0, (0.5, 0.7), gs.Model()), relax="damped", finish="late-newton")


def test_the_late_newton_finisher_ends_in_fires_minimum():
    """From max|f| = LATE_SWITCH_TOL the state is in the basin of FIRE's own
    minimum: Newton ends there (the same energy to rounding), a true minimum."""
    fire = prepare.initial_packing(400, 0.86, 1, (0.5, 0.7), gs.Model(), start="compressed")
    late = fire.copy()
    assert prepare.jam(fire, finish="relax").newton == ()
    report = prepare.jam(late, finish="late-newton")
    assert report.minimum == "" and report.newton_steps > 0 and report.max_force < prepare.PAPER_TOL
    assert late.potential_energy() == pytest.approx(fire.potential_energy(), rel=1e-12)
    assert np.abs(late.positions - fire.positions).max() < 1e-6
