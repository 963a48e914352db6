"""Inputs the core refuses (quickly, naming the field and the value), and the
facts it exports to Python: the laws' names and the FIRE defaults."""

import numpy as np
import pytest

import granstab as gs
from granstab import _core
from granstab.model import NORMAL_LAWS, TANGENTIAL_LAWS, TANGENTIAL_STIFFNESS


def pair_packing(model=None, **kw):
    """Two overlapping disks in a box of side 6."""
    return gs.Packing([[0.0, 0.0], [1.1, 0.2]], [0.5, 0.7], 6.0, model=model, **kw)


def test_law_names_come_from_the_core():
    names = _core.law_names()
    assert tuple(names["normal"]) == NORMAL_LAWS and "hertz" in NORMAL_LAWS
    assert tuple(names["tangential"]) == TANGENTIAL_LAWS and "none" in TANGENTIAL_LAWS
    assert tuple(names["tangential_stiffness"]) == TANGENTIAL_STIFFNESS
    for normal in NORMAL_LAWS:
        for friction in TANGENTIAL_LAWS:
            for stiffness in TANGENTIAL_STIFFNESS:
                m = gs.Model(normal=normal, tangential=friction, tangential_stiffness=stiffness)
                assert pair_packing(m).max_force() > 0


def test_stiffness_is_ignored_without_friction():
    a = pair_packing(gs.Model(tangential="none", tangential_stiffness="mindlin"))
    b = pair_packing(gs.Model(tangential="none", tangential_stiffness="constant"))
    assert np.array_equal(a.forces(), b.forces())
    assert not a.model.frictional and np.all(a.forces()[:, 2] == 0)


def test_model_frictional_is_the_kernel_the_core_builds():
    """Model.frictional (the core's rule) names the kernel the builder picks:
    with history and torques, or without."""
    for tangential in TANGENTIAL_LAWS:
        for mu in (0.0, 0.5):
            m = gs.Model(tangential=tangential, mu=mu)
            assert m.frictional == (tangential != "none" and mu > 0) == pair_packing(m)._core.frictional
    with pytest.raises(gs.InvalidInput, match='tangential: unknown law "cundal"'):
        _core.frictional("cundal", 0.5)


def test_fire_defaults_are_the_ones_relax_uses():
    d = _core.fire_defaults()
    assert d["n_delay"] == 20 and d["alpha0"] == 0.25 and d["abc"] is False
    p, q = pair_packing(), pair_packing()
    r1 = p.relax("fire", tol=1e-10)
    r2 = q.relax("fire", tol=1e-10, **d)
    assert r1.iterations == r2.iterations and np.array_equal(p.positions, q.positions)
    with pytest.raises(gs.InvalidInput, match="f_nope"):
        p._core.relax_fire(1e-10, 10, None, f_nope=1.0)


def test_unknown_law_names_the_slot_and_the_choices():
    core = pair_packing()._core
    with pytest.raises(gs.InvalidInput, match='tangential: unknown law "cundal"'):
        type(core)(
            model=dict(
                normal="hertz",
                tangential="cundal",
                tangential_stiffness="mindlin",
                mu=0.5,
                kn=1.0,
                kt=0.3,
                truncate_history=True,
            ),
            positions=np.zeros((1, 2)),
            angles=np.zeros(1),
            velocities=np.zeros((1, 2)),
            angular_velocities=np.zeros(1),
            radii=np.ones(1),
            masses=np.ones(1),
            inertia_factor=0.5,
            box_side=10.0,
            gamma=0.0,
            contacts=(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)),
        )


def test_too_many_threads_are_refused_quickly(refused_quickly):
    refused_quickly(lambda: pair_packing(threads=100000), "threads", "100000")


def test_duplicate_contacts_are_refused(refused_quickly):
    i, j, tau = np.array([0, 0]), np.array([1, 1]), np.array([0.001, 0.002])
    refused_quickly(lambda: pair_packing(contacts=(i, j, tau)), "contacts", "(0, 1)", "twice")


def test_history_given_to_a_frictionless_model_is_refused(refused_quickly):
    m = gs.Model(tangential="none")
    contacts = (np.array([0]), np.array([1]), np.array([0.001]))
    refused_quickly(lambda: pair_packing(m, contacts=contacts), "contacts", "frictionless", "0.001")
    # a zero history (what a frictionless packing reports) round-trips
    p = pair_packing(m)
    assert pair_packing(m, contacts=p.contacts).max_force() == p.max_force()


def test_positions_far_outside_the_box_are_refused_by_name(refused_quickly):
    refused_quickly(lambda: gs.Packing([[0.0, 0.0], [1e300, 0.2]], [0.5, 0.7], 6.0), "positions", "particle 1", "1e300")
