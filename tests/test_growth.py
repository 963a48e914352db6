"""Growth of a kicked complex pair (paper §III, §VI, §VII; docs/physics.md §5, §6).

1. A linear system with a known pair: the two-DOF model of §III.C,
   [[2, 1/2], [-c, 1]] with c > 1/2, whose eigenvalues 3/2 +- i sqrt(2c - 1)/2
   are known in closed form, hidden in 12 DOFs by a similarity transform and
   integrated exactly with expm of the first-order system. fit_growth must
   find Im sqrt(lambda) and Re sqrt(lambda) from M(t), with and without
   damping (the roots of s^2 + eta s + lambda, from numpy.roots).
2. A real frictional packing: a kicked pair grows at Im sqrt(lambda) under
   the code's own Newtonian dynamics; the §VIII abrupt law shows no pair
   where the smooth law has one.
3. follow()'s records against the packing itself, the HDF5 round trip and
   bad input.
"""

import numpy as np
import pytest
import scipy.linalg as sl

import granstab as gs
from granstab.analysis import (
    contact_margins,
    contact_number_distribution,
    contact_pressures,
    damped_growth,
    fit_growth,
    growth_phases,
    particle_pressures,
    pressure_by_z,
    undamped_growth,
)
from granstab.dynamics import (
    Trajectory,
    canonical_eigenvector,
    dominant_pair,
    follow,
    kick,
    kick_direction,
    linear_horizon,
    spectrum_dense,
    spectrum_near,
)

C = 0.52  # > 1/2: a complex pair
LAM = 1.5 + 0.5j * np.sqrt(2 * C - 1)  # closed form of the 2 x 2 block's eigenvalue


# --------------------------------------------------------------- helpers
def synthetic_d(n_particles=4, seed=0):
    """D = S B S^-1: the §III.C block plus stable real modes in 3 n DOFs."""
    rng = np.random.default_rng(seed)
    n3 = 3 * n_particles
    b = np.zeros((n3, n3))
    b[:2, :2] = [[2.0, 0.5], [-C, 1.0]]
    b[2:, 2:] = np.diag(rng.uniform(0.3, 3.0, n3 - 2))
    s = rng.standard_normal((n3, n3)) + 3 * np.eye(n3)
    return s @ b @ np.linalg.inv(s)


def integrate(d, v0, t_end, h=0.1, eta=0.0):
    """Exact solution of q'' = -D q - eta q', q(0) = 0, q'(0) = v0, sampled every h."""
    n3 = d.shape[0]
    a = np.zeros((2 * n3, 2 * n3))
    a[:n3, n3:] = np.eye(n3)
    a[n3:, :n3] = -d
    a[n3:, n3:] = -eta * np.eye(n3)
    step = sl.expm(a * h)
    y = np.concatenate([np.zeros(n3), v0])
    qs = []
    for _ in range(int(round(t_end / h)) + 1):
        qs.append(y[:n3].copy())
        y = step @ y
    return np.arange(len(qs)) * h, np.array(qs)


def msd(q):
    q = q.reshape(q.shape[0], -1, 3)
    return np.mean(q[:, :, 0] ** 2 + q[:, :, 1] ** 2, axis=1)


def max_re_root(lam, eta):
    """The root of s^2 + eta s + lambda = 0 with the larger real part (numpy)."""
    r = np.roots([1.0, eta, lam])
    return r[np.argmax(r.real)]


