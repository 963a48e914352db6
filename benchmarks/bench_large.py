"""The k = 50 eigenvalues of D = M^-1 K nearest sigma = 0.3 at 3N = 3e4 and
3e5, in one run:

* "granstab": `scipy.sparse.linalg.eigs(D, k, sigma, OPinv=op, ncv, tol, v0)`
  with op = `granstab.linalg.shift_invert_operator(K, m, sigma,
  method="superlu", ordering="metis")` (SuperLU on a METIS nested-dissection
  order with static pivots) and the ARPACK settings of --ncv / --tol;
* "eigs_near": `granstab.spectrum.eigs_near(K, m, sigma, k)` as it stands
  (its own default factorization and ARPACK settings), for reference;
* "scipy": `scipy.sparse.linalg.eigs(D, k=50, sigma=0.3)` with its defaults
  (D as CSR: SuperLU with COLAMD and partial pivoting, ncv = 2k + 1, tol = 0).

    python benchmarks/bench_large.py                   # N = 1e4, 1e5 (3N = 3e4, 3e5)
    python benchmarks/bench_large.py --sizes 10000     # a quick look

Packings: `granstab.random_packing(N, phi=0.88, seed=1, tol=1e-9)` (the
contact network is what the LU sees; 1e-13 equilibrium is not needed), one
shear step of 1e-3 to load the friction, FIRE to max|f| < 1e-9; with
--max-iter every FIRE stops after that many iterations. The state is
cached in benchmarks/results/ (git-ignored) and reused. Each solver runs in a
subprocess of its own with one BLAS thread, so its peak RSS (ru_maxrss) is its
own. Times are CPU times of the case's process (time.process_time: one
thread, so they do not count the time other jobs of a shared machine take
from it) with the wall-clock total beside them. Operator applications are counted by wrapping the operator (for scipy,
the one its `eigs` builds; for eigs_near, the solves of its factorization,
probes included). A case still running after --timeout seconds is stopped and
reported as a lower bound. The eigenvalue lists are compared as sets: for
each eigenvalue of a list, the distance to the nearest of the other, relative
to |lambda|. Machines here are shared: read the ratios of one run.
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

SIGMA, K_EIG = 0.3, 50
NCV, TOL = 70, 1e-10
RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
SOLVERS = ("granstab", "scipy", "eigs_near", "census")


def state_path(n: int) -> str:
    return os.path.join(RESULTS, f"large_packing_{n}.npz")


def eig_path(n: int, solver: str) -> str:
    return os.path.join(RESULTS, f"large_eigs_{n}_{solver}.npy")


def prepare(n: int, max_iter: int | None) -> None:
    """random_packing(n, phi=0.88, seed=1) relaxed to 1e-9, one shear step of
    1e-3, FIRE again. With max_iter, each FIRE stops there: the same initial
    positions, the contact network of a nearly jammed state (at N = 1e5 the
    full relaxation from random positions takes about 25 CPU minutes)."""
    import granstab as gs

    t0 = time.perf_counter()
    if max_iter is None:
        p = gs.random_packing(n, phi=0.88, seed=1, tol=1e-9, threads=2)
    else:
        rng = np.random.default_rng(1)  # random_packing's positions
        r = np.where(np.arange(n) % 2 == 0, 0.5, 0.7)
        side = gs.prepare.box_side(r, 0.88)
        xy = rng.uniform(0.0, side, size=(n, 2))
        order = gs.prepare.spatial_order(xy, side)
        p = gs.Packing(xy[order], r[order], box_side=side, model=gs.Model().frictionless(), threads=2)
        p.relax("fire", tol=1e-9, max_iter=max_iter, check=False)
        p = p.with_model(gs.Model())
    p.shear(1e-3)
    res = p.relax("fire", tol=1e-9, max_iter=max_iter or 2_000_000, check=False)
    np.savez(state_path(n), **p.state.as_arrays())
    print(
        f"# N = {n}: prepared in {time.perf_counter() - t0:.0f} s, max|f| = {res.max_force:.1e}, "
        f"{p.sliding_contacts()} sliding contacts",
        file=sys.stderr,
        flush=True,
    )


def load_problem(n: int):
    import scipy.sparse as sp

    import granstab as gs
    from granstab.spectrum import mass_vector

    p = gs.Packing.from_state(gs.PackingState.from_arrays(dict(np.load(state_path(n)))), gs.Model())
    K = p.stiffness_matrix().tocsr()
    m = mass_vector(p)
    return K, m, (sp.diags(1.0 / m) @ K).tocsr()


def progress(**fields) -> None:
    """A JSON line on stderr: what the parent reports if the case is stopped."""
    print(json.dumps(fields), file=sys.stderr, flush=True)


def counted(apply, tally: dict):
    """apply, counting its right-hand sides and its CPU time in tally."""

    def wrapped(x):
        t0 = time.process_time()
        y = apply(x)
        tally["solve_s"] = tally.get("solve_s", 0.0) + time.process_time() - t0
        tally["applications"] += 1 if np.ndim(x) == 1 else np.shape(x)[1]
        if tally["applications"] % 50 == 0:
            progress(
                applications=tally["applications"],
                elapsed_s=time.process_time() - tally["t0"],
                factor_s=tally.get("factor_s"),
            )
        return y

    return wrapped


def solve_granstab(K, m, D, tally, ncv, tol):
    import scipy.sparse.linalg as sla

    from granstab.linalg import shift_invert_operator

    op = shift_invert_operator(K, m, SIGMA, method="superlu", ordering="metis")
    tally["factor_s"] = time.process_time() - tally["t0"]
    tally.update(
        nnz_factors=op.factorization.nnz,
        backward_error=op.factorization.backward_error,
        refined=op.factorization.refined,
        method=op.factorization.method,
    )
    progress(**tally)
    v0 = np.random.default_rng(0).standard_normal(K.shape[0])
    wrapped = sla.LinearOperator(op.shape, matvec=counted(op.matvec, tally), dtype=float)
    return sla.eigs(D, k=K_EIG, sigma=SIGMA, OPinv=wrapped, ncv=ncv, tol=tol, v0=v0)


def solve_eigs_near(K, m, D, tally, ncv, tol):
    from granstab.linalg import default_factorize
    from granstab.spectrum import eigs_near

    base = default_factorize(K.shape[0])

    class Counted:
        def __init__(self, fac):
            self.fac, self.solve = fac, counted(fac.solve, tally)

    def factorize(A):
        t0 = time.process_time()
        fac = Counted(base(A))
        tally["factor_s"] = tally.get("factor_s", 0.0) + time.process_time() - t0
        return fac

    res = eigs_near(K, m, SIGMA, k=K_EIG, factorize=factorize)
    return res.eigenvalues, res.vectors


def solve_census(K, m, D, tally, ncv, tol):
    """granstab.census(near, k): one slice of block Krylov-Schur with its
    completeness disc (the entry point users call)."""
    import granstab as gs

    t0 = time.process_time()
    prob = gs.spectrum.StabilityProblem.of((K, m))
    c = gs.census(prob, near=SIGMA, k=K_EIG)
    tally.update(
        factor_s=float("nan"),
        solve_s=float("nan"),
        applications=int(c.info["solves"]),
        complete=bool(c.complete),
        problem_s=time.process_time() - t0 - c.timings["eigenvalues"],
    )
    return c.eigenvalues, None


def solve_scipy(K, m, D, tally, ncv, tol):
    import scipy.sparse.linalg as sla
    from scipy.sparse.linalg._eigen.arpack import arpack

    original = arpack.get_OPinv_matvec

    def timed(*args, **kwargs):  # the factorization scipy's eigs makes, timed and counted
        t0 = time.process_time()
        matvec = original(*args, **kwargs)
        tally["factor_s"] = time.process_time() - t0
        progress(**tally)
        return counted(matvec, tally)

    arpack.get_OPinv_matvec = timed
    try:
        return sla.eigs(D, k=K_EIG, sigma=SIGMA)
    finally:
        arpack.get_OPinv_matvec = original


def run_case(n: int, solver: str, ncv: int, tol: float) -> dict:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    K, m, D = load_problem(n)
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    wall = time.perf_counter()
    tally = dict(applications=0, t0=time.process_time())
    lam, V = dict(granstab=solve_granstab, eigs_near=solve_eigs_near, scipy=solve_scipy, census=solve_census)[solver](
        K, m, D, tally, ncv, tol
    )
    total = time.process_time() - tally.pop("t0")
    wall = time.perf_counter() - wall
    resid = np.full(1, np.nan)
    if V is not None:  # the census returns no vectors for near + k
        V = np.asarray(V)
        resid = np.linalg.norm(D @ V - V * lam, axis=0) / np.linalg.norm(V, axis=0)
    np.save(eig_path(n, solver), lam)
    return dict(
        tally,
        total_s=total,
        arpack_s=total - tally["factor_s"],
        wall_s=wall,
        max_residual=float(resid.max()),
        base_rss_mb=base_rss,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    )


def spawn(n: int, solver: str, args) -> dict:
    cmd = [
        sys.executable,
        os.path.abspath(__file__),
        "--case",
        str(n),
        solver,
        "--ncv",
        str(args.ncv),
        "--tol",
        str(args.tol),
    ]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    t0 = time.perf_counter()
    with open(os.path.join(RESULTS, f"large_{n}_{solver}.log"), "w+") as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log, text=True, env=env)
        try:
            out, _ = proc.communicate(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            log.seek(0)
            last = [json.loads(line) for line in log if line.startswith("{")]
            return dict(last[-1] if last else {}, stopped_s=time.perf_counter() - t0)
        if proc.returncode != 0:
            log.seek(0)
            return dict(failed=(log.read().strip().splitlines() or ["?"])[-1][:120])
    return json.loads(out.strip().splitlines()[-1])


def agreement(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from an eigenvalue of either list to the other list, relative to |lambda|."""
    d = np.abs(a[:, None] - b[None, :])
    return float(max((d.min(axis=1) / np.abs(a)).max(), (d.min(axis=0) / np.abs(b)).max()))


