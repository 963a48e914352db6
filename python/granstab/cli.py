"""Command line: `granstab run` prepares a jammed packing, shears it by AQS and
reports, step by step, the mechanics and the complex pairs of D."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from .model import Model
from .prepare import random_packing


def complex_pairs(packing, rel_tol: float = 1e-9):
    """Number of complex-conjugate pairs of D and the largest growth rate
    omega_i = Im sqrt(lambda) (dense eigenvalues: small packings only)."""
    lam = np.linalg.eigvals(packing.dynamical_matrix().toarray())
    scale = np.abs(lam).max()
    cplx = lam[lam.imag > rel_tol * scale]
    growth = float(np.max(np.abs(np.sqrt(cplx.astype(complex)).imag))) if cplx.size else 0.0
    return int(cplx.size), growth


def run(args) -> int:
    model = Model(normal=args.normal, tangential=args.tangential, mu=args.mu, tangential_stiffness=args.stiffness)
    t0 = time.perf_counter()
    p = random_packing(args.n, phi=args.phi, seed=args.seed, model=model, threads=args.threads)
    print(f"# granstab: N = {p.n}, phi = {args.phi}, L = {p.box:.4f}, model = {model}")
    print(f"# prepared in {time.perf_counter() - t0:.2f} s (frictionless FIRE to max|f| < 1e-13, then friction on)")
    spectrum = p.n <= args.max_dense
    head = f"{'step':>5} {'gamma':>10} {'sigma_xy':>12} {'P':>12} {'max|f|':>10} {'z':>6} {'sliding':>7} {'iters':>7}"
    print(head + (f" {'pairs':>5} {'max omega_i':>12}" if spectrum else ""))
    for step in range(args.steps + 1):
        if step:
            p.shear(args.dgamma)
        r = p.relax(args.relax, tol=args.tol)
        z = p.contact_numbers().mean()
        line = (f"{step:5d} {p.gamma:10.3e} {p.shear_stress():12.5e} {p.pressure():12.5e} {p.max_force():10.2e} "
                f"{z:6.3f} {p.sliding_contacts():7d} {r.iterations:7d}")
        if spectrum:
            npairs, growth = complex_pairs(p)
            line += f" {npairs:5d} {growth:12.4e}"
        print(line, flush=True)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="granstab", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="prepare a jammed packing and shear it by AQS")
    r.add_argument("--n", type=int, default=128, help="number of disks (default 128)")
    r.add_argument("--phi", type=float, default=0.88, help="packing fraction (default 0.88)")
    r.add_argument("--mu", type=float, default=0.5, help="friction coefficient (default 0.5)")
    r.add_argument("--normal", default="hertz", choices=["hertz", "harmonic"])
    r.add_argument("--tangential", default="smooth", choices=["smooth", "abrupt", "none"])
    r.add_argument("--stiffness", default="mindlin", choices=["mindlin", "constant"])
    r.add_argument("--steps", type=int, default=20, help="AQS steps (default 20)")
    r.add_argument("--dgamma", type=float, default=1e-4, help="strain step (default 1e-4)")
    r.add_argument("--relax", default="fire", choices=["fire", "damped"], help="relaxation method")
    r.add_argument("--tol", type=float, default=5e-14, help="equilibrium tolerance on max|f| (default 5e-14)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--threads", type=int, default=1)
    r.add_argument("--max-dense", type=int, default=600, help="largest N for which the spectrum is computed densely")
    args = ap.parse_args(argv)
    try:
        return run(args)
    except (ValueError, TypeError) as exc:
        print(f"granstab: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
