"""Cost of the AQS census (granstab.census with pair vectors, as AQSRun takes
it) against the peer a user would write: scipy.linalg.eigvals of the dense D,
and scipy.linalg.eig when the pairs' vectors are needed for tracking.

Along an AQS run (N = 500, mu = 10, dgamma = 1e-4, FIRE to 5e-14), at every
--every-th step: the census's seconds, one dense eigvals and one dense eig of
the same D, in alternating order, and the ratios. Also a few states of a
larger packing (--big, default N = 2000, fewer steps).

    python benchmarks/bench_census.py [--n 500] [--steps 100] [--every 5] [--big 2000 --big-steps 3]
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
from threadpoolctl import threadpool_limits

import granstab as gs
from common import parser


def states(n, steps, every, mu=10.0, dgamma=1e-4):
    p = gs.random_packing(n, phi=0.88, seed=1, model=gs.Model(mu=mu))
    p.relax("fire", tol=5e-14)
    for step in range(1, steps + 1):
        p.shear(dgamma)
        p.relax("fire", tol=5e-14)
        if step % every == 0:
            yield step, p


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def measure(p, expected):
    """(census seconds, eigvals seconds, eig seconds, the census, pairs of the
    dense eigvals above the census's threshold)."""
    D = p.dynamical_matrix().toarray()
    t_census, c = timed(lambda: gs.census(p, vectors=True, expected_pairs=expected))
    t_eigvals, lam = timed(lambda: sla.eigvals(D, check_finite=False))
    t_eig, _ = timed(lambda: sla.eig(D, check_finite=False))
    return t_census, t_eigvals, t_eig, c, int(np.sum(lam.imag > c.threshold))


def run(n, steps, every):
    print(f"\nN = {n}: census (with pair vectors) vs dense LAPACK of the same D, every {every} steps")
    print(
        "step  pairs (dense)  method, complete  census s  (eigenvalues, vectors)  eigvals s  eig s  "
        "census/eigvals  census/eig"
    )
    rows, expected = [], 0
    for step, p in states(n, steps, every):
        tc, tv, te, c, dense_pairs = measure(p, expected)
        expected, tim = c.pairs.size, c.timings
        rows.append((tc, tv, te))
        print(
            f"{step:4d}  {c.pairs.size:5d} ({dense_pairs:5d})  {c.method}, {c.complete}  {tc:8.2f}  "
            f"({tim['eigenvalues']:.2f}, {tim['vectors']:.2f})  {tv:9.2f}  {te:5.2f}  {tc / tv:14.2f}  "
            f"{tc / te:10.2f}",
            flush=True,
        )
    r = np.array(rows)
    print(
        f"mean over {len(r)} states: census / eigvals = {r[:, 0].mean() / r[:, 1].mean():.2f}, "
        f"census / eig = {r[:, 0].mean() / r[:, 2].mean():.2f}"
    )


def main():
    ap = parser(__doc__)
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--every", type=int, default=5)
    ap.add_argument("--big", type=int, default=2000)
    ap.add_argument("--big-steps", type=int, default=3)
    a = ap.parse_args()
    with threadpool_limits(1):
        run(a.n, a.steps, a.every)
        if a.big:
            run(a.big, a.big_steps, 1)


if __name__ == "__main__":
    main()
