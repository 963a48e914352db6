"""Bad input gets a clear ValueError/TypeError naming the field; nothing crashes."""

import numpy as np
import pytest

import granstab as gs


def scene(n=8, seed=0):
    rng = np.random.default_rng(seed)
    return dict(positions=rng.uniform(0, 6, (n, 2)), radii=np.full(n, 0.5), box=6.0)


@pytest.mark.parametrize(
    "field,value,err,match",
    [
        ("positions", np.full((8, 2), np.nan), ValueError, "positions"),
        ("positions", np.full((8, 2), np.inf), ValueError, "positions"),
        ("positions", "abc", TypeError, "positions"),
        ("positions", np.zeros((8, 3)), ValueError, "positions"),
        ("radii", np.zeros(8), ValueError, "radii"),
        ("radii", -np.ones(8), ValueError, "radii"),
        ("radii", np.full(7, 0.5), ValueError, "radii"),
        ("radii", np.full(8, np.nan), ValueError, "radii"),
        ("masses", np.zeros(8), ValueError, "masses"),
        ("masses", np.ones(9), ValueError, "masses"),
        ("angles", np.ones(3), ValueError, "angles"),
        ("velocities", np.ones((8, 2)) * np.nan, ValueError, "velocities"),
        ("positions", np.zeros((8, 2)), ValueError, "on top of each other"),
        ("box", 1.9, ValueError, "box"),
        ("box", -6.0, ValueError, "box"),
        ("box", float("nan"), ValueError, "box"),
        ("box", "6", TypeError, "box"),
        ("gamma", float("inf"), ValueError, "gamma"),
        ("threads", 0, ValueError, "threads"),
    ],
)
def test_bad_packing_input_names_the_field(field, value, err, match):
    kw = scene()
    kw[field] = value
    with pytest.raises(err, match=match):
        gs.Packing(**kw)


@pytest.mark.parametrize(
    "kw,err,match",
    [
        (dict(mu=-0.1), ValueError, "mu"),
        (dict(mu=float("nan")), ValueError, "mu"),
        (dict(normal="hooke"), ValueError, "normal"),
        (dict(tangential="coulomb"), ValueError, "tangential"),
        (dict(tangential_stiffness="linear"), ValueError, "tangential_stiffness"),
        (dict(kn=0.0), ValueError, "kn"),
        (dict(kt=-1.0), ValueError, "kt"),
        (dict(I0=0.0), ValueError, "I0"),
        (dict(normal=3), TypeError, "normal"),
        (dict(mu="0.5"), TypeError, "mu"),
    ],
)
def test_bad_model_names_the_field(kw, err, match):
    with pytest.raises(err, match=match):
        gs.Model(**kw)


def test_repr_names_the_essentials():
    r = repr(gs.Packing(**pair_scene()))
    assert r.startswith("Packing(n=3, box=8") and "contacts=1" in r


def test_model_defaults():
    m = gs.Model()
    assert m.tangential_stiffness_constant == pytest.approx(2 / 7)
    assert m.frictional
    assert not gs.Model(mu=0.0).frictional
    assert not gs.Model(tangential="none").frictional
    assert gs.Model(kn=3.5).tangential_stiffness_constant == pytest.approx(1.0)


def pair_scene():
    # particles 0 and 1 overlap, 2 is far away
    return dict(positions=[[1.0, 1.0], [1.9, 1.0], [4.0, 4.0]], radii=[0.5, 0.5, 0.5], box=8.0)


@pytest.mark.parametrize(
    "contacts,err,match",
    [
        (([0], [5], [0.1]), ValueError, "outside"),
        (([-1], [1], [0.1]), ValueError, "outside"),
        (([0], [2], [0.1]), ValueError, "do not overlap"),
        (([1], [0], [0.1]), ValueError, "i < j"),
        (([0], [1], [np.nan]), ValueError, "tau"),
        (([0, 1], [1], [0.1]), ValueError, "same length"),
        (([0.5], [1], [0.1]), TypeError, "integer"),
        ("nonsense", TypeError, "contacts"),
    ],
)
def test_bad_contacts(contacts, err, match):
    with pytest.raises(err, match=match):
        gs.Packing(**pair_scene(), contacts=contacts)


def test_listed_contacts_set_history_and_others_start_at_zero():
    p = gs.Packing(**pair_scene(), contacts=([0], [1], [0.001]))
    i, j, tau = p.contacts
    assert list(zip(i, j)) == [(0, 1)] and tau[0] == 0.001
    q = gs.Packing(**pair_scene())
    assert q.contacts[2][0] == 0.0
    assert q.forces()[0, 2] == 0.0 and p.forces()[0, 2] != 0.0


def test_bad_method_arguments():
    p = gs.Packing(**pair_scene())
    with pytest.raises(ValueError, match="dq"):
        p.displace(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="dgamma"):
        p.shear(float("nan"))
    with pytest.raises(ValueError, match="dt"):
        p.run(10, dt=-1.0)
    with pytest.raises(ValueError, match="method"):
        p.relax("conjugate-gradient")
    with pytest.raises(TypeError, match="unknown FIRE"):
        p.relax("fire", alpha=3)
    with pytest.raises(ValueError, match="order"):
        p.stiffness_matrix(order="fortran")
    with pytest.raises(ValueError, match="eta"):
        p.run(1, eta=-1.0)
    with pytest.raises(ValueError, match="tol"):
        p.relax(tol=0.0)


def test_random_garbage_never_crashes():
    """Fuzz the constructor: only ValueError/TypeError may come out."""
    rng = np.random.default_rng(1)
    specials = [0.0, -1.0, np.nan, np.inf, -np.inf, 1e308, 1e-308, 5e-324]
    for _trial in range(300):
        n = int(rng.integers(1, 6))
        pos = rng.uniform(-10, 10, (n, 2))
        rad = rng.uniform(0.1, 1.0, n)
        box = float(rng.choice([0.5, 3.0, 10.0, 1e6]))
        gamma = float(rng.choice([0.0, 0.3, 1e15, -7.25]))
        if rng.uniform() < 0.5:
            pos[rng.integers(n), rng.integers(2)] = rng.choice(specials)
        if rng.uniform() < 0.3:
            rad[rng.integers(n)] = rng.choice(specials)
        mu = float(rng.choice([0.0, 0.5, 1e6]))
        try:
            p = gs.Packing(pos, rad, box=box, gamma=gamma, model=gs.Model(mu=mu))
            p.forces()
            p.shear(1e-3)
            p.stiffness_matrix()
            p.run(3)
        except (ValueError, TypeError, gs.SimulationError):
            pass
