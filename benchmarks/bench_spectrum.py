"""Spectrum of D: dense LAPACK against spectrum slicing and shift-invert.

    python benchmarks/bench_spectrum.py                       # everything (about an hour)
    python benchmarks/bench_spectrum.py --dense 500 1000 --slice 1000 --big 0 --near 0   # a quick look

1. dense eigenvalues (scipy.linalg.eigvals of the reduced D) at the --dense sizes;
2. slice_spectrum of the whole spectrum at the --slice sizes, checked against
   dense where dense was measured (every eigenvalue matched one-to-one, the
   same complex pairs);
3. slice_spectrum at --big (N = 1e4, 3N = 3e4) against the dense time
   EXTRAPOLATED cubically from the largest measured dense size;
4. eigs_near: the 50 eigenvalues nearest a shift in the bulk of the spectrum
   (the median of diag D) at --near (N = 1e5).

Packings: random_packing(N, phi = 0.88, seed = 1), then AQS steps of 2e-3
(three; one of 1e-3 at N >= 1e5) relaxed by FIRE to a tolerance that grows
with N (1e-12 up to N = 2000, 1e-10 at 1e4, 1e-9 at 1e5, preparation time
matters there). They are cached in benchmarks/results/packings/ (gitignored).
BLAS runs on one thread. The machine is shared and noisy: compare the ratios
measured in one run. Results go to benchmarks/results/bench_spectrum.json and
.txt.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

import granstab as gs
from common import RESULTS, load_packing, parser, save_packing
from granstab import spectrum as S


def protocol(n: int):
    if n >= 100_000:
        return dict(tol=1e-9, steps=1, dgamma=1e-3)
    if n >= 5_000:
        return dict(tol=1e-10, steps=3, dgamma=2e-3)
    return dict(tol=1e-12, steps=3, dgamma=2e-3)


def packing(n: int, log=print) -> gs.Packing:
    path = os.path.join(RESULTS, "packings", f"p{n}.npz")
    cached = load_packing(path, gs.Model())
    if cached is not None:
        return cached
    pr = protocol(n)
    t = time.perf_counter()
    p = gs.random_packing(n, phi=0.88, seed=1, tol=pr["tol"])
    for _ in range(pr["steps"]):
        p.shear(pr["dgamma"])
        p.relax("fire", tol=pr["tol"])
    save_packing(path, p)
    log(f"# prepared N = {n} in {time.perf_counter() - t:.0f} s (max|f| = {p.max_force():.1e})")
    return p


def match(a: np.ndarray, b: np.ndarray) -> float:
    """Max distance of the optimal one-to-one matching (sorted by Re, then
    assignment within sliding windows, exact for well-separated lists)."""
    from scipy.optimize import linear_sum_assignment

    if a.size != b.size:
        return float("inf")
    if a.size <= 4000:
        cost = np.abs(a[:, None] - b[None, :])
        r, c = linear_sum_assignment(cost)
        return float(cost[r, c].max())
    a, b = a[np.argsort(a.real)], b[np.argsort(b.real)]
    worst, w = 0.0, 2000
    for i in range(0, a.size, w // 2):
        A, B = a[i : i + w], b[i : i + w]
        cost = np.abs(A[:, None] - B[None, :])
        r, c = linear_sum_assignment(cost)
        worst = max(worst, float(cost[r, c][: w // 2 + 1].max()))
    return worst


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def main(argv=None) -> int:
    ap = parser(__doc__)
    ap.add_argument("--dense", type=int, nargs="*", default=[500, 1000, 2000], help="N for dense eigenvalues")
    ap.add_argument("--slice", type=int, nargs="*", default=[1000], help="N for slicing checked against dense")
    ap.add_argument("--big", type=int, default=10_000, help="N for slicing against extrapolated dense (0: skip)")
    ap.add_argument("--near", type=int, default=100_000, help="N for the 50 nearest eigenvalues (0: skip)")
    ap.add_argument("--k", type=int, default=None, help="eigenvalues per slice (default: slice_spectrum's)")
    ap.add_argument(
        "--factorize",
        choices=["superlu", "faer"],
        default="superlu",
        help="sparse LU: linalg.superlu (default) or granstab.linalg.factorize(method='faer')",
    )
    ap.add_argument("--out", default=os.path.join(RESULTS, "bench_spectrum"))
    args = ap.parse_args(argv)
    os.makedirs(RESULTS, exist_ok=True)
    lines: list[str] = []

    def log(s=""):
        print(s, flush=True)
        lines.append(s)

    factorize = None
    if args.factorize == "faer":
        from granstab import linalg

        factorize = lambda A: linalg.factorize(A, method="faer")
    rows: dict = {"dense": {}, "slice": {}, "near": {}}
    dense_lam = {}
    log(f"# granstab spectrum benchmark (1 BLAS thread, LU: {args.factorize}; shared machine: read the ratios)")
    for n in sorted(set(args.dense)):
        p = packing(n, log)
        spec, t = timed(lambda: S.dense_spectrum(p))
        dense_lam[n] = spec
        rows["dense"][n] = dict(n=n, dim=3 * n, seconds=t, pairs=int(spec.pairs.size), threshold=spec.threshold)
        log(f"dense   N = {n:6d} 3N = {3 * n:6d}: {t:8.1f} s, {spec.pairs.size} pairs")
    # cubic extrapolation from the largest measured dense size
    ref_n = max(rows["dense"]) if rows["dense"] else None

    def dense_estimate(n):
        if ref_n is None:
            return float("nan")
        r = rows["dense"][ref_n]
        return r["seconds"] * (n / ref_n) ** 3

    def slice_row(n, check: bool):
        p = packing(n, log)
        done = []

        def progress(sl):
            done.append(sl)
            if len(done) % 20 == 0:
                print(
                    f"#   {len(done)} shifts, sigma = {sl.sigma:.4f}, radius {sl.radius:.2e}, "
                    f"{sum(x.seconds for x in done):.0f} s",
                    flush=True,
                )

        (spec, t) = timed(lambda: S.slice_spectrum(p, k=args.k, factorize=factorize, progress=progress))
        info = spec.info
        row = dict(
            n=n,
            dim=3 * n,
            seconds=t,
            slices=info["slices"],
            k=info["k"],
            solves=info["solves"],
            factor_s=info["factor_s"],
            solve_s=info["solve_s"],
            complete=spec.complete,
            found=info["found"],
            expected=info["expected"],
            pairs=int(spec.pairs.size),
            overlap_mismatches=info["overlap_mismatches"],
            repaired=info["repaired"],
            peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        )
        if check and n in dense_lam:
            d = dense_lam[n]
            row["dense_seconds"] = rows["dense"][n]["seconds"]
            row["max_mismatch"] = match(spec.eigenvalues, d.eigenvalues)
            dp, sp_ = d.pairs, spec.pairs
            row["dense_pairs"] = int(dp.size)
            row["pairs_mismatch"] = (
                float(np.abs(dp - sp_).max())
                if dp.size == sp_.size and dp.size
                else (0.0 if dp.size == sp_.size else float("inf"))
            )
            row["dense_extrapolated"] = False
        else:
            row["dense_seconds"] = dense_estimate(n)
            row["dense_extrapolated"] = True
        row["speedup"] = row["dense_seconds"] / t
        rows["slice"][n] = row
        log(
            f"slice   N = {n:6d} 3N = {3 * n:6d}: {t:8.1f} s ({info['slices']} shifts, k = {info['k']}, "
            f"{info['solves']} solves, LU {info['factor_s']:.0f} s), found {info['found']}/{info['expected']}, "
            f"{spec.pairs.size} pairs"
            + (
                f", max |lambda - dense| = {row['max_mismatch']:.1e}, pairs "
                f"{row['dense_pairs']} (max diff {row['pairs_mismatch']:.1e})"
                if "max_mismatch" in row
                else ""
            )
        )

    for n in args.slice:
        slice_row(n, check=True)
    if args.big:
        slice_row(args.big, check=False)
    if args.near:
        n = args.near
        p = packing(n, log)
        K, m = p.stiffness_matrix(), S.mass_vector(p)
        d = p.dynamical_matrix().diagonal()
        sigma = float(np.median(d[d != 0]))
        res, t = timed(lambda: S.eigs_near(K, m, sigma, k=50, factorize=factorize))
        D = p.dynamical_matrix()
        resid = float(np.abs(D @ res.vectors - res.vectors * res.eigenvalues).max())
        lam = res.eigenvalues
        rows["near"][n] = dict(
            n=n,
            dim=3 * n,
            sigma=sigma,
            seconds=t,
            k=50,
            max_residual=resid,
            radius=float(np.abs(lam - res.sigma).max()),
            pairs=int(
                np.sum(
                    lam.imag
                    > S.complex_threshold(
                        S._bounds(S._scaled(S.reduce_problem(K, m))[0])[0], p.max_force(), S._force_scale(p)
                    )
                )
            ),
            peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        )
        log(
            f"near    N = {n:6d} 3N = {3 * n:6d}: 50 nearest sigma = {sigma:.4f} in {t:.1f} s, "
            f"max ||D u - lambda u|| = {resid:.1e}"
        )

    log("")
    log("| N | 3N | dense s | slice s | speedup | shifts | k | found | pairs (slice/dense) | max mismatch |")
    log("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, r in rows["dense"].items():
        if n not in rows["slice"]:
            log(f"| {n} | {3 * n} | {r['seconds']:.1f} | - | - | - | - | - | -/{r['pairs']} | - |")
    for n, r in rows["slice"].items():
        ds = (
            f"{r['dense_seconds']:.0f} (extrapolated n^3 from N = {ref_n})"
            if r["dense_extrapolated"]
            else f"{r['dense_seconds']:.1f}"
        )
        mm = f"{r['max_mismatch']:.1e}" if "max_mismatch" in r else "-"
        dp = r.get("dense_pairs", "-")
        log(
            f"| {n} | {3 * n} | {ds} | {r['seconds']:.1f} | {r['speedup']:.1f}x | {r['slices']} | {r['k']} | "
            f"{r['found']}/{r['expected']} | {r['pairs']}/{dp} | {mm} |"
        )
    for n, r in rows["near"].items():
        log(
            f"| {n} | {3 * n} | - | eigs_near k=50: {r['seconds']:.1f} | goal < 60 s | - | 50 | - | "
            f"{r['pairs']} in the window | residual {r['max_residual']:.1e} |"
        )
    with open(args.out + ".json", "w") as fh:
        json.dump(rows, fh, indent=1, default=float)
    with open(args.out + ".txt", "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