def _ratio(ref: dict, c: dict, key: str, bound_key: str) -> str:
    if key in ref:
        return f"{ref[key] / c[key]:.2f}"
    if ref.get(bound_key):
        return f">{ref[bound_key] / c[key]:.1f}"
    return "-"


def table(rows: list[dict]) -> str:
    lines = [
        f"k = {K_EIG} eigenvalues of D nearest {SIGMA}; CPU s of factorization, ARPACK (with its solves) and "
        "the total, wall s of the total; ms per operator application (CPU, inside OPinv);",
        "ratio = scipy default / this case (CPU, wall); "
        "RSS = peak RSS of the case's process (MB) and its part above the loaded problem;",
        "resid = max ||D v - lambda v|| / ||v||; vs scipy = largest relative distance between the two eigenvalue lists",
        f"{'3N':>7} {'solver':<10} {'factor':>7} {'arpack':>7} {'total':>7} {'wall':>7} {'ratio':>6} {'wall':>6} "
        f"{'OPinv':>6} {'ms/op':>6} {'peak RSS':>8} {'above':>6} {'resid':>8} {'vs scipy':>8}",
    ]
    for r in rows:
        ref = r["cases"].get("scipy", {})
        for solver, c in r["cases"].items():
            head = f"{r['dofs']:>7.0e} {solver:<10}"
            if "failed" in c:
                lines.append(f"{head} failed: {c['failed']}")
            elif "stopped_s" in c:
                fac = c.get("factor_s")
                cpu = ">" + format(c.get("elapsed_s", c.get("factor_s") or 0), ".0f")
                lines.append(
                    f"{head} {fac if fac is not None else float('nan'):>7.1f} {'':>7} {cpu:>7} "
                    f"{'>' + format(c['stopped_s'], '.0f'):>7} {'':>13} {'>' + str(c.get('applications', 0)):>6} "
                    f"(stopped after {c['stopped_s']:.0f} s wall)"
                )
            else:
                agree = r["agreement"].get(solver)
                lines.append(
                    f"{head} {c['factor_s']:>7.2f} {c['arpack_s']:>7.2f} {c['total_s']:>7.2f} {c['wall_s']:>7.1f} "
                    f"{_ratio(ref, c, 'total_s', 'elapsed_s'):>6} {_ratio(ref, c, 'wall_s', 'stopped_s'):>6} "
                    f"{c['applications']:>6d} {1e3 * c['solve_s'] / c['applications']:>6.0f} {c['peak_rss_mb']:>8.0f} {c['peak_rss_mb'] - c['base_rss_mb']:>6.0f} "
                    f"{c['max_residual']:>8.1e} {'-' if agree is None else format(agree, '.1e'):>8}"
                )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = parser(__doc__, sizes=[10_000, 100_000])
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS), choices=SOLVERS)
    ap.add_argument("--ncv", type=int, default=NCV, help="ARPACK basis size of the granstab case")
    ap.add_argument("--tol", type=float, default=TOL, help="ARPACK tolerance of the granstab case")
    ap.add_argument("--timeout", type=float, default=2400.0, help="seconds after which a case is stopped")
    ap.add_argument("--max-iter", type=int, help="FIRE iterations per relaxation of a new packing (default: to 1e-9)")
    ap.add_argument("--json", help="also write the raw figures to this file")
    ap.add_argument("--case", nargs=2, metavar=("N", "SOLVER"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        print(json.dumps(run_case(int(args.case[0]), args.case[1], args.ncv, args.tol)))
        return 0
    os.makedirs(RESULTS, exist_ok=True)
    rows = []
    for n in args.sizes:
        if not os.path.exists(state_path(n)):
            prepare(n, args.max_iter)
        row = dict(n=n, dofs=3 * n, cases={}, agreement={})
        for solver in args.solvers:
            print(f"# 3N = {3 * n:.0e}: {solver} ...", file=sys.stderr, flush=True)
            row["cases"][solver] = spawn(n, solver, args)
        if "total_s" in row["cases"].get("scipy", {}):
            ref = np.load(eig_path(n, "scipy"))
            for solver, c in row["cases"].items():
                if solver != "scipy" and "total_s" in c:
                    row["agreement"][solver] = agreement(np.load(eig_path(n, solver)), ref)
        rows.append(row)
        print(table([row]), file=sys.stderr, flush=True)
    print_rows(rows, table, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
