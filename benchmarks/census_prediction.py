"""Can a census follow the eigenvalues from one AQS step to the next instead
of solving afresh? First-order perturbation theory from the previous step's
left and right eigenvectors, lambda' ~ lambda + y^H dA x / y^H x, against
the dense spectrum of the next step (optimal one-to-one matching): the
fraction of eigenvalues predicted to within half their gap to the nearest
other eigenvalue, and how far they move.

    python benchmarks/census_prediction.py [--n 500] [--mu 10] [--at 10 30]
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment
from threadpoolctl import threadpool_limits

import granstab as gs
from common import parser


def compare(p0, p1):
    P0, P1 = gs.spectrum.StabilityProblem.of(p0), gs.spectrum.StabilityProblem.of(p1)
    if not np.array_equal(P0.reduced.kept, P1.reduced.kept):
        return None
    A0, A1 = P0.A.toarray(), P1.A.toarray()
    lam0, y, x = sla.eig(A0, left=True, right=True)
    lam1 = sla.eigvals(A1)
    pred = lam0 + np.einsum("ij,ij->j", y.conj(), (A1 - A0) @ x) / np.einsum("ij,ij->j", y.conj(), x)
    cost = np.abs(pred[:, None] - lam1[None, :])
    r, c = linear_sum_assignment(cost)
    d = np.abs(lam1[:, None] - lam1[None, :])
    np.fill_diagonal(d, np.inf)
    gap, err, move = d.min(1)[c], cost[r, c], np.abs(lam0[r] - lam1[c])
    return np.median(move), np.median(err), np.median(gap), np.mean(err < gap / 2), np.mean(move < gap / 2)


def main():
    ap = parser(__doc__)
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--mu", type=float, default=10.0)
    ap.add_argument("--dgamma", type=float, default=1e-4)
    ap.add_argument("--at", type=int, nargs="+", default=[10, 30])
    a = ap.parse_args()
    p = gs.random_packing(a.n, phi=0.88, seed=1, model=gs.Model(mu=a.mu))
    p.relax("fire", tol=5e-14)
    print("step   gamma     median move  median 1st-order error  median gap  error < gap/2  move < gap/2")
    with threadpool_limits(1):
        for step in range(1, max(a.at) + 2):
            prev = p.copy()
            p.shear(a.dgamma)
            p.relax("fire", tol=5e-14)
            if step - 1 in a.at:
                out = compare(prev, p)
                if out is None:
                    print(f"{step - 1:4d}  a rattler changed: skipped")
                    continue
                mv, er, gp, f_err, f_mv = out
                print(
                    f"{step - 1:4d}  {prev.gamma:.5f}  {mv:11.2e}  {er:22.2e}  {gp:10.2e}  {f_err:13.1%}  {f_mv:12.1%}"
                )


if __name__ == "__main__":
    main()