# -------------------------------------------------- the linear system
def test_known_pair_is_found_and_the_kick_lies_in_its_plane():
    d = synthetic_d()
    lam, u = dominant_pair(d)
    assert lam == pytest.approx(LAM, rel=1e-10)
    assert np.linalg.norm(d @ u - lam * u) < 1e-10
    assert np.linalg.norm(u) == pytest.approx(1.0)
    assert abs(np.sum(u * u).imag) < 1e-12 and np.sum(u * u).real >= 0
    w = kick_direction(d, lam, u)
    # docs/physics.md §6: D [u_r u_i] = [u_r u_i] [[lr, li], [-li, lr]]; the paper's kick is the sum of
    # the columns of [u_r u_i] [[lr, li], [-li, lr]], i.e. D (u_r + u_i), computed here by a matrix product
    ur, ui = u.real, u.imag
    assert np.allclose(
        d @ np.column_stack([ur, ui]),
        np.column_stack([ur, ui]) @ np.array([[lam.real, lam.imag], [-lam.imag, lam.real]]),
        atol=1e-10,
    )
    paper = d @ (ur + ui)
    assert np.allclose(w, paper / np.linalg.norm(paper))
    swapped = kick_direction(d, lam, u, mode="pair-swapped")
    expected = (lam.real - lam.imag) * ur + (lam.real + lam.imag) * ui
    assert np.allclose(swapped, expected / np.linalg.norm(expected))
    assert not np.allclose(swapped, w)
    # the normalization makes the direction independent of the phase eig happens to return
    w2 = kick_direction(d, lam.conjugate(), np.exp(0.7j) * np.conj(u) * 3.0)
    assert np.allclose(w, w2)
    assert np.allclose(canonical_eigenvector(1j * u), u)
    # a real mode: D w = lambda w for the smallest (real) eigenvalue
    lam0 = np.sort(np.linalg.eigvals(d).real)[0]
    w0 = kick_direction(d, mode=0)
    assert np.linalg.norm(d @ w0 - lam0 * w0) < 1e-9
    with pytest.raises(ValueError, match="complex"):
        kick_direction(d, mode=int(np.argmin(np.abs(np.sort_complex(np.linalg.eigvals(d)).real - 1.5))))
    v = np.arange(12.0)
    assert np.allclose(kick_direction(d, mode=v), v / np.linalg.norm(v))


@pytest.mark.parametrize("mode", ["pair", "random"])
def test_growth_and_frequency_of_a_kicked_linear_pair(mode):
    d = synthetic_d()
    lam, u = dominant_pair(d)
    w = kick_direction(d, lam, u) if mode == "pair" else kick_direction(d, mode="random", seed=5)
    t, q = integrate(d, 1e-3 * w, 400.0)
    omega = np.sqrt(LAM)
    fit = fit_growth(t, msd(q))
    assert fit.omega_i == pytest.approx(omega.imag, rel=0.01)
    assert fit.omega_r == pytest.approx(omega.real, rel=0.01)
    assert fit.omega_i_err < 0.01 * omega.imag and fit.points >= 20
    # A(t) of the rotational DOFs grows alike
    a = np.mean(q.reshape(q.shape[0], -1, 3)[:, :, 2] ** 2, axis=1)
    assert fit_growth(t, a).omega_i == pytest.approx(omega.imag, rel=0.01)


def test_linear_observable_grows_at_omega_i_not_twice():
    """P - P(0) is linear in the displacement to leading order: |g . q| has
    the envelope e^{omega_i t} (power 1), M has e^{2 omega_i t}."""
    d = synthetic_d()
    t, q = integrate(d, 1e-3 * kick_direction(d), 400.0)
    g = np.random.default_rng(2).standard_normal(d.shape[0])
    y = np.abs(q @ g)
    omega = np.sqrt(LAM)
    assert fit_growth(t, y, power=1).omega_i == pytest.approx(omega.imag, rel=0.01)
    assert fit_growth(t, y, power=2).omega_i == pytest.approx(omega.imag / 2, rel=0.01)


@pytest.mark.parametrize("eta", [0.02, 0.1])
def test_damped_growth_matches_the_roots_of_the_damped_characteristic_equation(eta):
    """eta = 0.02 < 2 omega_i: slower growth; eta = 0.1 > 2 omega_i ~ 0.082: damping kills it."""
    d = synthetic_d()
    s = max_re_root(LAM, eta)
    assert (s.real > 0) == (eta < 2 * np.sqrt(LAM).imag)
    t, q = integrate(d, 1e-3 * kick_direction(d), 400.0, eta=eta)
    fit = fit_growth(t, msd(q))
    assert fit.omega_i == pytest.approx(s.real, rel=0.01)
    assert fit.omega_r == pytest.approx(abs(s.imag), rel=0.01)
    re, im = damped_growth(LAM, eta)
    assert re == pytest.approx(s.real, rel=1e-12) and im == pytest.approx(abs(s.imag), rel=1e-12)


