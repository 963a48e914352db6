"""Banded census: the lowest 3000 eigenvalues of D at 3N = 3e4 by spectrum slicing.

    python benchmarks/bench_slicing.py                  # N = 1e4 slicing against a dense eigvals at N = 1e3
    python benchmarks/bench_slicing.py --n 2000 --k 600 --dense-n 500   # a quick look

1. scipy.linalg.eigvals of the reduced D of an N = --dense-n packing (the peer:
   what a user would otherwise run, at a tenth of the size), before and after
   the rest (the load of a shared machine drifts); wall and CPU seconds;
2. lowest_by_slicing: the --k lowest eigenvalues of an N = --n packing, with
   the determinant-sign parity checks, the number of complex pairs found and
   the profile (factorizations, solves, orthogonalization, shifts, k per shift);
3. an independent check: ARPACK (eigs_near, k = 50) at two shifts inside the
   covered range finds nothing the slicing missed;
4. the next AQS state (shear 1e-4, FIRE to 1e-12): the same k lowest cold and
   warm-started from the first state's plan (its shifts and radii).

Packings: random_packing(N, phi = 0.88, seed = 1, Model(mu = 10)), STEPS AQS
steps of 1e-4 relaxed by FIRE to 1e-10 (so that pairs exist), cached in
benchmarks/results/slicing/ (gitignored). One BLAS thread. The machine is
shared and noisy: compare the ratios measured in one run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

import granstab as gs
from common import RESULTS as ALL_RESULTS
from common import load_packing, save_packing
from granstab import spectrum as S
from granstab.spectrum.result import _sorted
from granstab.spectrum.slicing import lowest_by_slicing

RESULTS = os.path.join(ALL_RESULTS, "slicing")
MU = 10.0
STEPS = 5
DGAMMA = 1e-4
PREP_TOL = 1e-10
NEXT_TOL = 1e-12


def state(n: int, which: int = 0, log=print) -> gs.Packing:
    """The benchmark's packing of n disks: which = 0 after STEPS AQS steps,
    which = 1 one more step (DGAMMA, FIRE to NEXT_TOL) later. Cached."""
    path = os.path.join(RESULTS, f"state{n}_{which}.npz")
    cached = load_packing(path, gs.Model(mu=MU))
    if cached is not None:
        return cached
    t = time.perf_counter()
    if which == 0:
        p = gs.random_packing(n, phi=0.88, seed=1, model=gs.Model(mu=MU), tol=PREP_TOL)
        for _ in range(STEPS):
            p.shear(DGAMMA)
            p.relax("fire", tol=PREP_TOL)
    else:
        p = state(n, 0, log)
        p.shear(DGAMMA)
        p.relax("fire", tol=NEXT_TOL)
    save_packing(path, p)
    log(f"# prepared N = {n} state {which} in {time.perf_counter() - t:.0f} s (max|f| = {p.max_force():.1e})")
    return p


def dense_eigvals(n: int) -> dict:
    """The peer: scipy.linalg.eigvals of the reduced D of the n-disk state."""
    import scipy.linalg as sla

    prob = S.StabilityProblem.of(state(n, 0))
    D = (prob.reduced.K.multiply(1.0 / prob.reduced.mass[:, None])).toarray()
    t, c = time.perf_counter(), time.process_time()
    lam = sla.eigvals(D)
    seconds, cpu = time.perf_counter() - t, time.process_time() - c
    return dict(n=n, dim=D.shape[0], seconds=seconds, cpu=cpu, pairs=int(np.sum(lam.imag > prob.threshold())))


def summary(prob, res, seconds: float, cpu: float) -> dict:
    """What one lowest_by_slicing run found and what it cost."""
    info = res.info
    checks = info["parity"]
    lam = res.eigenvalues
    return dict(
        seconds=seconds,
        cpu=cpu,
        complete=res.complete,
        found=int(lam.size),
        pairs=int(np.sum(lam.imag > prob.threshold(accuracy=1e-12))),
        top=float(lam.real.max()),
        slices=info["slices"],
        runs=info["runs"],
        repaired=info["repaired"],
        per_shift=sorted(set(int(m) for m in info["per_shift"])),
        solves=info["solves"],
        restarts=info["restarts"],
        factor_s=info["factor_s"],
        floor_s=info["floor_s"],
        solve_s=info["solve_s"],
        other_s=info["other_s"],
        checks=len(checks),
        checks_ok=sum(c["ok"] is True for c in checks),
        checks_inconclusive=sum(c["ok"] is None for c in checks),
        checks_failed=sum(c["ok"] is False for c in checks),
        floor=info["floor"],
        heights_ok=info["heights_ok"],
        overlap_mismatches=info["overlap_mismatches"],
    )


def run_lowest(prob, k: int, per_shift, log, plan=None, alpha_max=None):
    t0, c0 = time.perf_counter(), time.process_time()

    def progress(s):
        log(
            f"    {time.perf_counter() - t0:7.1f} s  sigma {s.sigma:.5f}  r {s.radius:.5f}  found {s.lam.size}  "
            f"solves {s.solves}  restarts {s.restarts}  {s.seconds:.1f} s"
        )

    extra = {} if alpha_max is None else dict(alpha_max=alpha_max)
    res = lowest_by_slicing(prob, k, per_shift=per_shift, plan=plan, progress=progress, **extra)
    return res, summary(prob, res, time.perf_counter() - t0, time.process_time() - c0)


def independent_check(prob, lam: np.ndarray, shifts=(0.03, 0.07), k: int = 50) -> list:
    """ARPACK (eigs_near: SuperLU MMD, its own start vectors) at a few shifts:
    the largest distance from each of its eigenvalues inside the covered range
    to the nearest of lowest_by_slicing's (0 when every one is there)."""
    out = []
    top = float(lam.real.max())
    for sigma in shifts:
        if sigma >= top:
            continue
        ref = S.eigs_near(prob, None, sigma, k=k, tol=1e-12).eigenvalues
        ref = ref[(ref.real > 1e-9) & (ref.real < top)]
        d = np.abs(ref[:, None] - lam[None, :]).min(axis=1)
        out.append(dict(sigma=sigma, compared=int(ref.size), max_distance=float(d.max()) if d.size else 0.0))
    return out


