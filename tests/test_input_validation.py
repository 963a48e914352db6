"""Bad input gets a clear InvalidInput (a ValueError and a TypeError) naming
the field and the value; valid random scenes give consistent results."""

import numpy as np
import pytest

import granstab as gs


def scene(n=8, seed=0):
    rng = np.random.default_rng(seed)
    return dict(positions=rng.uniform(0, 6, (n, 2)), radii=np.full(n, 0.5), box_side=6.0)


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
        ("box_side", 1.9, ValueError, "box"),
        ("box_side", -6.0, ValueError, "box"),
        ("box_side", float("nan"), ValueError, "box"),
        ("box_side", "6", TypeError, "box"),
        ("gamma", float("inf"), ValueError, "gamma"),
        ("threads", 0, ValueError, "threads"),
    ],
)
def test_bad_packing_input_names_the_field(field, value, err, match):
    kw = scene()
    kw[field] = value
    with pytest.raises(err, match=match) as info:
        gs.Packing(**kw)
    assert isinstance(info.value, gs.InvalidInput)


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
    with pytest.raises(err, match=match) as info:
        gs.Model(**kw)
    assert isinstance(info.value, gs.InvalidInput)


def test_repr_names_the_essentials():
    r = repr(gs.Packing(**pair_scene()))
    assert r.startswith("Packing(n=3, box_side=8") and "contacts=1" in r


def test_model_defaults():
    m = gs.Model()
    assert m.tangential_stiffness_constant == pytest.approx(2 / 7)
    assert m.frictional
    assert not gs.Model(mu=0.0).frictional
    assert not gs.Model(tangential="none").frictional
    assert gs.Model(kn=3.5).tangential_stiffness_constant == pytest.approx(1.0)


def pair_scene():
    # particles 0 and 1 overlap, 2 is far away
    return dict(positions=[[1.0, 1.0], [1.9, 1.0], [4.0, 4.0]], radii=[0.5, 0.5, 0.5], box_side=8.0)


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
    with pytest.raises(err, match=match) as info:
        gs.Packing(**pair_scene(), contacts=contacts)
    assert isinstance(info.value, gs.InvalidInput)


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


def lattice_scene(rng):
    """A scene that has contacts: m x m disks on a jittered square lattice
    of spacing a, radii 0.5 .. 0.65 a so that neighbours overlap by up to
    30 % (also across every periodic face), in a box at a random strain."""
    m = int(rng.integers(4, 7))
    side = float(rng.choice([1.0, 7.0, 1e3]))
    a = side / m
    ix, iy = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    pos = np.column_stack([ix.ravel(), iy.ravel()]) * a
    pos += rng.uniform(-0.05, 0.05, pos.shape) * a
    rad = rng.uniform(0.5, 0.65, pos.shape[0]) * a
    gamma = float(rng.choice([0.0, 0.3, -7.25, 10.5, 1e3]))
    pos[:, 0] += gamma * pos[:, 1]  # the affine image: the same contacts at any strain
    model = gs.Model(
        normal=str(rng.choice(["hertz", "harmonic"])),
        tangential=str(rng.choice(["smooth", "abrupt", "none"])),
        tangential_stiffness=str(rng.choice(["mindlin", "constant"])),
        mu=float(rng.choice([0.0, 1e-9, 1e-3, 0.5, 10.0, 1e6])),
    )
    return dict(positions=pos, radii=rad, box_side=side, gamma=gamma, model=model)


def check_consistent(p, tag):
    f = p.forces()
    assert np.all(np.isfinite(f)), tag
    scale = np.abs(f[:, :2]).sum()
    assert scale > 0, tag
    # Newton's third law: the contact forces sum to zero
    assert np.all(np.abs(f[:, :2].sum(axis=0)) <= 1e-13 * scale), tag
    k = p.stiffness_matrix().toarray()
    assert np.all(np.isfinite(k)), tag
    kmax = np.abs(k).max()
    for axis in (0, 1):
        t = np.zeros((p.n, 3))
        t[:, axis] = 1.0
        # a rigid translation changes no force, and no displacement changes the total force
        assert np.abs(k @ t.ravel()).max() <= 1e-12 * kmax, (tag, axis)
        assert np.abs(t.ravel() @ k).max() <= 1e-12 * kmax, (tag, axis)
    s = p.stress()
    assert np.all(np.isfinite(s)), tag
    if not p.model.frictional:
        assert abs(s[0, 1] - s[1, 0]) <= 1e-13 * np.abs(s).max(), tag


