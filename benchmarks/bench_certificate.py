"""The certified census of the low band on the paper's scene.

    python benchmarks/bench_certificate.py                       # N = 1e4, k = 3000 (about 20 minutes)
    python benchmarks/bench_certificate.py --n 2000 --k 600      # a quick look
    python benchmarks/bench_certificate.py --slice 0.02 --repeat 2  # one slice of the N = 1e4 run

1. the peer: scipy.linalg.eigvals of the reduced D of an N = --dense-n
   packing (3N = 3000 by default), before and after the rest (a shared
   machine's load drifts): wall and CPU seconds;
2. `granstab.census(p, k=K)`: the default path a user runs (slicing with
   the deflated Bendixson floor), its certificate (method, region, count
   allowed, count found), pairs, and the seconds of the proof itself;
3. what the proof before it would have said: the trusted discs' height
   against Bendixson's bound of |Im lambda|;
4. with --dense-check (N <= 2000): the count of dense LAPACK eigenvalues of
   the same state below the certificate's tau.

--slice SIGMA times one slice of that slicing instead (the default
per-shift count, basis and block at the shift SIGMA, --repeat times): CPU
seconds, the wall seconds of the factorization, of the solves and of the
rest (the block Arnoldi's orthogonalization, the restarts), and the
eigenvalues in the slice's disc.

The scene: random_packing(N, phi = 0.86, seed = 1, Model(mu = 10), start = "uniform",
tol = 1e-12), 10 AQS steps of 1e-4 relaxed by FIRE to 1e-12, cached in
benchmarks/results/certificate/. One BLAS thread.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import scipy.linalg as sla

import granstab as gs
from common import RESULTS, load_packing, parser, save_packing
from granstab.spectrum import slicing

MODEL = gs.Model(mu=10.0)
STEPS, DGAMMA, TOL = 10, 1e-4, 1e-12


def scene(n: int) -> gs.Packing:
    """The paper's scene of n disks after STEPS AQS steps (cached)."""
    path = os.path.join(RESULTS, "certificate", f"scene{n}.npz")
    p = load_packing(path, MODEL)
    if p is not None:
        return p
    p = gs.random_packing(n, phi=0.86, seed=1, model=MODEL, tol=TOL, start="uniform")
    for _ in range(STEPS):
        p.shear(DGAMMA)
        p.relax("fire", tol=TOL)
    save_packing(path, p)
    return p


def dense_eigvals(n: int) -> tuple[float, float]:
    """(wall, CPU) seconds of scipy.linalg.eigvals of the reduced D at n disks."""
    prob = gs.spectrum.StabilityProblem.of(scene(n))
    D = prob.reduced.K.multiply(1.0 / prob.reduced.mass[:, None]).toarray()
    t, c = time.perf_counter(), time.process_time()
    sla.eigvals(D)
    return time.perf_counter() - t, time.process_time() - c


def one_slice(n: int, sigma: float, repeat: int) -> None:
    """Seconds of one slice of the census's slicing at sigma, split (--slice)."""
    prob = gs.spectrum.StabilityProblem.of(scene(n))
    nev = slicing.LOWEST_PER_SHIFT
    for _ in range(repeat):
        c = time.process_time()
        s = slicing.solve_slice(
            prob, sigma, nev, block=slicing.LOWEST_BLOCK, basis=int(slicing.LOWEST_BASIS * nev), sign=True
        )
        cpu = time.process_time() - c
        print(
            f"slice N = {n}, sigma {s.sigma:.4g}: {cpu:.2f} s CPU (wall: factor {s.factor_s:.2f}, solves "
            f"{s.solve_s:.2f}, the rest {s.seconds - s.factor_s - s.solve_s:.2f}), {s.solves} solves, "
            f"{s.restarts} restarts, {s.lam.size} in the disc of radius {s.radius:.4g}"
        )


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--k", type=int, default=3000)
    ap.add_argument("--dense-n", type=int, default=1000)
    ap.add_argument("--dense-check", action="store_true")
    ap.add_argument("--slice", type=float, default=None, metavar="SIGMA")
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    if a.slice is not None:
        one_slice(a.n, a.slice, a.repeat)
        return
    p = scene(a.n)
    before = dense_eigvals(a.dense_n)
    t, c = time.perf_counter(), time.process_time()
    res = gs.census(p, k=a.k)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    after = dense_eigvals(a.dense_n)
    dw, dc = 0.5 * (before[0] + after[0]), 0.5 * (before[1] + after[1])
    cert = res.certificate
    print(
        f"dense eigvals N = {a.dense_n}: {before[0]:.1f} s before, {after[0]:.1f} s after (cpu {before[1]:.1f}, {after[1]:.1f})"
    )
    print(
        f"census N = {a.n}, k = {a.k}: {wall:.1f} s = {wall / dw:.1f}x dense (cpu {cpu:.1f} s = {cpu / dc:.1f}x), "
        f"method {res.method}, complete {res.complete}, pairs {res.pairs.size}"
    )
    print(
        f"certificate: {cert.method}, Re lambda < {cert.region[1]:.6g}, allowed {cert.expected}, found {cert.found}"
        f"{'' if cert.complete else ', not proved: ' + cert.reason}; proof {res.info.get('certificate_s', 0.0):.1f} s"
    )
    info = res.info
    print(
        f"slices {info['slices']}, solves {info['solves']}, factor {info['factor_s']:.1f} s, "
        f"solve {info['solve_s']:.1f} s, orthogonalization and the rest {info['other_s']:.1f} s"
    )
    bound = res.problem.pair_height_bound()
    print(
        f"Bendixson's test instead: trusted discs {info['height']:.3g} high against |Im lambda| <= {bound:.3g}, "
        f"so complete {info['height'] > bound}"
    )
    if a.dense_check:
        prob = res.problem
        lam = sla.eigvals(prob.A.toarray())
        tau = cert.region[1]
        print(
            f"dense count below tau: {int(np.sum(lam.real < tau)) + prob.reduced.zero_modes} (certificate {cert.found})"
        )


if __name__ == "__main__":
    main()
