"""Cost and accuracy of following a kicked packing (granstab.dynamics.follow).

    python benchmarks/bench_dynamics.py                    # N = 500, 2000; dt study at N = 500
    python benchmarks/bench_dynamics.py --sizes 500 --dt-n 128 --quick

1. Cost per unit of simulated time of follow() at the default dt (0.05 of
   the Gershgorin stability limit 2 / omega_max), Newtonian and damped
   (eta0 = 2.2e-2), recording every 1 and every 10 time units ("record
   1/10": M, A and the kinetic energy every unit, the contact observables
   every 10th record), against bare Packing.run (no records): the overhead
   of the records, and what 1e6 time units cost.
2. The dt trade: a packing with a complex pair (AQS from a jammed state
   until D has one), kicked along its dominant pair (max-norm --amplitude,
   default 1e-8) and followed with Newtonian dynamics at dt = 0.05, 0.1,
   0.2 of the limit; fit_growth(M) against Im sqrt(lambda) and against
   Verlet's own modified frequency (2/dt) arcsin(sqrt(lambda) dt / 2), and
   the cost. One damped run (eta = omega_i, so the predicted growth is
   about omega_i / 2) checks the damped prediction max Re s of
   s^2 + eta s + lambda = 0.
3. The amplitude trade at the default dt: kicks of 1e-6 ... 1e-9. A contact
   close to its Coulomb threshold (analysis.contact_margins) ends the
   linear regime once the motion reaches its slip margin, long before
   contacts break, and biases the fitted growth low; dynamics.linear_horizon
   predicts when (10 % of the smallest margin).

Every figure is one run (best of --repeat for the timings) on a shared,
noisy 2-core machine. Results go to benchmarks/results/bench_dynamics.json.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

import granstab as gs
from common import RESULTS, load_packing, parser, save_packing
from granstab.analysis import contact_margins, damped_growth, fit_growth, undamped_growth
from granstab.dynamics import dominant_pair, follow, kick, kick_direction, linear_horizon
from granstab.packing import PAPER_ETA

ETA0 = PAPER_ETA


def dt_fraction() -> float:
    return float(getattr(gs.packing._core, "DYNAMICS_DT_FRACTION", 0.05))


def sheared(n: int, seed: int = 1, steps: int = 5, dgamma: float = 1e-4):
    p = gs.random_packing(n, phi=0.88, seed=seed)
    for _ in range(steps):
        p.shear(dgamma)
        p.relax("fire", tol=1e-13, max_iter=10_000_000)
    return p


# ---------------------------------------------------------------- costs
def bench_cost(sizes, repeat, time_units):
    rows = []
    for n in sizes:
        p0 = sheared(n)
        dt = p0.default_dt()
        units = time_units.get(n, 2e6 / n)
        w = kick_direction(p0, mode="random", seed=0)
        cases = [
            ("bare run", None, None, 1),
            ("newtonian, record 1", None, 1.0, 1),
            ("newtonian, record 1/10", None, 1.0, 10),
            ("newtonian, record 10", None, 10.0, 1),
            ("damped, record 1", ETA0, 1.0, 1),
            ("damped, record 10", ETA0, 10.0, 1),
        ]
        for label, eta, every, full in cases:
            best = np.inf
            for _ in range(repeat):
                p = p0.copy()
                kick(p, w, 1e-6)
                steps = int(round(units / dt))
                t0 = time.perf_counter()
                if every is None:
                    p.run(steps, dt, eta)
                else:
                    follow(p, units, dt=dt, eta=eta, record_every=every, full_every=full)
                best = min(best, time.perf_counter() - t0)
            per_unit = best / units
            row = {
                "n": n,
                "case": label,
                "dt": dt,
                "time_units": units,
                "seconds": best,
                "seconds_per_unit_time": per_unit,
                "us_per_step": 1e6 * best / steps,
                "hours_for_1e6": per_unit * 1e6 / 3600,
            }
            rows.append(row)
            print(
                f"{n:6d}  {label:22s} dt {dt:.4f}  {1e3 * per_unit:8.3f} ms / unit  "
                f"{row['us_per_step']:7.1f} us / step  1e6 units: {row['hours_for_1e6'] * 60:7.1f} min",
                flush=True,
            )
        bare = next(r for r in rows if r["n"] == n and r["case"] == "bare run")["seconds_per_unit_time"]
        for r in rows:
            if r["n"] == n:
                r["overhead_vs_bare"] = r["seconds_per_unit_time"] / bare - 1
    return rows


# ------------------------------------------------------------ dt trade
def unstable_packing(n: int, seed: int, min_growth: float, max_steps: int, dgamma: float):
    path = os.path.join(RESULTS, f"dynamics_unstable_{n}_{seed}.npz")
    model = gs.Model()
    cached = load_packing(path, model)
    if cached is not None:
        return cached
    t0 = time.perf_counter()
    p = gs.random_packing(n, phi=0.88, seed=seed, model=model)
    for step in range(max_steps):  # noqa: B007 (reported after the loop)
        p.shear(dgamma)
        p.relax("fire", tol=5e-14, max_iter=10_000_000)
        try:
            lam, _ = dominant_pair(p)
        except ValueError:
            continue
        if undamped_growth(lam) >= min_growth:
            break
    else:
        raise SystemExit(f"no pair with omega_i >= {min_growth} within {max_steps} AQS steps of {dgamma}")
    save_packing(path, p)
    print(f"  prepared N = {n}: pair after {step + 1} AQS steps ({time.perf_counter() - t0:.0f} s)", flush=True)
    return p


def verlet_growth(lam: complex, dt: float) -> tuple[float, float]:
    """Velocity Verlet's modified frequency of a mode exp(i w t): sin(w~ dt / 2) = w dt / 2."""
    w = np.sqrt(complex(lam))
    wt = 2.0 / dt * np.arcsin(w * dt / 2.0)
    return abs(wt.imag), abs(wt.real)