def test_damped_growth_limits():
    omega = np.sqrt(LAM)
    assert damped_growth(LAM, 0.0) == pytest.approx((omega.imag, omega.real), rel=1e-12)
    assert undamped_growth(LAM) == pytest.approx(omega.imag, rel=1e-12)
    assert undamped_growth(np.conj(LAM)) == pytest.approx(omega.imag, rel=1e-12)
    assert damped_growth(LAM, 1e-4)[0] == pytest.approx(omega.imag - 0.5e-4, rel=1e-4)
    # Re s = 0 exactly at eta_c = li / sqrt(lr) (s = i w with w^2 = lr)
    eta_c = LAM.imag / np.sqrt(LAM.real)
    assert abs(damped_growth(LAM, eta_c)[0]) < 1e-12
    re, im = damped_growth(np.array([LAM, 2.0 + 0j]), 0.1)
    assert re[1] == pytest.approx(-0.05) and im[1] == pytest.approx(np.sqrt(2.0 - 0.0025))
    with pytest.raises(ValueError, match="eta"):
        damped_growth(LAM, -1.0)


def test_fit_window_override_and_monotone_fallback():
    d = synthetic_d()
    t, q = integrate(d, 1e-3 * kick_direction(d), 400.0)
    m = msd(q)
    fit = fit_growth(t, m, window=(200.0, 380.0))
    assert fit.window[0] >= 200.0 and fit.window[1] <= 380.0
    assert fit.omega_i == pytest.approx(np.sqrt(LAM).imag, rel=0.01)
    # no oscillation: log y itself is fitted and omega_r is unknown
    tt = np.linspace(0, 50, 500)
    mono = fit_growth(tt, np.exp(0.3 * tt))
    assert mono.method == "monotone" and mono.omega_i == pytest.approx(0.15) and np.isnan(mono.omega_r)
    with pytest.raises(ValueError, match="window"):
        fit_growth(t, m, window=(10.0, 5.0))


def test_growth_phases_of_a_synthetic_history():
    """Growth at 2 w to t1, a plateau, a rise by 1e4 around t2."""
    w, wr, t1, t2 = 0.005, 0.4, 1000.0, 6000.0
    t = np.arange(0.0, 9000.0, 0.5)
    level = np.where(t < t1, 1e-11 * np.exp(2 * w * t), 1e-11 * np.exp(2 * w * t1))
    rise = 1e4 ** (1 / (1 + np.exp(-(t - t2) / 100.0)))
    m = level * rise * (0.1 + np.sin(wr * t) ** 2)
    ph = growth_phases(t, m)
    assert ph.growth.omega_i == pytest.approx(w, rel=0.01)
    assert abs(ph.t_end - t1) < 100
    assert t1 - 50 <= ph.t_plateau < t1 + 1000
    assert ph.M_plateau == pytest.approx(1e-11 * np.exp(2 * w * t1) * 0.6, rel=0.5)
    assert t2 - 800 < ph.t_second < t2 and ph.t_second < ph.t_rise < t2 + 800
    no_rise = growth_phases(t, level * (0.1 + np.sin(wr * t) ** 2))
    assert np.isnan(no_rise.t_second) and np.isnan(no_rise.t_rise) and np.isfinite(no_rise.t_plateau)


# ------------------------------------------------------- a real packing
def first_pair(n, model, seeds=range(6), dgamma=1e-3, steps=40, min_growth=0.0):
    """A packing (AQS from a fresh jammed state) whose D has a complex pair."""
    for seed in seeds:
        p = gs.random_packing(n, phi=0.88, seed=seed, model=model)
        for _ in range(steps):
            p.shear(dgamma)
            p.relax("fire", tol=1e-13)
            lam = np.linalg.eigvals(p.dynamical_matrix().toarray())
            if np.any(undamped_growth(lam[lam.imag > 1e-9 * np.abs(lam).max()]) > min_growth):
                return p
    pytest.fail(f"no complex pair for N = {n}, {model}")


@pytest.fixture(scope="module")
def unstable32():
    return first_pair(32, gs.Model(mu=0.5), min_growth=1e-3)


