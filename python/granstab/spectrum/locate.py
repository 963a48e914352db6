"""Where the eigenvalues a failed proof misses lie (missing_interval): the
deflated Bendixson count (certificate.certify_below) at the upper ends of
the chain's trusted intervals, bisected to the lowest interval below whose
end the count first turns positive. Each count deflates only the listed
eigenvalues up to `guard` beyond its boundary, so a low boundary costs a
small proof."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .certificate import certify_below
from .problem import StabilityProblem
from .slices import Slice


def deficit_below(
    prob: StabilityProblem, slices: Sequence[Slice], lam: np.ndarray, t: float, guard: int, match_tol: float
) -> int:
    """How many eigenvalues with Re lambda < t the list lacks, by the deflated
    count at t of the listed eigenvalues up to `guard` beyond t (a conjugate
    pair is never cut); 1 when the count cannot be made."""
    re = np.sort(lam.real)
    below = int(np.searchsorted(re, t))
    if below + guard < re.size:
        lam = lam[lam.real <= re[below + guard - 1]]
    cert = certify_below(prob, slices, lam, t, match_tol)
    return 1 if cert.expected is None else cert.expected - cert.found


def missing_interval(
    prob: StabilityProblem,
    slices: Sequence[Slice],
    lam: np.ndarray,
    lo: float,
    tau: float,
    guard: int,
    match_tol: float,
) -> tuple[float, float]:
    """(a, b): the interval between two consecutive ends of trusted intervals
    (or lo, below which the floor has proved nothing lies) such that the
    list lacks nothing below a and something below b, for a list that lacks
    something below tau; by bisection (deficit_below)."""
    ends = sorted({s.sigma + s.alpha * s.radius for s in slices if lo < s.sigma + s.alpha * s.radius < tau})
    points = [*ends, tau]
    i, j = -1, len(points) - 1  # nothing is missing below lo; something below points[j]
    while j - i > 1:
        mid = (i + j) // 2
        if deficit_below(prob, slices, lam, points[mid], guard, match_tol) > 0:
            j = mid
        else:
            i = mid
    return (lo if i < 0 else points[i]), points[j]