def _row(name: str, s: dict, dense: dict) -> str:
    return (
        f"{name:<22} {s['seconds']:8.1f} {s['seconds'] / dense['seconds']:7.1f} {s['cpu'] / dense['cpu']:6.1f} "
        f"{s['slices']:4d}/{s['runs']:<4d} "
        f"{s['solves']:6d} {s['factor_s']:7.1f} {s['solve_s']:7.1f} {s['other_s']:7.1f} "
        f"{s['checks_ok']:3d}/{s['checks']:<3d} {s['checks_failed']:3d} {s['floor']['proven']!s:>5} "
        f"{s['pairs']:5d} {s['complete']!s:>5}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="disks of the sliced packing")
    ap.add_argument("--k", type=int, default=3000, help="lowest eigenvalues wanted")
    ap.add_argument("--dense-n", type=int, default=1000, help="disks of the dense peer")
    ap.add_argument("--per-shift", type=int, default=None, help="eigenvalues per shift (default: the solver's)")
    ap.add_argument("--no-warm", action="store_true", help="skip the second state (cold and warm)")
    ap.add_argument(
        "--alpha-max",
        type=float,
        default=None,
        help="also state 0 with discs trusted up to this fraction of their radius",
    )
    args = ap.parse_args(argv)
    lines = []

    def log(msg):
        print(msg, flush=True)
        lines.append(msg)

    dense = dense_eigvals(args.dense_n)
    log(
        f"# dense scipy.linalg.eigvals, N = {args.dense_n} (reduced dim {dense['dim']}): {dense['seconds']:.1f} s "
        f"(cpu {dense['cpu']:.1f} s), {dense['pairs']} pairs"
    )
    out = dict(dense=dense, n=args.n, k=args.k)
    prob0 = S.StabilityProblem.of(state(args.n, 0, log))
    log(f"# lowest {args.k} of N = {args.n} (reduced dim {prob0.n_reduced}), state 0")
    res0, out["cold0"] = run_lowest(prob0, args.k, args.per_shift, log)
    np.save(os.path.join(RESULTS, f"lowest{args.n}_{args.k}.npy"), res0.eigenvalues)
    out["arpack_check"] = independent_check(prob0, res0.eigenvalues)
    for c in out["arpack_check"]:
        log(
            f"# ARPACK k = 50 at sigma = {c['sigma']}: {c['compared']} eigenvalues, each within "
            f"{c['max_distance']:.1e} of one found by slicing"
        )
    rows = [("state 0 cold", out["cold0"])]
    if args.alpha_max is not None:
        log(f"# state 0, discs trusted up to {args.alpha_max} of their radius")
        resa, out["alpha0"] = run_lowest(prob0, args.k, args.per_shift, log, alpha_max=args.alpha_max)
        out["alpha_vs_cold_max_diff"] = float(np.abs(_sorted(resa.eigenvalues) - _sorted(res0.eigenvalues)).max())
        rows.append((f"state 0 alpha {args.alpha_max}", out["alpha0"]))
    if not args.no_warm:
        prob1 = S.StabilityProblem.of(state(args.n, 1, log))
        log("# state 1 (one more AQS step), cold")
        res1, out["cold1"] = run_lowest(prob1, args.k, args.per_shift, log)
        log("# state 1, warm: the plan of state 0")
        resw, out["warm1"] = run_lowest(prob1, args.k, args.per_shift, log, plan=res0.info)
        d = (
            np.abs(_sorted(res1.eigenvalues) - _sorted(resw.eigenvalues)).max()
            if res1.eigenvalues.size == resw.eigenvalues.size
            else np.inf
        )
        out["warm_vs_cold_max_diff"] = float(d)
        rows += [("state 1 cold", out["cold1"]), ("state 1 warm (plan 0)", out["warm1"])]
    log("")
    after = dense_eigvals(args.dense_n)  # the machine's load drifts: the peer before and after
    out["dense_after"] = after
    dense = dict(seconds=0.5 * (dense["seconds"] + after["seconds"]), cpu=0.5 * (dense["cpu"] + after["cpu"]))
    log(
        f"lowest {args.k} eigenvalues at N = {args.n} (3N = {3 * args.n}) against one dense eigvals at "
        f"N = {args.dense_n} ({out['dense']['seconds']:.1f} s before, {after['seconds']:.1f} s after; cpu "
        f"{out['dense']['cpu']:.1f} s, {after['cpu']:.1f} s); ratios to the means; 1 BLAS thread"
    )
    log(
        "run                     total s  x dense  x cpu slices/runs solves factor  solves  orth+  parity  bad floor "
        "pairs complete"
    )
    for name, s in rows:
        log(_row(name, s, dense))
    if "alpha_vs_cold_max_diff" in out:
        log(f"alpha_max vs default, state 0: max |difference| = {out['alpha_vs_cold_max_diff']:.1e}")
    if "warm_vs_cold_max_diff" in out:
        log(f"warm vs cold, state 1: max |lambda_warm - lambda_cold| = {out['warm_vs_cold_max_diff']:.1e}")
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "bench_slicing.json"), "w") as f:
        json.dump(out, f, indent=1, default=float)
    with open(os.path.join(RESULTS, "bench_slicing.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