def test_kicked_packing_grows_at_im_sqrt_lambda(unstable32):
    p = unstable32.copy()
    d = p.dynamical_matrix().toarray()
    lam_all, vecs = np.linalg.eig(d)
    k = np.argmax(np.abs(np.sqrt(lam_all.astype(complex)).imag))
    lam, u = lam_all[k], vecs[:, k]
    omega = np.sqrt(complex(lam) if lam.imag > 0 else complex(lam).conjugate())
    v = kick(p, kick_direction(p, lam, u), 1e-6)
    assert np.abs(v).max() == pytest.approx(1e-6)
    # long enough for ~8 e-folds of M after the transient, not far into the nonlinear regime
    tr = follow(p, 6.0 / omega.imag, record_every=0.5)
    assert tr.msd[0] == 0.0 and tr.msd.max() > 1e3 * tr.msd[tr.t < 50].max()
    fit = fit_growth(tr.t, tr.msd)
    print(
        f"N = {p.n}, mu = 0.5, omega = {omega:.6g}: M fit omega_i = {fit.omega_i:.6g} +- {fit.omega_i_err:.1g} "
        f"({fit.omega_i / omega.imag - 1:+.2%}), omega_r = {fit.omega_r:.6g} ({fit.omega_r / omega.real - 1:+.2%}), "
        f"window {fit.window[0]:.0f}..{fit.window[1]:.0f}"
    )
    assert fit.omega_i == pytest.approx(omega.imag, rel=0.02)
    assert fit.omega_r == pytest.approx(omega.real, rel=0.01)
    assert fit_growth(tr.t, tr.asd).omega_i == pytest.approx(omega.imag, rel=0.03)
    dp = np.abs(tr.pressure - tr.pressure[0])
    assert fit_growth(tr.t, dp, power=1).omega_i == pytest.approx(omega.imag, rel=0.03)


def test_linear_horizon_bounds_the_contacts_motion(unstable32):
    """The overlaps and tangential displacements of a kicked pair change by
    at most R(0) e^{omega_i t} sqrt(X_r^2 + X_i^2) while the motion is linear."""
    p = unstable32.copy()
    lam, u = dominant_pair(p)
    h = linear_horizon(p, lam, u, 1e-6)
    c0 = p.contact_table()
    assert h.sliding == np.count_nonzero(c0["sliding"]) and 0 < h.t < np.inf and h.M > 0
    assert h.kind in ("overlap", "slip") and np.nanargmax(h.ratios) == h.contact
    kick(p, kick_direction(p, lam, u), 1e-6)
    worst = []

    def frame(pk, t):
        c = pk.contact_table()
        if c["i"].size == c0["i"].size and np.array_equal(c["i"], c0["i"]) and np.array_equal(c["j"], c0["j"]):
            margin = c0["tstar"] - np.abs(c0["tau"])
            ratio = np.fmax(
                np.abs(c["delta"] - c0["delta"]) / c0["delta"],
                np.where(c0["sliding"], np.nan, np.abs(c["tau"] - c0["tau"]) / margin),
            )
            worst.append((t, np.nanmax(ratio)))

    follow(p, min(h.t, 4.0 / h.rate), record_every=1.0, on_frame=frame)
    t, measured = np.array(worst).T
    bound = np.nanmax(h.ratios) * h.scale * np.exp(h.rate * t)
    assert np.all(measured <= 1.05 * bound + 1e-12)
    print(f"linear horizon t = {h.t:.0f} ({h.kind}), measured / bound at most {np.max(measured / bound):.2f}")
    assert np.max(measured / bound) > 0.2, "the bound should not be vacuous"


def all_eigenvalues(p):
    """Every eigenvalue of D: granstab.spectrum's dense solver when there is
    one (the reduced problem, rattlers' exact zeros added back), else numpy."""
    try:
        from granstab.spectrum import dense_spectrum
    except ImportError:
        return np.linalg.eigvals(p.dynamical_matrix().toarray())
    return dense_spectrum(p, max_force=0.0).eigenvalues