def bench_dt(n, seed, fractions, e_folds, min_growth, max_steps, dgamma, amplitude, amplitudes):
    p0 = unstable_packing(n, seed, min_growth, max_steps, dgamma)
    lam, u = dominant_pair(p0)
    omega = np.sqrt(lam)
    d = p0.dynamical_matrix().toarray()
    true_limit = 2.0 / np.sqrt(np.abs(np.linalg.eigvals(d)).max())
    limit = p0.default_dt() / dt_fraction()
    w = kick_direction(p0, lam, u)
    t_end = e_folds / omega.imag
    margins = contact_margins(p0)
    print(
        f"N = {n}: lambda = {lam:.6g}, omega = {omega:.6g}; limit 2/omega_max: Gershgorin {limit:.4f}, "
        f"exact {true_limit:.4f}; following {t_end:.0f} time units",
        flush=True,
    )
    print(
        f"  contact margins: smallest overlap {margins['min_overlap']:.2e}, smallest slip margin t* - |tau| "
        f"{margins['min_slip']:.2e} (s = {margins['max_s']:.4f}), {margins['sliding']} sliding",
        flush=True,
    )
    rows = []
    runs = (
        [(f, None, amplitude) for f in fractions]
        + [(dt_fraction(), float(omega.imag), amplitude)]
        + [(dt_fraction(), None, a) for a in amplitudes if a != amplitude]
    )
    for f, eta, amp in runs:
        dt = f * limit
        p = p0.copy()
        kick(p, w, amp)
        t0 = time.perf_counter()
        tr = follow(p, t_end, dt=dt, eta=eta, record_every=max(dt, 0.5))
        seconds = time.perf_counter() - t0
        fit = fit_growth(tr.t, tr.msd)
        pred_i, pred_r = damped_growth(lam, eta or 0.0)
        vi, vr = verlet_growth(lam, dt) if eta is None else (float("nan"), float("nan"))
        horizon = linear_horizon(p0, lam, u, amp)
        changed = np.flatnonzero(tr.births + tr.breaks)
        slid = np.flatnonzero(tr.sliding != tr.sliding[0])
        row = {
            "fraction": f,
            "fraction_of_exact_limit": dt / true_limit,
            "dt": dt,
            "eta": eta,
            "amplitude": amp,
            "first_contact_change": float(tr.t[changed[0]]) if changed.size else None,
            "first_threshold_change": float(tr.t[slid[0]]) if slid.size else None,
            "linear_horizon_t": horizon.t,
            "linear_horizon_M": horizon.M,
            "linear_horizon_kind": horizon.kind,
            "omega_i": fit.omega_i,
            "omega_i_err": fit.omega_i_err,
            "predicted_omega_i": pred_i,
            "rel_error_omega_i": fit.omega_i / pred_i - 1,
            "verlet_omega_i": vi,
            "omega_r": fit.omega_r,
            "predicted_omega_r": pred_r,
            "rel_error_omega_r": fit.omega_r / pred_r - 1,
            "window": list(fit.window),
            "maxima": fit.points,
            "seconds": seconds,
            "seconds_per_unit_time": seconds / t_end,
        }
        rows.append(row)
        label = f"{f:.3f} amp {amp:.0e}" + (f" eta={eta:.2e}" if eta else "")
        print(
            f"  dt {label:30s} = {dt:.4f} ({dt / true_limit:.3f} of exact limit): omega_i {fit.omega_i:.6e} "
            f"+- {fit.omega_i_err:.1e} vs {pred_i:.6e} ({row['rel_error_omega_i']:+.3%}; Verlet's own "
            f"{(vi / pred_i - 1) if eta is None else float('nan'):+.1e}), omega_r {row['rel_error_omega_r']:+.3%}, "
            f"{fit.points} maxima, window {fit.window[0]:.0f}..{fit.window[1]:.0f}, linear horizon "
            f"{horizon.t:.0f} ({horizon.kind}), first threshold change {row['first_threshold_change']}, "
            f"{1e3 * seconds / t_end:.3f} ms / unit",
            flush=True,
        )
    return {
        "n": n,
        "margins": margins,
        "lambda": [lam.real, lam.imag],
        "omega": [omega.real, omega.imag],
        "limit_gershgorin": limit,
        "limit_exact": true_limit,
        "time_units": t_end,
        "rows": rows,
    }


