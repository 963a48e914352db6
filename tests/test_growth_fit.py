"""fit_growth knows when it fails (docs/physics.md §6): error bars that
cover the truth on noisy synthetic signals, a verdict on data without an
exponential, named refusals of malformed input, and, on kicked pairs of
real scenes with omega_r / omega_i from 2 to over 1000 and both kick
directions, omega_i within 0.1 % of Im sqrt(lambda) from M(t) and A(t)."""

import numpy as np
import pytest

import granstab as gs
from granstab.dynamics import dominant_pair, follow, kick, kick_direction
from granstab.errors import InvalidInput
from granstab.growth import fit_growth
from test_growth import LAM, integrate, msd, synthetic_d

OMEGA = np.sqrt(LAM)


@pytest.fixture(scope="module")
def clean_m():
    d = synthetic_d()
    lam, u = dominant_pair(d)
    t, q = integrate(d, 1e-3 * kick_direction(d, lam, u), 400.0, h=0.5)
    return t, msd(q)


def test_noiseless_linear_pair_is_fitted_to_rounding(clean_m):
    t, m = clean_m
    f = fit_growth(t, m)
    assert f.supported and f.method == "linear-theory" and f.window == (0.0, 400.0)
    assert f.omega_i == pytest.approx(OMEGA.imag, rel=1e-9)
    assert f.omega_r == pytest.approx(OMEGA.real, rel=1e-9)
    assert f.misfit < 1e-8 and f.explained == 1.0
    assert f.envelope_check is not None and f.envelope_check.omega_i == pytest.approx(OMEGA.imag, rel=1e-2)


@pytest.mark.parametrize("noise", [1e-3, 1e-2, 1e-1])
def test_error_bars_cover_the_truth_under_multiplicative_noise(clean_m, noise):
    """Eight noisy copies: |omega_i - truth| <= 2 sigma in at least 6 (at
    the nominal 95 %, fewer has probability 0.6 %), and the stated sigma is
    the scatter actually found (their ratio within 0.4..2.5)."""
    t, m = clean_m
    rng = np.random.default_rng(7)
    hits, sigmas, errors = 0, [], []
    for _ in range(8):
        f = fit_growth(t, m * (1 + noise * rng.standard_normal(m.size)))
        assert f.supported, f.reason
        hits += abs(f.omega_i - OMEGA.imag) <= 2 * f.omega_i_err
        sigmas.append(f.omega_i_err)
        errors.append(f.omega_i - OMEGA.imag)
    scatter = np.sqrt(np.mean(np.square(errors)))
    print(f"noise {noise:.0e}: {hits}/8 within 2 sigma, rms error / median sigma {scatter / np.median(sigmas):.2f}")
    assert hits >= 6
    assert 0.4 < scatter / np.median(sigmas) < 2.5


@pytest.mark.parametrize(
    "make",
    [
        lambda rng, t: np.abs(rng.standard_normal(t.size)),
        lambda rng, t: np.exp(rng.standard_normal(t.size)),
        lambda rng, t: 1.0 + 0.01 * rng.standard_normal(t.size),
        lambda rng, t: (1.0 + 0.01 * rng.standard_normal(t.size)) * np.sin(0.3 * t) ** 2,
    ],
    ids=["half-normal", "log-normal", "flat", "oscillation"],
)
def test_data_without_an_exponential_are_flagged(clean_m, make):
    t = clean_m[0]
    f = fit_growth(t, make(np.random.default_rng(3), t))
    assert not f.supported and f.reason


def test_malformed_input_is_refused_by_name(clean_m):
    t, m = clean_m
    with pytest.raises(InvalidInput, match="increasing"):
        fit_growth(t[::-1], m)
    with pytest.raises(InvalidInput, match="increasing"):
        fit_growth(np.concatenate([t[:5], t[4:]]), np.concatenate([m[:5], m[4:]]))
    with pytest.raises(InvalidInput, match="y"):
        fit_growth(t, np.where(t > 100, np.nan, m))
    with pytest.raises(InvalidInput, match="tol"):
        fit_growth(t, m, tol=float("nan"))
    with pytest.raises(InvalidInput, match="slack"):
        fit_growth(t, m, slack=-1.0)
    with pytest.raises(InvalidInput, match="power"):
        fit_growth(t, m, power=3)
    with pytest.raises(InvalidInput, match="window"):
        fit_growth(t, m, window=(0.0, float("nan")))
    with pytest.raises(InvalidInput, match="t, y"):
        fit_growth(t, m[:-1])


