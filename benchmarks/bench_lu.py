"""Sparse LU of A = K - sigma M on jammed packings: faer (granstab.linalg,
each ordering) against scipy's SuperLU (COLAMD, MMD_AT_PLUS_A, and
MMD_AT_PLUS_A in SuperLU's symmetric mode) and SuperLU with a METIS nested
dissection order and static pivots (granstab.linalg orderings "metis" on the
graph of particles, "metis-dofs" on the graph of DOFs; the time includes
the ordering and the probe), factor + one solve, best of 3.

    python benchmarks/bench_lu.py                      # N = 1e3, 1e4, 1e5 (3N = 3e3 .. 3e5)
    python benchmarks/bench_lu.py --sizes 1000 10000   # a quick look

Packings: random binary disks at phi = 0.88 (as granstab.random_packing),
frictionless FIRE, then mu = 0.5, one shear step of 1e-3 and FIRE again, each
FIRE to max|f| < tol = 1e-8 or --max-iter iterations (the contact network is
what matters for the LU, not 1e-13 equilibrium); sigma = 1e-3. Each matrix is prepared once and cached (--cache); each case
then runs in its own subprocess, so its peak RSS is its own. A case is
repeated while it has taken less than --budget seconds, at most 3 times.
SuperLU COLAMD is skipped above --colamd-max rows (default 3e4): at 3N = 3e5
its factors take about 4.4 GB and over 100 s. Machines here are shared and
noisy: compare the ratios, measured in one run, rather than absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from common import parser, print_rows

SIGMA = 1e-3
# (label, method, ordering); "sym" = SuperLU symmetric mode, no row pivoting preference
CASES = [
    ("faer colamd", "faer", "colamd"),
    ("faer amd", "faer", "amd"),
    ("superlu COLAMD", "superlu", "COLAMD"),
    ("superlu MMD_AT_PLUS_A", "superlu", "MMD_AT_PLUS_A"),
    ("superlu MMD_AT_PLUS_A sym", "superlu-sym", "MMD_AT_PLUS_A"),
    ("superlu metis", "superlu", "metis"),
    ("superlu metis-dofs", "superlu", "metis-dofs"),
]


def matrix_path(cache: str, n: int) -> str:
    return os.path.join(cache, f"k_minus_sigma_m_{n}.npz")


def prepare(n: int, tol: float, max_iter: int, path: str) -> dict:
    import scipy.sparse as sp

    import granstab as gs

    t0 = time.perf_counter()
    rng = np.random.default_rng(1)
    r = np.where(np.arange(n) % 2 == 0, 0.5, 0.7)
    side = gs.prepare.box_side(r, 0.88)
    xy = rng.uniform(0.0, side, (n, 2))
    order = gs.prepare.spatial_order(xy, side)
    p = gs.Packing(xy[order], r[order], side, model=gs.Model(mu=0.0), threads=2)
    # a jammed contact network is what the LU sees; equilibrium to 1e-13 is not needed
    first = p.relax("fire", tol=tol, max_iter=max_iter, check=False)
    p = p.with_model(gs.Model())
    p.shear(1e-3)
    second = p.relax("fire", tol=tol, max_iter=max_iter, check=False)
    K = p.stiffness_matrix()
    m = gs.spectrum.mass_vector(p)
    A = (K - SIGMA * sp.diags(m)).tocsr()
    A.sort_indices()
    np.savez(path, data=A.data, indices=A.indices, indptr=A.indptr, n=A.shape[0])
    return dict(
        n=n,
        prepare_s=time.perf_counter() - t0,
        max_force=[first.max_force, second.max_force],
        contacts=int(p.contacts[0].size),
    )


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS")) / 1024


def run_case(path: str, method: str, ordering: str, budget: float) -> dict:
    import scipy.sparse as sp
    import scipy.sparse.linalg as sla

    from granstab.linalg import factorize

    z = np.load(path)
    A = sp.csr_matrix((z["data"], z["indices"], z["indptr"]), shape=(int(z["n"]),) * 2)
    Acsc = A.tocsc()
    b = np.random.default_rng(0).standard_normal(A.shape[0])
    base = rss_mb()
    best = dict(factor_s=np.inf, solve_s=np.inf)
    start = time.perf_counter()
    for _ in range(3):
        t0 = time.perf_counter()
        if method == "superlu-sym":
            fact = sla.splu(Acsc, permc_spec=ordering, diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
            nnz, exact = fact.L.nnz + fact.U.nnz, True
        else:
            fact = factorize(A, method, ordering)
            nnz, exact = fact.nnz, fact.nnz_exact
        t1 = time.perf_counter()
        x = fact.solve(b)
        t2 = time.perf_counter()
        best = dict(factor_s=min(best["factor_s"], t1 - t0), solve_s=min(best["solve_s"], t2 - t1))
        del fact  # free the factors before the next repeat, so the peak RSS is one factorization's
        if time.perf_counter() - start > budget:
            break
    resid = np.max(np.abs(A @ x - b)) / (sla.norm(A, np.inf) * np.max(np.abs(x)))
    return dict(
        best,
        nnz=int(nnz),
        resid=float(resid),
        base_rss_mb=base,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        nnz_exact=bool(exact),
    )


def table(rows: list[dict]) -> str:
    lines = [
        f"A = K - {SIGMA:g} M, 3N x 3N; factor + one solve, best of up to 3; ratio = time / faer colamd's;",
        "RSS = peak RSS of the case's process less its RSS before factoring; nnz* = faer's supernodal upper bound",
        f"{'3N':>7} {'nnz(A)':>9} {'case':<26} {'factor s':>9} {'solve s':>8} {'total s':>8} {'ratio':>6} "
        f"{'nnz(L+U)':>11} {'fill':>6} {'RSS MB':>7} {'resid':>8}",
    ]
    for r in rows:
        ref = next((c for c in r["cases"] if c["label"] == "faer colamd" and "factor_s" in c), None)
        for c in r["cases"]:
            head = f"{r['dofs']:>7.0e} {r['nnz']:>9d} {c['label']:<26}"
            if "factor_s" not in c:
                lines.append(f"{head} {c.get('skipped', 'failed')}")
                continue
            total = c["factor_s"] + c["solve_s"]
            ratio = total / (ref["factor_s"] + ref["solve_s"]) if ref else float("nan")
            star = "" if c["nnz_exact"] else "*"
            lines.append(
                f"{head} {c['factor_s']:>9.3f} {c['solve_s']:>8.4f} {total:>8.3f} {ratio:>6.2f} "
                f"{c['nnz']:>10d}{star:1} {c['nnz'] / r['nnz']:>6.1f} {c['peak_rss_mb'] - c['base_rss_mb']:>7.0f} "
                f"{c['resid']:>8.1e}"
            )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = parser(__doc__, sizes=[1000, 10_000, 100_000])
    ap.add_argument("--tol", type=float, default=1e-8, help="FIRE tolerance of the preparation")
    ap.add_argument("--max-iter", type=int, default=20_000, help="FIRE iterations of the preparation, per relaxation")
    ap.add_argument(
        "--cache",
        default=os.path.join(tempfile.gettempdir(), "granstab_bench_lu"),
        help="folder of the prepared matrices (reused when present)",
    )
    ap.add_argument("--colamd-max", type=int, default=30_000, help="largest 3N for SuperLU COLAMD")
    ap.add_argument("--budget", type=float, default=60.0, help="seconds after which a case stops repeating")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds before a case is abandoned")
    ap.add_argument("--json", help="also write the raw figures to this file")
    ap.add_argument("--prepare", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--case", nargs=3, metavar=("N", "METHOD", "ORDERING"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.prepare:
        print(
            json.dumps(prepare(args.prepare, args.tol, args.max_iter, matrix_path(args.cache, args.prepare))),
            file=sys.stderr,
        )
        return 0
    if args.case:
        n, method, ordering = args.case
        print(json.dumps(run_case(matrix_path(args.cache, int(n)), method, ordering, args.budget)))
        return 0
    os.makedirs(args.cache, exist_ok=True)
    rows = []
    for n in args.sizes:
        path = matrix_path(args.cache, n)
        if not os.path.exists(path):
            print(f"# preparing N = {n:.0e} ...", file=sys.stderr, flush=True)
            subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--prepare",
                    str(n),
                    "--tol",
                    str(args.tol),
                    "--max-iter",
                    str(args.max_iter),
                    "--cache",
                    args.cache,
                ],
                check=True,
            )
        z = np.load(path)
        row = dict(n=n, dofs=int(z["n"]), nnz=int(z["indptr"][-1]), cases=[])
        for label, method, ordering in CASES:
            case = dict(label=label)
            if method == "superlu" and ordering == "COLAMD" and row["dofs"] > args.colamd_max:
                case["skipped"] = f"skipped: 3N > {args.colamd_max} (about 4.4 GB and > 100 s at 3N = 3e5)"
            else:
                print(f"# 3N = {row['dofs']:.0e}: {label} ...", file=sys.stderr, flush=True)
                cmd = [
                    sys.executable,
                    __file__,
                    "--case",
                    str(n),
                    method,
                    ordering,
                    "--cache",
                    args.cache,
                    "--budget",
                    str(args.budget),
                ]
                try:
                    res = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
                    if res.returncode == 0:
                        case.update(json.loads(res.stdout.strip().splitlines()[-1]))
                    else:
                        case["skipped"] = "failed: " + (res.stderr.strip().splitlines() or ["?"])[-1][:80]
                except subprocess.TimeoutExpired:
                    case["skipped"] = f"abandoned after {args.timeout:.0f} s"
            row["cases"].append(case)
        rows.append(row)
        print(table([row]), file=sys.stderr, flush=True)
    print_rows(rows, table, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