def main():
    ap = parser(__doc__, sizes=[500, 2000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--units", type=float, default=None, help="time units per cost measurement (default 1e6 / N)")
    ap.add_argument("--dt-n", type=int, default=500, help="N of the dt study (0: skip)")
    ap.add_argument("--dt-seed", type=int, default=1)
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.05, 0.1, 0.2])
    ap.add_argument("--e-folds", type=float, default=8.0, help="follow for this many 1/omega_i")
    ap.add_argument("--min-growth", type=float, default=1e-3, help="omega_i wanted of the dominant pair")
    ap.add_argument("--amplitude", type=float, default=1e-8, help="kick (max-norm) of the dt study")
    ap.add_argument(
        "--amplitudes", type=float, nargs="*", default=[1e-6, 1e-7, 1e-9], help="further kicks at the default dt"
    )
    ap.add_argument("--quick", action="store_true", help="repeat 1, shorter cost runs")
    args = ap.parse_args()
    if args.quick:
        args.repeat = 1
    units = {n: (args.units or (2e5 if args.quick else 1e6) / n) for n in args.sizes}
    out = {"machine": os.uname().nodename, "date": time.strftime("%Y-%m-%d %H:%M"), "cost": [], "dt": None}
    print(f"cost per unit time of follow() (best of {args.repeat})")
    out["cost"] = bench_cost(args.sizes, args.repeat, units)
    if args.dt_n:
        print("\naccuracy of the growth rate against dt")
        out["dt"] = bench_dt(
            args.dt_n,
            args.dt_seed,
            args.fractions,
            args.e_folds,
            args.min_growth,
            max_steps=40,
            dgamma=1e-4,
            amplitude=args.amplitude,
            amplitudes=args.amplitudes,
        )
    os.makedirs(RESULTS, exist_ok=True)
    path = os.path.join(RESULTS, "bench_dynamics.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1, default=float)
    print(f"\nwritten {path}")


if __name__ == "__main__":
    main()