CORRUPTIONS = [
    ("positions", [np.nan, np.inf, -np.inf]),
    ("radii", [0.0, -1.0, np.nan, np.inf]),
    ("masses", [0.0, -1.0, np.nan]),
    ("angles", [np.nan, np.inf]),
    ("velocities", [np.nan, -np.inf]),
]


def test_fuzzed_scenes_are_consistent_or_refused_by_name():
    """Random scenes with contacts under every contact law: forces, K and
    stress are finite and consistent, and stay so after a shear step and a
    few dynamics steps; a corrupted entry is an InvalidInput naming the field."""
    rng = np.random.default_rng(1)
    built = refused = 0
    for trial in range(120):
        kw = lattice_scene(rng)
        n = kw["positions"].shape[0]
        kw["masses"] = rng.uniform(0.5, 2.0, n)
        kw["angles"] = rng.uniform(-3, 3, n)
        kw["velocities"] = np.zeros((n, 2))
        field = None
        if rng.uniform() < 0.3:
            field, values = CORRUPTIONS[int(rng.integers(len(CORRUPTIONS)))]
            arr = np.array(kw[field], float)
            arr.ravel()[int(rng.integers(arr.size))] = values[int(rng.integers(len(values)))]
            kw[field] = arr
        tag = f"trial {trial}: {kw['model']}, gamma = {kw['gamma']}, corrupted {field}"
        if field is not None:
            with pytest.raises(gs.InvalidInput, match=field):
                gs.Packing(**kw)
            refused += 1
            continue
        p = gs.Packing(**kw)
        assert p.contacts[0].size >= n, tag  # the lattice overlaps: about two contacts per disk at least
        check_consistent(p, tag)
        p.shear(1e-3)
        check_consistent(p, tag + " after a shear step")
        p.run(3)
        check_consistent(p, tag + " after 3 dynamics steps")
        built += 1
    assert built >= 70 and refused >= 20, (built, refused)


@pytest.mark.parametrize("field", ["positions", "radii", "masses", "angles", "velocities", "angular_velocities"])
def test_complex_values_are_refused_not_cast(field):
    kw = pair_scene()
    n = len(kw["radii"])
    shapes = {"positions": (n, 2), "velocities": (n, 2)}
    base = np.asarray(kw[field], float) if field in kw else np.ones(shapes.get(field, (n,)))
    kw[field] = base + 1e-3j
    with pytest.raises(gs.InvalidInput, match=f"{field}: expected real numbers, got dtype complex128"):
        gs.Packing(**kw)
    p = gs.Packing(**pair_scene())
    with pytest.raises(gs.InvalidInput, match="dq"):
        p.displace(np.zeros((n, 3)) + 0j)
    with pytest.raises(gs.InvalidInput, match="dgamma"):
        p.shear(1e-3 + 0j)


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: gs.Protocol(dgamma=0.0), "dgamma"),
        (lambda: gs.Protocol(gamma_max=float("inf")), "gamma_max"),
        (lambda: gs.Protocol(relax="sgd"), "relax"),
        (lambda: gs.Protocol(spectrum="lanczos"), "spectrum"),
        (lambda: gs.Protocol(k=1), "k"),
        (lambda: gs.Protocol(k=2.5), "k"),
        (lambda: gs.Protocol(band=(1.0, 0.0)), "band"),
        (lambda: gs.Protocol(band=(0.0, np.nan)), "band"),
        (lambda: gs.Protocol(targets=(0.0, 1j)), "targets"),
        (lambda: gs.Protocol(bracket_precision=1e-3), "bracket_precision"),
        (lambda: gs.Protocol(bracket_workers=0), "bracket_workers"),
        (lambda: gs.Protocol(stop_after_births=-1), "stop_after_births"),
        (lambda: gs.Protocol(min_overlap=1.0), "min_overlap"),
        (lambda: gs.Scene(n=1), "n"),
        (lambda: gs.Scene(phi=1.2), "phi"),
        (lambda: gs.Scene(seed=-1), "seed"),
        (lambda: gs.Scene(model="paper"), "model"),
        (lambda: gs.Scene(prepare_relax="none"), "prepare_relax"),
        (lambda: gs.Scene(threads=0), "threads"),
        (lambda: gs.random_packing(8, radii=(0.5, -0.7)), "radii"),
        (lambda: gs.random_packing(8, relax="sgd"), "relax"),
        (lambda: gs.Model.scene("hooke"), "scene"),
        (lambda: gs.Model(truncate_history=1), "truncate_history"),
    ],
)
def test_bad_protocol_scene_and_preparation_name_the_field(make, field):
    with pytest.raises(gs.InvalidInput, match=f"^{field}: "):
        make()
