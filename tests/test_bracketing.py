"""The event root-find against bisection: analytic families with known
gamma_c (a straight and a curved Delta, a non-smooth and a flat one), and one
AQS step of a small frictional packing with a birth."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

import granstab as gs
from granstab.aqs import Protocol, step_census, take_census
from granstab.bracketing import (
    EVENT_BIRTH,
    EVENT_DEATH,
    FIT_WINDOW,
    Probe,
    StepStates,
    _spawn_safe,
    bracket_event,
    bracket_events,
    event_workers,
    find_event,
    fit_distances,
    summarize_event,
)
from granstab.budget import AUTO_WORKERS_FROM, AUTO_WORKERS_MAX, usable_cores
from granstab.square_root_law import fit_square_root
from granstab.stepping import Relaxation
from granstab.storage import RunFile
from granstab.tracking import PairTracker

PRECISION = 1e-9
GAMMA_C1 = 0.5 - np.sqrt(2) / 4
GAMMA_C2 = 0.5 + np.sqrt(2) / 4
THR = 1e-12


def eigen_probe(matrix):
    """Probe from the two eigenvalues of a 2 x 2 matrix (numpy's, not the
    discriminant formula of the code)."""

    def evaluate(g):
        mu = np.linalg.eigvals(matrix(g))
        gap2 = ((mu[0] - mu[1]) ** 2).real
        cplx = abs(mu[0].imag) > THR
        delta = abs(mu[0] - mu[1])
        lam = complex(mu.real.mean(), 0.5 * delta if cplx else 0.0)
        return Probe(g, cplx, lam, delta, gap2)

    return evaluate


def two_dof(g):
    """Paper §III.C: c11 = 2, c22 = 1, c12 = 1/2, c21 = -4 g (1 - g): Delta =
    1 - 8 g (1 - g), zero at g = 1/2 -+ sqrt(2)/4."""
    return np.array([[2.0, 0.5], [-4.0 * g * (1.0 - g), 1.0]])


def curved(g):
    """Delta = (1 - 8 g (1 - g)) exp(6 g): curved on the scale of the
    bracket, the same roots."""
    d = (1.0 - 8.0 * g * (1.0 - g)) * math.exp(6.0 * g)
    return np.array([[1.0, 1.0], [0.25 * d, 1.0]])


# (family, birth, step, exact gamma_c, most probes inside the step)
CASES = [
    (two_dof, True, (0.08, 0.18), GAMMA_C1, 6),
    (two_dof, False, (0.8, 0.9), GAMMA_C2, 6),
    (curved, True, (0.0, 0.3), GAMMA_C1, 8),
    (curved, False, (0.7, 0.95), GAMMA_C2, 8),
]


@pytest.mark.parametrize("matrix, birth, step, exact, most", CASES)
def test_root_find_agrees_with_bisection_in_fewer_probes(matrix, birth, step, exact, most):
    ev = eigen_probe(matrix)
    found = find_event(*step, ev, birth, PRECISION)
    lo, hi, probes, root = found.lo, found.hi, found.probes, found.root
    plain = find_event(*step, ev, birth, PRECISION, method="bisect")
    blo, bhi, bprobes = plain.lo, plain.hi, plain.probes
    for a, b in ((lo, hi), (blo, bhi)):
        assert b - a <= PRECISION and a < exact <= b
    assert abs(0.5 * (lo + hi) - 0.5 * (blo + bhi)) <= PRECISION
    assert lo < root <= hi and abs(root - exact) < 1e-12
    inside = [p for p in probes if step[0] < p.gamma < step[1]]
    assert len(inside) <= most and len(bprobes) - 2 >= math.log2((step[1] - step[0]) / PRECISION) - 1
    assert all(p.complex_ == (GAMMA_C1 < p.gamma < GAMMA_C2) for p in probes if abs(p.gamma - exact) > 1e-12)


def test_nonsmooth_and_flat_delta_fall_back_to_bisection():
    g_c = 0.3141592653

    def step_like(g):  # a jump at g_c: |Delta| never small, no root to interpolate
        return Probe(g, g >= g_c, complex(1.0, 0.1 if g >= g_c else 0.0), 0.2, -0.04 if g >= g_c else 5.0)

    def flat_then_kink(g):  # constant on one side, steep on the other: secant steps stall
        gap2 = 1e-3 if g < g_c else -1e6 * (g - g_c) - 1e-30
        return Probe(g, gap2 < 0, complex(1.0), math.sqrt(abs(gap2)), gap2)

    for ev in (step_like, flat_then_kink):
        b = find_event(0.0, 1.0, ev, True, PRECISION)
        assert b.hi - b.lo <= PRECISION and b.lo < g_c <= b.hi
        assert len(b.probes) <= 2 + 3 * math.ceil(math.log2(1.0 / PRECISION))
    # a jump has no square-root law: no exponents (a fit would give ~0)
    b = find_event(0.0, 1.0, step_like, True, PRECISION)
    lo, hi = b.lo, b.hi
    probes = list(b.probes) + [step_like(b.root + k * s) for s in fit_distances(3, PRECISION) for k in (-1, 1)]
    row = summarize_event(EVENT_BIRTH, 0, 1, lo, hi, probes, (0.0, 1.0), precision=PRECISION)
    assert math.isnan(row.x_complex) and math.isnan(row.x_real)


def test_contradicting_ends_and_missing_delta_still_bracket():
    ev = eigen_probe(two_dof)

    def noisy(g):  # Delta unavailable at every other probe (a failed solve)
        pr = ev(g)
        if int(g * 1e12) % 2:
            pr = dataclasses.replace(pr, gap2=float("nan"))
        return pr

    b = find_event(0.08, 0.18, noisy, True, PRECISION)
    assert b.hi - b.lo <= PRECISION and b.lo < GAMMA_C1 <= b.hi
    # the end at lo claims "complex" (wrong): the step's verdict wins
    bad = Probe(0.08, True, complex(1.5, 0.1), 0.2, -0.04)
    b = find_event(0.08, 0.18, ev, True, PRECISION, ends=(bad, ev(0.18)))
    assert b.hi - b.lo <= PRECISION and b.lo < GAMMA_C1 <= b.hi
    with pytest.raises(ValueError, match="method"):
        find_event(0.0, 1.0, ev, True, PRECISION, method="newton")


@pytest.mark.parametrize("birth", [True, False])
def test_fit_probes_give_the_square_root_law_on_both_sides(birth):
    ev = eigen_probe(two_dof)
    step, exact = ((0.08, 0.18), GAMMA_C1) if birth else ((0.8, 0.9), GAMMA_C2)
    found = find_event(*step, ev, birth, PRECISION)
    lo, hi, root = found.lo, found.hi, found.root
    probes = list(found.probes)
    for s in fit_distances(3, PRECISION):
        probes += [ev(root - s), ev(root + s)]
    row = summarize_event(EVENT_BIRTH if birth else EVENT_DEATH, 0, 1, lo, hi, probes, step, precision=PRECISION)
    probes[-6:] = [dataclasses.replace(p, role="fit") for p in probes[-6:]]
    again = summarize_event(EVENT_BIRTH if birth else EVENT_DEATH, 0, 1, lo, hi, probes, step)
    fitted = [k for k in row.row() if k.startswith(("x_", "gamma_c_fit"))]
    assert [getattr(again, k) for k in fitted] == [getattr(row, k) for k in fitted]
    for side in ("complex", "real"):
        assert abs(getattr(row, f"x_{side}") - 0.5) < 0.05, row
        assert getattr(row, f"x_{side}_err") < 0.05
        assert abs(getattr(row, f"gamma_c_fit_{side}") - exact) < 1e-9


def test_fit_distances_span_the_window():
    d = fit_distances(3, PRECISION)
    assert d[0] == pytest.approx(FIT_WINDOW[0] * PRECISION) and d[-1] == pytest.approx(FIT_WINDOW[1] * PRECISION)
    assert np.all(np.diff(d) > 0)
    assert fit_square_root(d, np.sqrt(d), 0.0).exponent == pytest.approx(0.5)


@pytest.fixture(scope="module")
def birth_step():
    """The first AQS step of a small frictional packing in which a pair is born."""
    p = gs.random_packing(24, phi=0.86, seed=2, model=gs.Model(mu=10.0))
    relax = lambda q: q.relax("fire", tol=5e-14)
    relax(p)
    proto = Protocol(dgamma=2e-4, gamma_max=1.0)
    tr = PairTracker()
    c = step_census(p, proto)
    tr.apply(tr.match(c.pairs, c.vectors), c.pairs, c.vectors, [0.0] * c.pairs.size)
    for _ in range(80):
        before = p.copy()
        p.shear(proto.dgamma)
        relax(p)
        c = step_census(p, proto)
        m = tr.match(c.pairs, c.vectors)
        if m.born:
            return before, p, relax, c.pairs[m.born[0]], c.vectors[m.born[0]]
        tr.apply(m, c.pairs, c.vectors, [p.gamma] * c.pairs.size)
    pytest.fail("no birth within 80 steps")


def test_packing_root_find_agrees_with_bisection(birth_step):
    before, after, relax, lam, u = birth_step
    states = StepStates(before, relax, after)
    b = bracket_event(before, after.gamma, PRECISION, relax, lam, u, True, states)
    lo, hi, probes, q = b.lo, b.hi, b.probes, b.state
    plain = bracket_event(before, after.gamma, PRECISION, relax, lam, u, True, states, method="bisect", fit_probes=0)
    blo, bhi, bprobes = plain.lo, plain.hi, plain.probes
    assert hi - lo <= PRECISION and bhi - blo <= PRECISION
    assert abs(0.5 * (lo + hi) - 0.5 * (blo + bhi)) <= PRECISION
    root = [p for p in probes if p.role == "root"]
    assert len(root) <= 8 and len(root) < len([p for p in bprobes if p.role == "root"]) - 6
    assert q.gamma == hi
    at = {p.gamma: p for p in probes}
    assert not at[lo].complex_ and at[hi].complex_
    row = summarize_event(EVENT_BIRTH, 0, 1, lo, hi, probes, (before.gamma, after.gamma))
    assert row.gamma_lo == lo and row.probes == len(probes)


def test_bracket_events_is_the_same_for_any_number_of_workers(birth_step):
    """Worker processes rebuild the step's states from PackingState and bind
    the relaxation to their copies: the events come out identical (FIRE)."""
    before, after, _, lam, u = birth_step
    before = gs.Packing.from_state(before.state, before.model)
    relax = Relaxation("fire", 5e-14).bind(before)
    events = [(lam, u, True)] * 3
    one = bracket_events(before, after.gamma, PRECISION, relax, events, after=after)
    two = bracket_events(before, after.gamma, PRECISION, relax, events, after=after, workers=2)
    for a, b in zip(one, two):
        assert (a.lo, a.hi) == (b.lo, b.hi) and a.probes == b.probes and a.state.state == b.state.state
    assert len(one) == 3 and all(len(a.probes) > 5 for a in one)
    with pytest.raises(ValueError, match="workers"):
        bracket_events(before, after.gamma, PRECISION, relax, events, workers=0)
    with pytest.raises(ValueError, match="Relaxation"):
        bracket_events(before, after.gamma, PRECISION, lambda q: q.relax("fire"), events, workers=2)


@pytest.mark.parametrize("eps", [1e-2, 1e-14, -1e-14])
def test_match_picks_the_pair_not_the_two_nearest_even_at_the_exceptional_point(eps):
    """A block with the pair 1 +- sqrt(eps) (a Jordan block as eps -> 0) and
    a third eigenvalue 1.001 nearer the pair's mean than its members when
    eps = 1e-2: the pair's invariant subspace is the one nearest the
    reference, and it is found to 1e-7 even where its two eigenvectors
    become parallel."""
    from granstab.spectrum.pair import match_pair as _match

    rng = np.random.default_rng(1)
    s = np.eye(6) + 0.2 * rng.standard_normal((6, 6))
    block = np.zeros((6, 6))
    block[:2, :2] = [[1.0, 1.0], [eps, 1.0]]
    block[2:, 2:] = np.diag([1.001, 3.0, 4.0, 5.0])
    h = s @ block @ np.linalg.inv(s)
    q, _ = np.linalg.qr(s)
    pair, _ = np.linalg.qr(s[:, :2])
    ref, _ = np.linalg.qr(pair + 0.05 * rng.standard_normal((6, 2)))
    c = _match(h, ref)
    assert np.linalg.norm(c - pair @ (pair.T @ c)) < 1e-7  # c spans the pair's subspace
    hc = c.T @ h @ c
    gap2 = (hc[0, 0] - hc[1, 1]) ** 2 + 4 * hc[0, 1] * hc[1, 0]
    assert abs(gap2 - 4 * eps) < 1e-9 * abs(eps) + 1e-13  # rounding floor ~ machine eps ||h||^2


def test_precision_below_float_spacing_ends():
    ev = eigen_probe(two_dof)
    for method in ("brent", "bisect"):
        b = find_event(0.08, 0.18, ev, True, 1e-30, method=method)
        assert b.hi - b.lo < 1e-15 and abs(b.lo - GAMMA_C1) < 1e-15 and len(b.probes) < 70


def test_a_bracket_still_unpacks_with_a_deprecation_warning():
    b = find_event(0.08, 0.18, eigen_probe(two_dof), True, PRECISION)
    with pytest.warns(DeprecationWarning, match=r"Bracket .*\(lo, hi, probes, root\)"):
        lo, hi, probes, root = b
    assert (lo, hi, probes, root) == (b.lo, b.hi, b.probes, b.root)


@pytest.fixture(scope="module")
def birth_step_tangent():
    """The birth step of `birth_step`'s scene under the default AQS
    relaxation ("tangent"): the step relaxation bound to the state before."""
    from granstab.stepping import step

    p = gs.random_packing(24, phi=0.86, seed=2, model=gs.Model(mu=10.0))
    p.relax("fire", tol=5e-14)
    proto = Protocol(dgamma=2e-4, gamma_max=1.0)
    tr = PairTracker()
    c = step_census(p, proto)
    tr.apply(tr.match(c.pairs, c.vectors), c.pairs, c.vectors, [0.0] * c.pairs.size)
    for _ in range(80):
        s = step(p, proto.dgamma, Relaxation("tangent", proto.tol))
        p = s.after
        c = step_census(p, proto)
        m = tr.match(c.pairs, c.vectors)
        if m.born:
            return s, c.pairs[m.born[0]], c.vectors[m.born[0]]
        tr.apply(m, c.pairs, c.vectors, [p.gamma] * c.pairs.size)
    pytest.fail("no birth within 80 steps")


def test_probes_agree_with_an_independent_solve_of_each_state(birth_step_tangent):
    """Every probe of a bracketed event (spectrum.PairSolver: the state's own
    LU on the event's METIS order, from the nearest probe's block) against
    subspace iteration on the reduced problem from the census vector and a
    fresh random block (the earlier probe solver): same classification
    everywhere; Delta within 1e-8 relative on the complex side and within
    the square-root window of gamma_c (far out on the real side the "pair"
    is two real modes among many, and which two the block holds depends on
    its start: there the event needs only the classification); the probes'
    classification brackets gamma_c."""
    from granstab.bracketing import _classified
    from granstab.spectrum import StabilityProblem
    from granstab.spectrum.pair import PAIR_TOL, subspace_pair

    s, lam, u = birth_step_tangent
    states = StepStates(s.before, s.relax, s.after)
    b = bracket_event(s.before, s.after.gamma, PRECISION, s.relax, lam, u, True, states)
    assert len(b.probes) >= 6
    start = np.column_stack([u.real, u.imag])
    compared = 0
    for pr in b.probes:
        prob = StabilityProblem.of(states.at(pr.gamma))
        ref = subspace_pair(prob, lam.real, start, iterations=30)
        assert ref is not None
        want = _classified(pr.gamma, ref.mean, ref.gap2, prob.threshold())
        assert pr.complex_ == want.complex_, pr
        if pr.complex_ or abs(pr.gamma - b.hi) <= 1.5 * FIT_WINDOW[1] * PRECISION:
            # relative 1e-8, above the floor of a squared difference of eigenvalues
            # known to PAIR_TOL of |lambda| (Delta near gamma_c is that small)
            assert abs(pr.gap2 - want.gap2) <= 1e-8 * abs(want.gap2) + PAIR_TOL * abs(want.lam) ** 2, (pr, want.gap2)
            compared += 1
    assert compared >= 5
    at = {pr.gamma: pr for pr in b.probes}
    assert not at[b.lo].complex_ and at[b.hi].complex_ and b.hi - b.lo <= PRECISION


def test_pair_solver_finds_the_dense_eigenvalues_of_every_pair(birth_step_tangent):
    """PairSolver at a state with pairs, started from each pair's census
    vector: mean = Re lambda and Delta = -(2 Im lambda)^2 of LAPACK's
    eigenvalues (to 1e-10 of |lambda| and 1e-8 of Delta)."""
    from granstab.spectrum import StabilityProblem, mass_vector
    from granstab.spectrum.pair import PairSolver

    s, _, _ = birth_step_tangent
    p = s.after
    c = step_census(p, Protocol())
    assert c.pairs.size >= 1
    with pytest.warns(DeprecationWarning, match="step_census"):  # the old name, for one version
        old = take_census(p, Protocol())
    np.testing.assert_array_equal(old.pairs, c.pairs)
    prob = StabilityProblem.of(p)
    lam_dense = np.linalg.eigvals(prob.A.toarray())
    solver = PairSolver(p.stiffness_matrix())
    for lam, u in zip(c.pairs, c.vectors):
        est = solver.solve(p.stiffness_matrix(), mass_vector(p), lam.real, prob.norm, np.column_stack([u.real, u.imag]))
        assert est is not None
        exact = lam_dense[np.argmin(np.abs(lam_dense - lam))]
        assert abs(est.mean - exact.real) <= 1e-10 * abs(exact)
        assert abs(est.gap2 + (2 * exact.imag) ** 2) <= 1e-8 * (2 * exact.imag) ** 2


def test_step_states_at_the_step_end_is_the_main_step(birth_step_tangent):
    """Delta is one function of the strain: the probe at the step's end,
    relaxed from `before` by the step's own relaxation, is the main step's
    state (to the rounding of g1 - g0 against dgamma; bracketing hands the
    main step's state itself to StepStates), and a probe computed twice is
    the same bit for bit."""
    s, _, _ = birth_step_tangent
    states = StepStates(s.before, s.relax)
    end = states.at(s.after.gamma)
    assert np.abs(end.positions - s.after.positions).max() < 1e-12
    assert end.contacts[0].tolist() == s.after.contacts[0].tolist()
    assert StepStates(s.before, s.relax, s.after).at(s.after.gamma) is s.after
    g = s.before.gamma + 0.37 * (s.after.gamma - s.before.gamma)
    assert StepStates(s.before, s.relax).at(g).state == states.at(g).state


def test_tangent_probes_are_the_same_in_two_processes(birth_step_tangent):
    """Each worker process factors K of its own copy of `before` (the same
    LU, bit for bit): the events come out identical for 1 and 2 workers."""
    s, lam, u = birth_step_tangent
    events = [(lam, u, True)] * 2
    one = bracket_events(s.before, s.after.gamma, PRECISION, s.relax, events, after=s.after)
    two = bracket_events(s.before, s.after.gamma, PRECISION, s.relax, events, after=s.after, workers=2)
    for a, b in zip(one, two):
        assert (a.lo, a.hi) == (b.lo, b.hi) and a.probes == b.probes and a.state.state == b.state.state


def test_worker_processes_in_a_script_without_a_main_guard_are_refused_by_name(tmp_path):
    """Spawned workers import the script that started them; without the
    `__main__` guard each would run it again and die: the parent says why."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import granstab as gs\n"
        "from granstab.aqs import AQSRun, Protocol, Scene\n"
        "scene = Scene(n=24, phi=0.86, seed=2, model=gs.Model(mu=10.0))\n"
        f"AQSRun({str(tmp_path / 'r.h5')!r}, scene, Protocol(dgamma=2e-4, gamma_max=8e-3, bracket_workers=2),"
        " progress=False).run()\n"
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600)
    assert r.returncode != 0
    assert "SimulationError" in r.stderr and '__name__ == "__main__"' in r.stderr, r.stderr[-2000:]


