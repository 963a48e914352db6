"""Cost of one AQS step, split into shear, relaxation, assembly of K and the
complex-pair census, for each relaxation method and system size; and the
strain error of gamma_c found by bracketing against uniform fine steps.

    python benchmarks/bench_aqs.py                 # N = 500, 2000, 1e4, 1e5
    python benchmarks/bench_aqs.py --sizes 500 2000 --skip-bracket

Every figure is one run on a shared, noisy 2-core machine (best of `--repeat`
for the step timings). The reference cost of goal (a) is one dense LAPACK
eigenvalue solve of the same D, timed in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import scipy.linalg as sla

import granstab as gs
from common import RESULTS, load_packing, save_packing
from granstab.aqs import Protocol, step_census
from granstab.bracketing import bracket_event

CENSUS_FOR_SIZE = {500: "dense", 2000: "dense", 10_000: "shift-invert", 100_000: "shift-invert"}


def prepared(n: int, mu: float, seed: int = 1):
    """A jammed packing after five AQS steps of 1e-4 (histories non-zero),
    cached in benchmarks/results/."""
    path = os.path.join(RESULTS, f"aqs_packing_{n}_{mu}_{seed}.npz")
    model = gs.Model(mu=mu)
    cached = load_packing(path, model)
    if cached is not None:
        return cached
    t = time.perf_counter()
    p = gs.random_packing(n, phi=0.88, seed=seed, model=model, tol=5e-14 if n <= 10_000 else 1e-10)
    for _ in range(5):
        p.shear(1e-4)
        p.relax("fire", tol=5e-14 if n <= 10_000 else 1e-12, max_iter=10_000_000)
    save_packing(path, p)
    print(f"  prepared N = {n} in {time.perf_counter() - t:.1f} s")
    return p


def time_step(p0, method: str, census: str, k: int, repeat: int):
    best = None
    for _ in range(repeat):
        p = p0.copy()
        t0 = time.perf_counter()
        p.shear(1e-5)
        t1 = time.perf_counter()
        r = p.relax(method, tol=5e-14, max_iter=50_000_000)
        t2 = time.perf_counter()
        c = step_census(p, Protocol(spectrum=census, k=k, dgamma=1e-5, gamma_max=1e-5))
        row = {
            "shear": t1 - t0,
            "relax": t2 - t1,
            "assembly": c.seconds_assembly,
            "census": c.seconds_spectrum,
            "iterations": r.iterations,
            "residual": r.max_force,
            "pairs": int(c.pairs.size),
        }
        row["total"] = row["shear"] + row["relax"] + row["assembly"] + row["census"]
        if best is None or row["total"] < best["total"]:
            best = row
    return best


def dense_reference(p) -> float:
    d = p.dynamical_matrix().toarray()
    t = time.perf_counter()
    sla.eigvals(d, check_finite=False, overwrite_a=True)
    return time.perf_counter() - t


def bench_steps(sizes, methods, repeat, mu):
    rows = []
    for n in sizes:
        p = prepared(n, mu)
        census = CENSUS_FOR_SIZE.get(n, "shift-invert" if n > 3000 else "dense")
        k = 50 if census == "shift-invert" else 20
        ref = dense_reference(p) if n <= 2000 else float("nan")
        for method in methods:
            if method == "damped" and n >= 100_000:
                print(f"  N = {n} damped: skipped (~1e5 steps of 1e5 particles; use newton = damped to 1e-9 + Newton)")
                continue
            row = time_step(p, method, census, k, repeat if n <= 2000 else 1)
            row.update(n=n, method=method, census_method=census, dense_eigvals=ref)
            rows.append(row)
            ratio = row["total"] / ref if np.isfinite(ref) else float("nan")
            print(
                f"  N = {n:6d} {method:6s} {census:12s} shear {row['shear']:.2e}  relax {row['relax']:8.3f} s "
                f"({row['iterations']} it)  assembly {row['assembly']:.3f}  census {row['census']:8.3f}  "
                f"total {row['total']:8.3f} s  / dense eigvals {ref:.3f} s = {ratio:.2f}  pairs {row['pairs']}",
                flush=True,
            )
    return rows


def bench_bracketing(n: int, mu: float, coarse: float = 1e-4, fine: float = 1e-6, max_steps: int = 200):
    """Find the first birth with coarse steps, bracket it, then redo that step
    with uniform fine steps (each relaxed and probed) and compare gamma_c."""
    p = prepared(n, mu)
    proto = Protocol(dgamma=coarse, gamma_max=1.0, spectrum="dense" if n <= 2000 else "shift-invert")
    relax = lambda q: q.relax("fire", tol=5e-14)
    from granstab.bracketing import probe_pair
    from granstab.tracking import PairTracker

    tr = PairTracker()
    c = step_census(p, proto)
    tr.apply(tr.match(c.pairs, c.vectors), c.pairs, c.vectors, [0.0] * c.pairs.size)
    for _step in range(max_steps):
        before = p.copy()
        p.shear(coarse)
        relax(p)
        c = step_census(p, proto)
        m = tr.match(c.pairs, c.vectors)
        if m.born:
            idx = m.born[0]
            t = time.perf_counter()
            b = bracket_event(before, p.gamma, proto.bracket_precision, relax, c.pairs[idx], c.vectors[idx], birth=True)
            lo, hi, probes = b.lo, b.hi, b.probes
            t_bracket = time.perf_counter() - t
            gc = 0.5 * (lo + hi)
            # uniform fine steps over the same coarse step
            q = before.copy()
            t = time.perf_counter()
            lam_ref, u_ref = c.pairs[idx], c.vectors[idx]
            g_fine = float("nan")
            for _ in range(int(round(coarse / fine))):
                q.shear(fine)
                relax(q)
                pr, u_ref = probe_pair(q, lam_ref, u_ref)
                lam_ref = pr.lam
                if pr.complex_:
                    g_fine = q.gamma
                    break
            t_fine = time.perf_counter() - t
            out = {
                "n": n,
                "mu": mu,
                "coarse": coarse,
                "fine": fine,
                "gamma_c_bracket": gc,
                "bracket_width": hi - lo,
                "probes": len(probes),
                "t_bracket": t_bracket,
                "gamma_c_fine": g_fine,
                "t_fine": t_fine,
                "difference": gc - g_fine,
            }
            print(
                f"  N = {n} mu = {mu}: birth in step ({before.gamma:.6f}, {p.gamma:.6f}]; bracketing: gamma_c = {gc:.9f} "
                f"+- {(hi - lo) / 2:.1e} ({len(probes)} probes, {t_bracket:.2f} s); uniform steps of {fine:g}: first "
                f"complex at {g_fine:.9f} ({t_fine:.2f} s); difference {gc - g_fine:+.2e} (the fine grid resolves "
                f"{fine:g})",
                flush=True,
            )
            return out
        tr.apply(m, c.pairs, c.vectors, [p.gamma] * c.pairs.size)
    print(f"  N = {n}: no birth within {max_steps} steps")
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 10_000, 100_000])
    ap.add_argument("--methods", nargs="+", default=["fire", "damped", "newton"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--mu", type=float, default=10.0)
    ap.add_argument("--skip-bracket", action="store_true")
    args = ap.parse_args()
    print("# one AQS step (dgamma = 1e-5, relax to 5e-14, census) by size and relaxation")
    rows = bench_steps(args.sizes, args.methods, args.repeat, args.mu)
    brackets = []
    if not args.skip_bracket:
        print("# gamma_c by bracketing vs uniform fine steps")
        for n, mu in ((64, 10.0), (500, 10.0), (500, 0.5)):
            b = bench_bracketing(n, mu)
            if b:
                brackets.append(b)
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "bench_aqs.json"), "w") as f:
        json.dump({"steps": rows, "bracketing": brackets}, f, indent=1, default=float)


if __name__ == "__main__":
    main()