def test_linear_observable_signed_and_absolute(clean_m):
    """P - P(0) is fitted signed (power 1) or as |P - P(0)| (through its square)."""
    d = synthetic_d()
    lam, u = dominant_pair(d)
    t, q = integrate(d, 1e-3 * kick_direction(d, lam, u), 400.0, h=0.5)
    x = q @ np.random.default_rng(2).standard_normal(d.shape[0])
    signed, absolute = fit_growth(t, x, power=1), fit_growth(t, np.abs(x), power=1)
    assert signed.omega_i == pytest.approx(OMEGA.imag, rel=1e-6)
    assert absolute.omega_i == pytest.approx(OMEGA.imag, rel=1e-6) and absolute.power == 1


# (N, mu, phi, seed, AQS steps of 2e-3): strongly frictional states whose
# fastest pair has omega_r / omega_i ~ 2.0, 3.0, 6.9 (dense), 19, 22, 49
SCENES = [
    (16, 10.0, 0.9, 2, 50),
    (32, 10.0, 0.92, 0, 40),
    (16, 10.0, 0.9, 4, 60),
    (32, 10.0, 0.88, 0, 17),
    (64, 10.0, 0.9, 1, 12),
    (32, 10.0, 0.88, 1, 23),
]


def _scene(n, mu, phi, seed, steps):
    p = gs.random_packing(n, phi=phi, seed=seed, model=gs.Model(mu=mu))
    for _ in range(steps):
        p.shear(2e-3)
        p.relax("fire", tol=1e-13)
    return p


@pytest.mark.parametrize("scene", SCENES, ids=lambda s: f"N{s[0]}-phi{s[2]}-seed{s[3]}")
@pytest.mark.parametrize("mode", ["pair", "pair-swapped"])
def test_kicked_pairs_of_real_scenes_grow_at_im_sqrt_lambda(scene, mode):
    """Followed 9 / omega_i (its linear horizon is >= 9 / omega_i at this
    amplitude): M and A within 0.1 %, P - P(0) within 2 %, none raises."""
    p = _scene(*scene)
    lam, u = dominant_pair(p)
    omega = np.sqrt(complex(lam))
    kick(p, kick_direction(p, lam, u, mode=mode), 1e-8)
    tr = follow(p, 9.0 / omega.imag, record_every=min(0.5, np.pi / omega.real / 20))
    fm, fa = fit_growth(tr.t, tr.msd), fit_growth(tr.t, tr.asd)
    fp = fit_growth(tr.t, tr.pressure - tr.pressure[0], power=1)
    print(
        f"{scene} {mode}: omega_r/omega_i = {omega.real / omega.imag:.1f}, M {fm.omega_i / omega.imag - 1:+.1e}, "
        f"A {fa.omega_i / omega.imag - 1:+.1e}, P {fp.omega_i / omega.imag - 1:+.1e}"
    )
    assert fm.supported and fa.supported
    assert fm.efolds >= 6 * 2
    assert fm.omega_i == pytest.approx(omega.imag, rel=1e-3)
    assert fa.omega_i == pytest.approx(omega.imag, rel=1e-3)
    assert fm.omega_r == pytest.approx(omega.real, rel=1e-3)
    assert fp.omega_i == pytest.approx(omega.imag, rel=0.02)


def test_translation_only_damping_follows_the_quadratic_pencil():
    """Damping -m eta v on translations only (the paper's): the growth is the
    root of s^2 + s eta P + D, not of s^2 + eta s + lambda; damping every DOF
    gives back the scalar root; the dynamics follows the pencil; and the
    pencil's threshold is where its growth stops."""
    from granstab.growth import damped_growth, pencil_root, pencil_threshold

    p = _scene(*SCENES[0])
    lam, u = dominant_pair(p)
    w = np.sqrt(complex(lam))
    s0, d, eta = complex(w.imag, w.real), p.dynamical_matrix(), 0.5 * w.imag
    every = pencil_root(d, eta, s0, translation_only=False)
    assert every.real == pytest.approx(damped_growth(lam, eta)[0], rel=1e-10)
    paper = pencil_root(d, eta, s0)
    assert abs(paper.real - every.real) > 0.05 * w.imag, "rotational damping changes the rate here"
    kick(p, kick_direction(p, lam, u), 1e-8)
    tr = follow(p, 9.0 / w.imag, eta=eta, eta_rot=0.0, record_every=np.pi / w.real / 20)
    fit = fit_growth(tr.t, tr.msd)
    assert fit.omega_i == pytest.approx(paper.real, rel=3e-3)
    assert abs(fit.omega_i - every.real) > 10 * abs(fit.omega_i - paper.real)
    # the scalar threshold Im lambda / sqrt(Re lambda), and a higher one when rotations run free
    assert pencil_threshold(d, lam, translation_only=False) == pytest.approx(lam.imag / np.sqrt(lam.real), rel=1e-9)
    assert pencil_threshold(d, lam) > 1.2 * lam.imag / np.sqrt(lam.real)
