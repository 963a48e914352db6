"""The square-root law of a pair's birth or death (paper §III.C): the
splitting of the two colliding eigenvalues against the distance to the
collision strain, fitted on one side of it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SquareRootFit:
    exponent: float  # x in |Delta lambda| ~ |gamma - gamma_c|^x
    exponent_err: float
    gamma_c: float  # from the linear fit Delta^2 = alpha |gamma - gamma_c|
    gamma_c_err: float
    alpha: float
    points: int


def fit_square_root(gamma, delta, gamma_c: float, min_distance: float = 0.0) -> SquareRootFit | None:
    """Fit the square-root law on one side of a collision.

    gamma, delta: strains and splittings |lambda_1 - lambda_2| (real side) or
    2 Im lambda (complex side), all on one side of gamma_c.
    exponent: least squares of log delta against log |gamma - gamma_c| with
    gamma_c given (the bracketed value), points closer than min_distance
    (the bracket's own uncertainty) left out. gamma_c, alpha: least squares
    of delta^2 = alpha |gamma - gamma_c| + O(|gamma - gamma_c|^{3/2}), which
    needs no gamma_c and so checks the bracket independently.
    Standard errors come from the fit residuals. None if fewer than 3 points.
    """
    g = np.asarray(gamma, float)
    d = np.asarray(delta, float)
    keep = (np.abs(g - gamma_c) > min_distance) & (d > 0) & np.isfinite(d)
    g, d = g[keep], d[keep]
    if g.size < 3:
        return None
    x = np.log(np.abs(g - gamma_c))
    y = np.log(d)
    (slope, _), cov = np.polyfit(x, y, 1, cov=True)
    # Delta^2 is linear in gamma near gamma_c: use the points nearest to it,
    # in gamma - gamma_c (gamma itself makes the normal equations singular
    # when the points lie within 1e-9 of a strain of order 1).
    near = np.argsort(np.abs(g - gamma_c))[: max(3, g.size // 2)]
    (a, b), cov2 = np.polyfit(g[near] - gamma_c, d[near] ** 2, 1, cov=True)
    gc = gamma_c - b / a if a != 0 else float("nan")
    # error propagation of -b/a
    with np.errstate(divide="ignore", invalid="ignore"):
        ja = b / a**2
        jb = -1.0 / a
        var = ja**2 * cov2[0, 0] + jb**2 * cov2[1, 1] + 2 * ja * jb * cov2[0, 1]
    return SquareRootFit(
        float(slope),
        float(np.sqrt(max(cov[0, 0], 0.0))),
        float(gc),
        float(np.sqrt(max(var, 0.0))) if np.isfinite(var) else float("nan"),
        float(abs(a)),
        int(g.size),
    )
