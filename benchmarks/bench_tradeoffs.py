"""Speed against accuracy, for each trade a user can make (one table each):

1. relaxation method (FIRE 2.0, FIRE 2.0 + abc, damped dynamics) after one
   AQS step: cost, and how far the equilibria (stress, histories) differ;
2. force tolerance: cost, and the error of sigma_xy and of the spectrum of D
   against the tightest tolerance;
3. time step of Newtonian dynamics: cost per unit time and energy error (mu = 0);
4. Verlet skin: cost per step of moving dynamics, and rebuilds;
5. eigen-solver: dense LAPACK vs ARPACK shift-invert on D, cost and agreement.

    python benchmarks/bench_tradeoffs.py [--n 256]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse.linalg as spla

import granstab as gs


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def relaxation_methods(base: gs.Packing, dgamma: float) -> str:
    lines = [
        f"1. relaxation after one AQS step dgamma = {dgamma:.0e} (tol 1e-12)",
        f"{'method':>14} {'iters':>8} {'time s':>8} {'sigma_xy':>14} {'d sigma/sigma':>14} {'tau differ':>11} {'max |dx|':>10}",
    ]
    ref = None
    for name, kw in (
        ("fire", dict(method="fire")),
        ("fire+abc", dict(method="fire", abc=True)),
        ("damped", dict(method="damped")),
    ):
        p = base.copy()
        p.shear(dgamma)
        r, t = timed(lambda: p.relax(tol=1e-12, **kw))
        c = p.contact_table()
        if ref is None:
            ref = (p.shear_stress(), dict(zip(zip(c["i"], c["j"]), c["tau"])), c["tstar"].mean(), p.positions)
        s0, tau0, tscale, x0 = ref
        differ = np.mean(
            [abs(tau0.get((i, j), 0.0) - t_) > 1e-6 * tscale for i, j, t_ in zip(c["i"], c["j"], c["tau"])]
        )
        lines.append(
            f"{name:>14} {r.iterations:>8d} {t:>8.3f} {p.shear_stress():>14.8e} "
            f"{abs(p.shear_stress() - s0) / abs(s0):>14.2e} {differ:>11.1%} {np.abs(p.positions - x0).max():>10.2e}"
        )
    lines.append("   (differences are relative to FIRE: the paths differ, so do the histories)")
    return "\n".join(lines)


def tolerances(base: gs.Packing, dgamma: float) -> str:
    lines = [
        "2. force tolerance after one AQS step (FIRE)",
        f"{'tol':>8} {'iters':>8} {'time s':>8} {'d sigma_xy rel':>15} {'max |d lambda|/|lambda|max':>27}",
    ]
    runs = []
    for tol in (1e-6, 1e-8, 1e-10, 1e-12, 5e-14):
        p = base.copy()
        p.shear(dgamma)
        r, t = timed(lambda: p.relax("fire", tol=tol))
        lam = np.sort_complex(np.linalg.eigvals(p.dynamical_matrix().toarray()))
        runs.append((tol, r.iterations, t, p.shear_stress(), lam))
    s_ref, lam_ref = runs[-1][3], runs[-1][4]
    for tol, it, t, s, lam in runs:
        dl = np.abs(lam - lam_ref).max() / np.abs(lam_ref).max()
        lines.append(f"{tol:>8.0e} {it:>8d} {t:>8.3f} {abs(s - s_ref) / abs(s_ref):>15.2e} {dl:>27.2e}")
    return "\n".join(lines)


def time_steps(base: gs.Packing) -> str:
    p0 = base.with_model(gs.Model(mu=0.0))
    rng = np.random.default_rng(0)
    v = 1e-3 * rng.standard_normal((p0.n, 2))
    dt0 = p0.default_dt()
    lines = [
        "3. Newtonian time step (mu = 0, t = 200): dt as a fraction of 2/omega_max (default 0.05)",
        f"{'fraction':>9} {'dt':>9} {'s per unit t':>13} {'max |dE|/E':>11}",
    ]
    for frac in (0.2, 0.1, 0.05, 0.025):
        p = p0.copy()
        p.set_velocities(v - v.mean(0))
        dt = dt0 * frac / 0.05
        e0 = p.kinetic_energy() + p.potential_energy()
        worst, elapsed = 0.0, 0.0
        steps = int(round(200 / dt))
        for _ in range(20):
            _, t = timed(lambda: p.run(steps // 20, dt))
            elapsed += t
            worst = max(worst, abs(p.kinetic_energy() + p.potential_energy() - e0) / e0)
        lines.append(f"{frac:>9.3f} {dt:>9.4f} {elapsed / 200:>13.2e} {worst:>11.2e}")
    return "\n".join(lines)


def skins(base: gs.Packing) -> str:
    rng = np.random.default_rng(1)
    v = 2e-2 * rng.standard_normal((base.n, 2))
    lines = [
        "4. Verlet skin, Newtonian dynamics with moving particles (2000 steps)",
        f"{'skin':>6} {'ns/particle-step':>17} {'rebuilds':>9}",
    ]
    for skin in (0.05, 0.1, 0.2, 0.4):
        p = gs.Packing(base.positions, base.radii, base.box, base.gamma, base.model, contacts=base.contacts, skin=skin)
        p.set_velocities(v)
        b0 = p._core.rebuilds
        _, t = timed(lambda: p.run(2000))
        lines.append(f"{skin:>6.2f} {1e9 * t / 2000 / p.n:>17.1f} {p._core.rebuilds - b0:>9d}")
    return "\n".join(lines)


def eigen_solvers(base: gs.Packing) -> str:
    p = base.copy()
    for _ in range(5):
        p.shear(1e-3)
        p.relax("fire", tol=1e-12)
    d = p.dynamical_matrix()
    dense, t_dense = timed(lambda: np.linalg.eigvals(d.toarray()))
    lines = [
        f"5. eigen-solvers on D ({d.shape[0]} x {d.shape[1]})",
        f"{'solver':>26} {'time s':>8} {'max |lambda - dense|':>21}",
    ]
    lines.append(f"{'dense LAPACK (all)':>26} {t_dense:>8.3f} {'-':>21}")
    for k in (6, 20):
        sparse, t = timed(lambda: spla.eigs(d.tocsc(), k=k, sigma=1e-3, return_eigenvectors=False))
        err = max(np.min(np.abs(dense - lam)) for lam in sparse)
        lines.append(f"{f'ARPACK shift-invert k={k}':>26} {t:>8.3f} {err:>21.2e}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--dgamma", type=float, default=1e-4)
    args = ap.parse_args(argv)
    base = gs.random_packing(args.n, phi=0.88, seed=2)
    for _ in range(3):  # give the contacts a history
        base.shear(1e-3)
        base.relax("fire", tol=1e-12)
    for section in (
        relaxation_methods(base, args.dgamma),
        tolerances(base, args.dgamma),
        time_steps(base),
        skins(base),
        eigen_solvers(base),
    ):
        print(section + "\n", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
