"""Can a failed proof say where the missing eigenvalues are? An experiment on
the certified census's first pass (bench_certificate's scene).

    python benchmarks/certificate_missing.py                 # N = 1e4, k = 3000 (about 4 CPU minutes)
    python benchmarks/certificate_missing.py --n 2000 --k 600

The first pass of `lowest_by_slicing(certify=True)` (no repairs), its
proof at tau (certificate.py), and when the proof counts q eigenvalues of
the deflated symmetric part H_22 below tau: those q eigenvectors, by
Lanczos (ARPACK's eigsh, the q most negative) on

    B = F - F Y G^-1 Y^T F,   F = (H - tau)^-1,   G = Y^T F Y,

whose negative eigenvalues are 1 / (mu - tau) for the eigenvalues mu < tau
of H_22 (the proof's LDL^T and m x m matrix give B), then the Ritz values
of A on span(Z, A Z): candidates for the eigenvalues the slicing missed;
from each candidate with Im > 0, inverse iteration (spectrum.eigenvector)
to the eigenvalue it points at, and whether the list has it.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

import granstab as gs
from bench_certificate import scene
from common import parser
from granstab.linalg import metis_superlu
from granstab.spectrum import certificate as CE
from granstab.spectrum import lowest as LO
from granstab.spectrum.inertia import SymmetricFactor


def first_pass(prob: gs.spectrum.StabilityProblem, k: int):
    """(slicer, merged list, Certificate) of the certified census's first pass."""
    sl = LO._LowestSlicer(
        prob,
        LO.LOWEST_PER_SHIFT,
        LO.LOWEST_BLOCK,
        LO.LOWEST_BASIS,
        1e-12,
        0,
        metis_superlu,
        None,
        LO.CERTIFIED_ALPHA_MAX,
        keep_basis=True,
    )
    s0 = sl.solve(0.0)
    guard = LO.CERTIFY_GUARD + int(LO.CERTIFY_GUARD_FRACTION * k)
    found = LO._repaired_rounds(sl, s0.sigma - s0.alpha * s0.radius, min(prob.n_free, k + guard), [], True, 0)
    return sl, found.eigenvalues, LO._certificate(sl, found, k)


def candidates(prob: gs.spectrum.StabilityProblem, sl, lam: np.ndarray, tau: float, q: int):
    """(eigenvalues of H_22 below tau, Ritz values of A on span(Z, A Z), matvecs)."""
    Y, _ = CE.list_subspace(prob, sl.slices, lam, sl.match_tol)
    fac = SymmetricFactor.of(prob, tau)
    sq = np.sqrt(prob.reduced.mass)
    X = sq[:, None] * Y
    G = sla.lu_factor(CE._pencil_gram(fac, X))
    calls = [0]

    def apply(v):
        calls[0] += 1
        w = fac.solve(sq * np.ravel(v))
        return sq * (w - fac.solve(X @ sla.lu_solve(G, X.T @ w)))

    n = X.shape[0]
    mu, Z = spla.eigsh(spla.LinearOperator((n, n), matvec=apply, dtype=float), k=q, which="SA", ncv=max(4 * q, 24))
    Z = Z[:, mu < 0]
    W = np.linalg.qr(np.hstack([Z, prob.A @ Z]))[0]
    ritz = np.linalg.eigvals(W.T @ (prob.A @ W))
    return np.sort(tau + 1.0 / mu[mu < 0]), ritz[np.lexsort((ritz.imag, ritz.real))], calls[0]


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--k", type=int, default=3000)
    a = ap.parse_args()
    prob = gs.spectrum.StabilityProblem.of(scene(a.n))
    c = time.process_time()
    sl, lam, cert = first_pass(prob, a.k)
    tau = cert.region[1]
    print(f"first pass and proof: {time.process_time() - c:.1f} s CPU, {cert.expected} allowed, {cert.found} found")
    q = 0 if cert.expected is None else cert.expected - cert.found
    if q <= 0:
        return
    c = time.process_time()
    mu, ritz, calls = candidates(prob, sl, lam, tau, q)
    print(f"Lanczos: {calls} applications, {time.process_time() - c:.1f} s CPU")
    print("H_22 below tau:", " ".join(f"{x:.6g}" for x in mu))
    print(f"listed max |Im| {np.abs(lam.imag).max():.3g}; Ritz values of A with Re < tau:")
    for x in ritz[ritz.real < tau]:
        near = np.abs(lam - x).min()
        print(f"  {x.real:.6f} {x.imag:+.6f}i  (nearest listed eigenvalue {near:.2e} away)")
    for x in ritz[(ritz.real < tau) & (ritz.imag > 0)]:
        c = time.process_time()
        e = gs.spectrum.eigenvector(prob, None, x, left=False, maxiter=40)
        listed = np.abs(lam - e.value).min() < 1e-8 * (prob.norm or 1.0)
        print(
            f"  from {x:.6f}: {e.value:.6f}, residual {e.residual:.1e} after {e.iterations} steps, "
            f"{time.process_time() - c:.1f} s CPU, listed {listed}"
        )


if __name__ == "__main__":
    main()