def test_abrupt_law_has_no_pair_where_the_smooth_law_has_one():
    """Paper §VIII: harmonic normal force, constant k_t. With the smooth law
    D has complex pairs; with the abrupt (Cundall-Strack) law on the same
    positions and histories it has none (to 1e-9 max|lambda|)."""
    smooth = gs.Model(normal="harmonic", tangential_stiffness="constant", mu=0.5)
    abrupt = gs.Model(normal="harmonic", tangential_stiffness="constant", mu=0.5, tangential="abrupt")
    for seed in range(3):
        p = first_pair(32, smooth, seeds=[seed])
        lam = all_eigenvalues(p)
        assert lam.size == 3 * p.n and np.any(np.abs(lam.imag) > 1e-9 * np.abs(lam).max())
        q = gs.Packing(p.positions, p.radii, p.box_side, p.gamma, model=abrupt, angles=p.angles, contacts=p.contacts)
        assert np.array_equal(q.contacts[2], p.contacts[2])
        lam_a = all_eigenvalues(q)
        assert np.all(np.abs(lam_a.imag) <= 1e-9 * np.abs(lam_a).max()), f"seed {seed}: abrupt law has a pair"


def test_abrupt_hertz_mindlin_can_still_have_pairs():
    """The abrupt cap alone does not make Hertz-Mindlin Hamiltonian: the
    delta^1/2 in F_t couples normal and tangential (paper §II), and D can
    still have complex pairs; so the pair-free comparison needs §VIII's law."""
    abrupt = gs.Model(mu=10.0, tangential="abrupt")
    found = False
    for seed in range(4):
        p = first_pair(32, gs.Model(mu=10.0), seeds=[seed])
        q = gs.Packing(p.positions, p.radii, p.box_side, p.gamma, model=abrupt, angles=p.angles, contacts=p.contacts)
        lam = all_eigenvalues(q)
        found = np.any(np.abs(lam.imag) > 1e-6 * np.abs(lam).max())
        if found:
            break
    assert found


# ------------------------------------------------------ follow's records
@pytest.fixture(scope="module")
def shaken(unstable32):
    """A strong random kick: contacts are made and broken within 300 time units."""
    p = unstable32.copy()
    kick(p, kick_direction(p, mode="random", seed=3), 3e-3)
    seen = []

    def frame(pk, t):
        i, j, _ = pk.contacts
        seen.append(
            dict(
                t=t,
                pairs=set(zip(i.tolist(), j.tolist())),
                pressure=pk.pressure(),
                sliding=pk.sliding_contacts(),
                z=pk.contact_numbers().mean(),
                x=pk.positions.copy(),
                a=pk.angles.copy(),
                ke=pk.kinetic_energy(),
            )
        )

    x0, a0 = p.positions.copy(), p.angles.copy()
    tr = follow(
        p,
        300.0,
        record_every=2.0,
        on_frame=frame,
        spectrum=lambda pk: np.linalg.eigvals(pk.dynamical_matrix().toarray()).imag,
        spectrum_every=10,
    )
    return tr, seen, x0, a0


def test_follow_records_match_the_packing(shaken):
    tr, seen, x0, a0 = shaken
    assert len(tr) == len(seen)
    assert tr.msd[0] == 0.0 and tr.asd[0] == 0.0 and tr.births[0] == 0 and tr.breaks[0] == 0
    assert np.allclose(tr.t, [s["t"] for s in seen])
    steps = np.round(tr.t / tr.meta["dt"]).astype(int)
    assert np.all(np.diff(steps)[:-1] == tr.meta["record_steps"]) and 0 < np.diff(steps)[-1] <= tr.meta["record_steps"]
    assert steps[-1] == tr.meta["steps"] == round(300.0 / tr.meta["dt"])
    for k, s in enumerate(seen):
        assert tr.msd[k] == pytest.approx(np.mean(np.sum((s["x"] - x0) ** 2, axis=1)), rel=1e-12, abs=1e-300)
        assert tr.asd[k] == pytest.approx(np.mean((s["a"] - a0) ** 2), rel=1e-12, abs=1e-300)
        assert tr.pressure[k] == pytest.approx(s["pressure"], rel=1e-12)
        assert tr.sliding[k] == s["sliding"] and tr.contacts[k] == len(s["pairs"])
        assert tr.z_mean[k] == pytest.approx(s["z"]) and tr.kinetic[k] == pytest.approx(s["ke"])
    births = [0] + [len(b["pairs"] - a["pairs"]) for a, b in zip(seen, seen[1:])]
    breaks = [0] + [len(a["pairs"] - b["pairs"]) for a, b in zip(seen, seen[1:])]
    assert list(tr.births) == births and list(tr.breaks) == breaks
    assert sum(births) > 0 and sum(breaks) > 0, "the kick was meant to change contacts"
    assert np.all(np.diff(tr.contacts) == tr.births[1:] - tr.breaks[1:])
    assert np.allclose(tr.spectrum_t, tr.t[::10]) and len(tr.spectrum) == len(tr.spectrum_t)