def test_a_run_inside_a_daemonic_worker_brackets_its_events_itself(tmp_path):
    """A daemonic process (a Dask worker of an ensemble) cannot start worker
    processes: there the run brackets its events itself, to the same results."""
    script = (
        "import multiprocessing, sys\n"
        "import granstab as gs\n"
        "from granstab.aqs import AQSRun, Protocol, Scene\n"
        "def member(path, workers):\n"
        "    scene = Scene(n=24, phi=0.86, seed=2, model=gs.Model(mu=10.0))\n"
        "    AQSRun(path, scene, Protocol(dgamma=2e-4, gamma_max=8e-3, bracket_workers=workers), progress=False).run()\n"
        "if __name__ == '__main__':\n"
        "    ctx = multiprocessing.get_context('spawn')\n"
        "    for path, workers in ((sys.argv[1], 1), (sys.argv[2], 2)):\n"
        "        w = ctx.Process(target=member, args=(path, workers), daemon=True)\n"
        "        w.start(); w.join()\n"
        "        assert w.exitcode == 0, w.exitcode\n"
    )
    (tmp_path / "daemonic.py").write_text(script)
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    r = subprocess.run(
        [sys.executable, str(tmp_path / "daemonic.py"), str(one), str(two)], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr[-2000:]
    a, b = (RunFile(str(p)).read().events for p in (one, two))
    assert a["kind"].size >= 1
    for col in ("gamma_lo", "gamma_hi", "x_complex", "x_real", "probes"):
        assert np.array_equal(a[col], b[col], equal_nan=True), col


def test_auto_workers_are_one_per_core_from_the_size_where_they_pay():
    """ "auto" spawns one worker per usable core (at most AUTO_WORKERS_MAX)
    from AUTO_WORKERS_FROM particles on, one below; an explicit count is kept."""
    assert _spawn_safe()  # pytest's main module has its guard (or runs as -m)
    assert event_workers("auto", AUTO_WORKERS_FROM - 1) == 1
    assert event_workers("auto", AUTO_WORKERS_FROM) == min(usable_cores(), AUTO_WORKERS_MAX)
    assert event_workers(3, 10) == 3
    assert Protocol().bracket_workers == "auto"
    with pytest.raises(gs.InvalidInput, match="bracket_workers"):
        Protocol(bracket_workers="many")


def test_spawning_is_safe_only_where_the_main_module_cannot_run_again(tmp_path, monkeypatch):
    """A spawned worker imports the main file: safe with a `__main__` guard
    or without a main file (interactive, `python -m`), not for a bare script."""
    import types

    def main_module(text):
        m = types.ModuleType("__main__")
        if text is not None:
            (tmp_path / "script.py").write_text(text)
            m.__file__ = str(tmp_path / "script.py")
        m.__spec__ = None
        monkeypatch.setitem(sys.modules, "__main__", m)

    main_module("import granstab\nrun()\n")
    assert not _spawn_safe() and event_workers("auto", 10**4) == 1
    main_module("def main(): ...\nif __name__ == '__main__':\n    main()\n")
    assert _spawn_safe()
    main_module(None)
    assert _spawn_safe()


def test_an_unguarded_script_runs_with_auto_workers_serially(tmp_path):
    """The default ("auto") never spawns from a script without the guard: it
    runs (serially) where an explicit count is refused (the test above)."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import granstab as gs\n"
        "from granstab.aqs import AQSRun, Protocol, Scene\n"
        f"scene = Scene(n={AUTO_WORKERS_FROM}, phi=0.86, seed=2, model=gs.Model(mu=10.0))\n"
        f"d = AQSRun({str(tmp_path / 'r.h5')!r}, scene, Protocol(dgamma=1e-4, gamma_max=3e-4), progress=False).run()\n"
        "print('steps', d['records']['step'].size)\n"
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "steps 4" in r.stdout, r.stdout


def test_the_command_line_takes_auto_or_a_count_of_workers(tmp_path):
    """`--bracket-workers auto` (the default) and a count run the same AQS run."""
    from granstab.cli import main

    base = [
        "aqs",
        "--n",
        "16",
        "--phi",
        "0.86",
        "--seed",
        "2",
        "--dgamma",
        "1e-4",
        "--gamma-max",
        "3e-4",
        "--no-progress",
    ]
    for name, workers in (("auto.h5", "auto"), ("one.h5", "1")):
        assert main([*base, "--out", str(tmp_path / name), "--bracket-workers", workers]) == 0
    a, b = (RunFile(str(tmp_path / n)).read() for n in ("auto.h5", "one.h5"))
    assert np.array_equal(a.records["sigma_xy"], b.records["sigma_xy"])
