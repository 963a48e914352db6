"""Certificates: how a census knows that nothing is missing from its list
(Certificate), and the proof for the k lowest that does not rest on a bound
of |Im lambda| (certify_below).

The deflated Bendixson floor. Let Y span the invariant subspace of A (the
scaled reduced D) of every eigenvalue in the list, and Q_perp an orthonormal
basis of its orthogonal complement. In the basis (Q, Q_perp) A is block upper
triangular, so every eigenvalue of A not in the list is an eigenvalue of
A_22 = Q_perp^T A Q_perp, and Bendixson's theorem puts its real part at or
above the lowest eigenvalue of the symmetric part H_22 = Q_perp^T H Q_perp
(H = (A + A^T)/2). So if H_22 has no eigenvalue below tau, the list holds
every eigenvalue with Re lambda < tau, complex pairs of any height included.
The count comes without forming Q_perp (Haynsworth's inertia additivity on
the blocks of H - tau; Sylvester's law makes any basis Y do):

    #{eig(H_22) < tau} = #{eig(H) < tau} - #{eig(Y^T (H - tau)^-1 Y) < 0}

The first term is the inertia of one sparse LDL^T of the symmetric pencil
(inertia.SymmetricFactor), the second that of a dense m x m matrix built
from m solves with it. H_22's spectrum starts a few eigenvalue spacings
below the top of the list's (the field of values of A_22 reaches a little
left of its eigenvalues), so the list must run some eigenvalues beyond tau.
Removing any eigenvalue with Re < tau from the list leaves it in A_22 and
makes the count positive. The proof is exact up to the residual of the
invariant subspaces (the solver's tolerance).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from .inertia import SymmetricFactor
from .problem import StabilityProblem
from .slices import Slice


@dataclass(frozen=True)
class Certificate:
    """How a list of eigenvalues was proved complete, or why it was not.

    method: "dense" (LAPACK: every eigenvalue), "count" (the whole spectrum:
      the number found equals the dimension), "deflated-bendixson" (this
      module), "bendixson" (trusted discs higher than Bendixson's bound of
      |Im lambda|), "disc" (the k nearest inside one certified disc) or
      "none";
    region: (re_lo, re_hi, im_max), the part of the complex plane in which
      the list is claimed complete;
    expected: the most eigenvalues the proof allows in the region (None when
      it gives no count); found: how many the list has there (exact zeros
      included); complete: whether the proof holds; reason: why not."""

    method: str
    region: tuple[float, float, float]
    expected: int | None
    found: int
    complete: bool
    reason: str = ""
    details: dict = field(default_factory=dict, compare=False)


def _negative_eigenvalues(G: np.ndarray) -> int:
    """Number of negative eigenvalues of the symmetric G (Bunch-Kaufman LDL^T and Sylvester)."""
    if G.shape[0] == 0:
        return 0
    _, d, _ = sla.ldl(G, check_finite=False)
    diag, off = np.diag(d).copy(), np.diag(d, -1).copy()
    return int(np.count_nonzero(sla.eigvalsh_tridiagonal(diag, off, check_finite=False) < 0))


#: right-hand sides per block of the proof's solves: SuperLU's solve costs per right-hand side at
#: 3N = 3e4 2.3-2.9 ms in blocks of 64-256, 4.5 ms in one block of 1024 (benchmarks/README.md).
PROOF_BLOCK = 128


def _pencil_gram(fac: SymmetricFactor, X: np.ndarray) -> np.ndarray:
    """X^T (Ksym - tau M)^-1 X, symmetric: solved PROOF_BLOCK columns at a
    time, each block multiplied by the columns up to its own only (the upper
    triangle: half the products, and no n x m solution kept)."""
    m = X.shape[1]
    G = np.zeros((m, m))
    for a in range(0, m, PROOF_BLOCK):
        b = min(a + PROOF_BLOCK, m)
        G[:b, a:b] = X[:, :b].T @ fac.solve(X[:, a:b])
    upper = np.triu(G)
    return upper + np.triu(G, 1).T


def deflated_count(prob: StabilityProblem, Y: np.ndarray, tau: float) -> tuple[int | None, dict]:
    """#{eigenvalues of H_22 below tau} for the complement of span(Y) (module
    docstring), or None when the symmetric LDL^T is not an inertia there;
    and its parts (negative pivots of H - tau, negative eigenvalues of the
    m x m matrix, columns of Y)."""
    fac = SymmetricFactor.of(prob, tau)
    if fac is None:
        return None, dict(tau=tau, reason="the symmetric LDL^T at tau left the diagonal or is singular")
    sq = np.sqrt(prob.reduced.mass)
    X = sq[:, None] * Y  # (H_A - tau)^-1 = S^-1 (Ksym - tau M)^-1 S^-1, S^-1 = M^1/2
    below, deflated = fac.negative(), _negative_eigenvalues(_pencil_gram(fac, X))
    return below - deflated, dict(tau=tau, symmetric_below=below, deflated=deflated, columns=int(Y.shape[1]))


def _owner(slices: Sequence[Slice], x: complex) -> int | None:
    """The slice with a kept subspace whose disc holds x deepest, or None."""
    best, depth = None, 0.0
    for i, s in enumerate(slices):
        if s.subspace is not None:
            d = s.radius - abs(x - s.sigma)
            if d > depth:
                best, depth = i, d
    return best


def list_subspace(
    prob: StabilityProblem, slices: Sequence[Slice], lam: np.ndarray, match_tol: float
) -> tuple[np.ndarray | None, str]:
    """A basis of the invariant subspace of the listed eigenvalues (with the
    translations), from the slices' kept subspaces: each eigenvalue is matched
    to the slice whose disc holds it deepest; (None, why) when one has no
    match within match_tol, is listed twice or lacks its conjugate."""
    groups: dict[int, list[int]] = {}
    for i, x in enumerate(lam):
        o = _owner(slices, complex(x))
        if o is None:
            return None, f"no slice's subspace holds the listed eigenvalue {complex(x):.6g}"
        groups.setdefault(o, []).append(i)
    parts = [prob.translations]
    for o, idx in groups.items():
        sub = slices[o].subspace
        assert sub is not None
        cost = np.abs(lam[idx][:, None] - sub.lam[None, :])
        rows, cols = linear_sum_assignment(cost)
        if rows.size < len(idx) or cost[rows, cols].max() > match_tol:
            return None, f"listed eigenvalues near sigma = {sub.sigma:.6g} do not match the slice's subspace"
        vectors, q = sub.subspace(cols)
        if q != len(idx):
            return None, f"near sigma = {sub.sigma:.6g} a complex eigenvalue is listed without its conjugate"
        parts.append(vectors)
    return np.hstack(parts), ""


def _clear_of(lam: np.ndarray, tau: float, gap: float) -> float:
    """tau, or, when a listed Re lambda lies within `gap` of it (a boundary
    through an eigenvalue: which side it is on is a rounding question), the
    middle of the nearest interval between distinct Re lambda that is wider."""
    re = np.unique(np.concatenate([lam.real, [0.0]]))
    if re.size == 0 or np.abs(re - tau).min() >= gap:
        return tau
    mids = 0.5 * (re[1:] + re[:-1])
    wide = mids[np.diff(re) > 2 * gap]
    return float(wide[np.argmin(np.abs(wide - tau))]) if wide.size else tau


def certify_below(
    prob: StabilityProblem, slices: Sequence[Slice], lam: np.ndarray, tau: float, match_tol: float
) -> Certificate:
    """The deflated Bendixson floor (module docstring) of the list `lam` (the
    reduced problem's eigenvalues, translations and dropped DOFs aside) at
    tau: complete when nothing else has Re lambda < tau. A tau within
    1e-9 ||D|| of a listed Re lambda (or of the exact zeros) is moved to the
    middle of the nearest gap (details["asked"] keeps the one asked)."""
    asked = float(tau)
    tau = _clear_of(np.asarray(lam, complex), asked, 1e-9 * (prob.norm or 1.0))
    region = (-math.inf, tau, math.inf)
    zeros = prob.exact_zeros if tau > 0 else 0
    found = int(np.count_nonzero(lam.real < tau)) + zeros
    Y, why = list_subspace(prob, slices, np.asarray(lam, complex), match_tol)
    if Y is None:
        return Certificate("deflated-bendixson", region, None, found, False, why)
    q, details = deflated_count(prob, Y, tau)
    details["asked"] = asked
    if q is None:
        return Certificate("deflated-bendixson", region, None, found, False, details["reason"], details)
    if q < 0:
        reason = f"inconsistent inertia ({q}): the subspace is not independent to rounding"
        return Certificate("deflated-bendixson", region, None, found, False, reason, details)
    reason = "" if q == 0 else f"the deflated symmetric part has {q} eigenvalues below tau"
    return Certificate("deflated-bendixson", region, found + q, found, q == 0, reason, details)