def test_trajectory_hdf5_round_trip(shaken, tmp_path):
    tr = shaken[0]
    path = tmp_path / "traj.h5"
    tr.save(path)
    back = Trajectory.load(path)
    for name in (
        "t",
        "msd",
        "asd",
        "pressure",
        "shear_stress",
        "z_mean",
        "contacts",
        "sliding",
        "births",
        "breaks",
        "kinetic",
        "spectrum_t",
        "positions0",
        "angles0",
    ):
        assert np.array_equal(getattr(back, name), getattr(tr, name)), name
    assert len(back.spectrum) == len(tr.spectrum)
    assert all(np.array_equal(a, b) for a, b in zip(back.spectrum, tr.spectrum))
    assert back.meta == tr.meta


def test_follow_full_records_every_third(unstable32):
    p = unstable32.copy()
    kick(p, kick_direction(p, mode="random", seed=4), 3e-3)
    counts, pressures = [], []
    tr = follow(
        p,
        60.0,
        record_every=1.0,
        full_every=3,
        on_frame=lambda pk, t: (counts.append(len(pk.contacts[0])), pressures.append(pk.pressure())),
    )
    full = np.arange(len(tr)) % 3 == 0
    assert np.all(np.isfinite(tr.msd)) and np.all(np.isfinite(tr.kinetic))
    assert np.array_equal(tr.contacts[full], np.array(counts)[full]) and np.all(tr.contacts[~full] == -1)
    assert np.allclose(tr.pressure[full], np.array(pressures)[full], rtol=1e-12)
    assert np.all(np.isnan(tr.pressure[~full])) and np.all(tr.births[~full] == -1)
    assert np.all(np.diff(tr.contacts[full]) == tr.births[full][1:] - tr.breaks[full][1:])


def test_follow_stop_and_damping(unstable32):
    p = unstable32.copy()
    kick(p, kick_direction(p, mode="random", seed=1), 1e-6, norm="l2")
    assert np.linalg.norm(p.generalized_velocities()) == pytest.approx(1e-6)
    tr = follow(p, 1000.0, eta=0.05, record_every=1.0, stop=lambda pk, row: row["t"] >= 100.0)
    assert tr.meta["stopped"] and tr.t[-1] == pytest.approx(100.0, abs=2.0) and tr.meta["eta"] == 0.05
    assert tr.kinetic[-1] < 1e-2 * tr.kinetic[0], "damping at 0.05 for 100 time units"


def test_spectrum_callables_find_the_pair(unstable32):
    p = unstable32
    lam_all = np.linalg.eigvals(p.dynamical_matrix().toarray())
    lam = lam_all[np.argmax(np.abs(np.sqrt(lam_all.astype(complex)).imag))]
    dense = spectrum_dense(p)
    assert dense.size == 3 * p.n and np.all(np.diff(dense.real) >= 0)
    assert np.min(np.abs(dense - lam)) < 1e-12
    near = spectrum_near(lam.real, k=6)(p)
    assert near.size == 6
    assert np.min(np.abs(near - lam)) < 1e-9 and np.min(np.abs(near - np.conj(lam))) < 1e-9
    # the six nearest to the shift, as the dense spectrum has them
    closest = lam_all[np.argsort(np.abs(lam_all - lam.real))[:6]]
    assert np.allclose(np.sort_complex(near), np.sort_complex(closest), atol=1e-9)


