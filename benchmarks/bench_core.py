"""Core performance: ns per particle for a force + history evaluation, a
velocity-Verlet step and an assembly of K, on 1 and 2 threads, side by side
with LAMMPS (when installed) on the same particles and contacts.

    python benchmarks/bench_core.py                      # N = 1e3, 1e4, 1e5, 1e6
    python benchmarks/bench_core.py --sizes 1000 10000   # a quick look

Each N runs in its own subprocess, so its peak RSS is its own. Packings:
random binary (0.5 / 0.7) disks at phi = 0.88, frictionless FIRE to a jammed
state, then mu = 0.5 with histories set to random fractions of t* (so the
Coulomb branches are all exercised). Machines here are shared and noisy:
compare the ratios, measured in one run, rather than absolute times.

The timing hooks (Core._time_forces, Core._time_stiffness) are compiled only
with the cargo feature "bench"; build the extension with it first:

    pip install -e . --config-settings=build-args="--features bench"
    # or: maturin develop --release --features bench
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

from common import parser, print_rows

HERE = os.path.dirname(os.path.abspath(__file__))


def jammed_packing(n: int, seed: int = 0):
    import granstab as gs

    rng = np.random.default_rng(seed)
    r = np.where(np.arange(n) % 2 == 0, 0.5, 0.7)
    side = gs.prepare.box_side(r, 0.88)
    xy = rng.uniform(0, side, (n, 2))
    order = gs.prepare.spatial_order(xy, side)
    xy, r = xy[order], r[order]
    p = gs.Packing(xy, r, side, gamma=0.1, model=gs.Model(mu=0.0))
    # a jammed contact network is what matters for timing, not 1e-13 equilibrium
    p.relax("fire", tol=1e-6, max_iter=3000 if n < 500_000 else 1500, check=False)
    c = p.contact_table()
    tau = rng.uniform(-1.2, 1.2, c["i"].size) * (0.5 * 3.5 * c["delta"])  # t* = mu kn/kt delta
    return gs.Packing(p.positions, p.radii, side, gamma=0.1, model=gs.Model(mu=0.5), contacts=(c["i"], c["j"], tau))


def best_of(fn, repeats: int = 5) -> float:
    return min(fn() for _ in range(repeats))


def measure(n: int, lammps: bool, steps: int) -> dict:
    """All timings of one N. Machines here are shared: every figure is the
    best of several runs, and granstab is timed before and after LAMMPS
    (the best of both counts), so that a slow spell does not decide a ratio."""
    import granstab as gs

    t0 = time.perf_counter()
    base = jammed_packing(n)
    out = dict(n=n, prepare_s=time.perf_counter() - t0, contacts=int(base.contacts[0].size))
    reps = max(1, int(2e6 // n))
    packings = {
        t: gs.Packing(
            base.positions, base.radii, base.box_side, base.gamma, base.model, contacts=base.contacts, threads=t
        )
        for t in (1, 2)
    }
    dt = packings[1].default_dt()
    nsteps = max(steps, reps)

    def time_granstab():
        for threads, p in packings.items():

            def verlet():
                t = time.perf_counter()
                p.run(nsteps, dt)
                return (time.perf_counter() - t) / nsteps

            for key, seconds in (
                (f"force_ns_t{threads}", best_of(lambda: p._core._time_forces(reps))),
                (f"verlet_ns_t{threads}", best_of(verlet)),
            ):
                out[key] = min(out.get(key, np.inf), 1e9 * seconds / n)
        k = best_of(lambda: packings[1]._core._time_stiffness(max(1, reps // 4)))
        out["stiffness_ns_t1"] = min(out.get("stiffness_ns_t1", np.inf), 1e9 * k / n)

    time_granstab()
    out["granstab_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if lammps:
        sys.path.insert(0, HERE)
        import lammps_peer

        if lammps_peer.lammps_available():
            lsteps = max(50, min(1000, int(2e7 // n)))
            for style in lammps_peer.STYLES:
                for threads in (1, 2):
                    r = lammps_peer.time_lammps(
                        base.positions,
                        base.radii,
                        base.box_side,
                        base.gamma,
                        style,
                        nsteps=lsteps,
                        dt=dt,
                        threads=threads,
                        mu=0.5,
                        skin=base.skin,
                        repeats=3,
                    )
                    out[f"lammps_{style}_ns_t{threads}"] = r["ns_per_particle_step"]
                    out["lammps_contacts"] = r["ncontacts"]
                    out["lammps_version"] = r.get("lammps_version")
            time_granstab()
        else:
            out["lammps"] = "not importable"
    return out


def table(rows: list[dict]) -> str:
    cols = [
        ("N", "n", "{:>9.0e}"),
        ("contacts", "contacts", "{:>9d}"),
        ("force t1", "force_ns_t1", "{:>9.1f}"),
        ("force t2", "force_ns_t2", "{:>9.1f}"),
        ("verlet t1", "verlet_ns_t1", "{:>9.1f}"),
        ("verlet t2", "verlet_ns_t2", "{:>9.1f}"),
        ("K t1", "stiffness_ns_t1", "{:>9.1f}"),
        ("K/force", None, "{:>9.2f}"),
        ("RSS MB", "granstab_peak_rss_mb", "{:>9.0f}"),
    ]
    lines = [
        "ns per particle (best of 5, before and after LAMMPS); K/force = K assembly over one force evaluation",
        " ".join(f"{c[0]:>9}" for c in cols),
    ]
    for r in rows:
        vals = []
        for _, key, fmt in cols:
            v = r["stiffness_ns_t1"] / r["force_ns_t1"] if key is None else r.get(key)
            vals.append(fmt.format(v) if v is not None else f"{'-':>9}")
        lines.append(" ".join(vals))
    if any("lammps_granular_ns_t1" in r for r in rows):
        lines += [
            "",
            "LAMMPS, ns per particle-step (same particles and contacts), and ratio LAMMPS / granstab Verlet",
            f"{'N':>9} {'granular t1':>12} {'hist t1':>9} {'granular t2':>12} {'hist t2':>9} "
            f"{'x gran t1':>10} {'x hist t1':>10} {'x hist t2':>10}",
        ]
        for r in rows:
            if "lammps_granular_ns_t1" not in r:
                continue
            g1, h1 = r["lammps_granular_ns_t1"], r["lammps_gran/hertz/history_ns_t1"]
            g2, h2 = r["lammps_granular_ns_t2"], r["lammps_gran/hertz/history_ns_t2"]
            lines.append(
                f"{r['n']:>9.0e} {g1:>12.1f} {h1:>9.1f} {g2:>12.1f} {h2:>9.1f} "
                f"{g1 / r['verlet_ns_t1']:>10.2f} {h1 / r['verlet_ns_t1']:>10.2f} {h2 / r['verlet_ns_t2']:>10.2f}"
            )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = parser(__doc__, sizes=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--no-lammps", action="store_true", help="skip the LAMMPS peer")
    ap.add_argument("--steps", type=int, default=20, help="minimum Verlet steps per timing")
    ap.add_argument("--json", help="also write the raw figures to this file")
    ap.add_argument("--single", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    from granstab import _core

    if not hasattr(_core.Core, "_time_forces"):
        ap.error(
            'this build has no timing hooks: rebuild with pip install -e . --config-settings=build-args="--features bench"'
        )
    if args.single:
        print(json.dumps(measure(args.single, not args.no_lammps, args.steps)))
        return 0
    rows = []
    for n in args.sizes:
        cmd = [sys.executable, __file__, "--single", str(n), "--steps", str(args.steps)]
        if args.no_lammps:
            cmd.append("--no-lammps")
        print(f"# N = {n:.0e} ...", file=sys.stderr, flush=True)
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            print(res.stderr, file=sys.stderr)
            return res.returncode
        rows.append(json.loads(res.stdout.strip().splitlines()[-1]))
        print(table(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    print_rows(rows, table, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