def test_bad_input_is_named(unstable32):
    p = unstable32.copy()
    w = kick_direction(p, mode="random", seed=0)
    with pytest.raises(ValueError, match="time"):
        follow(p, -1.0)
    with pytest.raises(ValueError, match="record_every"):
        follow(p, 10.0, record_every=0.0)
    with pytest.raises(ValueError, match="eta"):
        follow(p, 10.0, eta=-0.1)
    with pytest.raises(ValueError, match="amplitude"):
        kick(p, w, float("nan"))
    with pytest.raises(ValueError, match="direction"):
        kick(p, w[:-1], 1e-6)
    with pytest.raises(ValueError, match="direction"):
        kick(p, np.full_like(w, np.nan), 1e-6)
    with pytest.raises(ValueError, match="norm"):
        kick(p, w, 1e-6, norm="l1")
    with pytest.raises(ValueError, match="u"):
        kick_direction(p, 1.0 + 0.1j, np.ones(5))
    with pytest.raises(ValueError, match="complex pair"):
        dominant_pair(np.diag([1.0, 2.0, 3.0]))


# ------------------------------------------------------ contact statistics
def test_contact_pressures_sum_to_the_pressure(sheared64):
    p = sheared64
    pij = contact_pressures(p)
    assert np.all(pij > 0), "repulsive contacts"
    # each contact counts twice in P = (1 / 4L^2) sum_i sum_j r_ij . F_ij
    assert pij.sum() == pytest.approx(2 * p.box_side**2 * p.pressure(), rel=1e-12)
    assert np.allclose(particle_pressures(p), p.particle_pressure(), rtol=1e-12, atol=1e-18)
    z, frac = contact_number_distribution(p)
    assert frac.sum() == pytest.approx(1.0) and np.sum(z * frac) == pytest.approx(2 * len(p.contacts[0]) / p.n)
    zs, mean_p, counts = pressure_by_z(p)
    assert counts.sum() == p.n
    assert np.sum(mean_p * counts) == pytest.approx(p.pressure(), rel=1e-12)


def test_contact_margins(sheared64):
    p = sheared64.copy()
    c = p.contact_table()
    m = contact_margins(p)
    assert m["min_overlap"] == c["delta"].min() > 0
    below = ~c["sliding"].astype(bool)
    assert m["min_slip"] == pytest.approx(np.min(c["tstar"][below] - np.abs(c["tau"][below])))
    assert 0 <= m["max_s"] < 1 and m["sliding"] == p.sliding_contacts()
    # moving the contact with the smallest slip margin by just over that margin
    # (tangentially) brings it to the threshold
    k = m["min_slip_contact"]
    i, j = c["i"][k], c["j"][k]
    dq = np.zeros((p.n, 3))
    dq[i, 2] = -1.01 * m["min_slip"] * np.sign(c["tau"][k]) / 2
    dq[j, 2] = -1.01 * m["min_slip"] * np.sign(c["tau"][k]) / 2
    p.displace(dq)
    assert p.contact_table()["sliding"][k]


def test_ready_made_scenes_of_section_viii():
    """The §VIII scenes: the harmonic model with the smooth law has complex
    pairs after some shear; the same packing under the abrupt law has none."""
    smooth = gs.Model.scene("harmonic", mu=10.0)
    abrupt = gs.Model.scene("harmonic-abrupt", mu=10.0)
    assert (smooth.normal, smooth.tangential, smooth.tangential_stiffness) == ("harmonic", "smooth", "constant")
    assert abrupt.tangential == "abrupt" and gs.Model.scene("paper") == gs.Model(mu=10.0)
    with pytest.raises(ValueError, match="scene"):
        gs.Model.scene("nope")
    from granstab import spectrum as S

    p = gs.random_packing(32, phi=0.86, seed=2, model=smooth)
    found = False
    for _ in range(40):
        p.shear(2e-4)
        p.relax("fire", tol=1e-13)
        if S.dense_spectrum(p).pairs.size:
            found = True
            break
    assert found, "the harmonic smooth scene should develop a complex pair"
    q = p.with_model(abrupt, keep_history=True)
    assert S.dense_spectrum(q).pairs.size == 0
