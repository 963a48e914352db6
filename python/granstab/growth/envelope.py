"""The envelope method: growth rate and frequency from the local maxima of
an oscillating exponential (docs/physics.md §6).

The local maxima of log y are spaced pi / omega_r and, for M(t) and A(t),
grow exactly as 2 omega_i t (the growing part satisfies
M(t + pi / omega_r) = e^{2 pi omega_i / omega_r} M(t)); for |P - P(0)| as
omega_i t. A line through the log-maxima in the straight stretch of the
log-envelope gives omega_i, a line through their times against their
numbers gives omega_r. It needs several maxima in that stretch: when the
growth is fast against the oscillation there are too few, and
growth.fit_growth relies on the least-squares fit of the linear-theory form
instead (linear_theory.py), keeping this method as its cross-check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EnvelopeFit:
    """Line through the log-maxima: omega_i (slope / power) and omega_r
    (from the spacing), their least-squares standard errors, the window
    (t0, t1) of the maxima used and their number, the intercept of the line
    (log-envelope at t = 0)."""

    omega_i: float
    omega_i_err: float
    omega_r: float
    omega_r_err: float
    window: tuple[float, float]
    points: int
    intercept: float


def _line(x, y):
    """Least squares y = a + b x: (a, b, se_b, residuals)."""
    n = x.size
    xm, ym = x.mean(), y.mean()
    sxx = np.sum((x - xm) ** 2)
    b = np.sum((x - xm) * (y - ym)) / sxx
    a = ym - b * xm
    r = y - a - b * x
    se = np.sqrt(np.sum(r * r) / (n - 2) / sxx) if n > 2 else float("nan")
    return a, b, se, r


def find_maxima(t, y, prominence: float | None = None):
    """Local maxima of log y, refined by a parabola through the three samples
    around each (in log y, where the growing oscillation is smooth).
    prominence: minimal prominence in log units (default: 0.1 times the 90th
    percentile of the prominences of all local maxima, which drops the
    ripples of noise and keeps one maximum per oscillation). Returns
    (t_max, y_max)."""
    from scipy.signal import find_peaks

    t = np.asarray(t, float)
    y = np.asarray(y, float)
    good = np.isfinite(y) & (y > 0) & np.isfinite(t)
    t, z = t[good], np.log(y[good])
    if z.size < 3:
        return np.zeros(0), np.zeros(0)
    idx, props = find_peaks(z, prominence=0.0)
    if idx.size == 0:
        return np.zeros(0), np.zeros(0)
    prom = props["prominences"]
    if prominence is None:
        prominence = 0.1 * np.percentile(prom, 90)
    idx = idx[prom >= prominence]
    z0, z1, z2 = z[idx - 1], z[idx], z[idx + 1]
    h0, h1 = t[idx] - t[idx - 1], t[idx + 1] - t[idx]
    # parabola through (-h0, z0), (0, z1), (h1, z2)
    a = (h0 * (z2 - z1) + h1 * (z0 - z1)) / (h0 * h1 * (h0 + h1))
    b = (h0 * h0 * (z2 - z1) - h1 * h1 * (z0 - z1)) / (h0 * h1 * (h0 + h1))
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(a < 0, -b / (2 * a), 0.0)
    dt = np.clip(dt, -h0, h1)
    return t[idx] + dt, np.exp(z1 + b * dt + a * dt * dt)


def _coarse_run(tk, zk, slack):
    """The exponential regime, coarsely: the maxima are cut into up to 40
    blocks; among the runs of consecutive blocks whose slopes agree within
    `slack`, the one that explains the largest change of log y wins (against
    the transient before it and the plateau after it). If that run decays,
    the runs explaining at least half as much compete and the slowest decay
    wins (it is the asymptotic one)."""
    m = tk.size
    nb = int(np.clip(m // 4, 1, 40))
    edges = np.linspace(0, m, nb + 1).astype(int)
    slopes, errs = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a >= 3:
            _, s, se, _ = _line(tk[a:b], zk[a:b])
        else:
            s, se = (zk[b - 1] - zk[a]) / (tk[b - 1] - tk[a]), np.inf
        slopes.append(s)
        errs.append(se if np.isfinite(se) else 0.0)
    slopes, errs = np.array(slopes), np.array(errs)
    # a block whose own slope is not determined to `slack` is no part of a
    # straight stretch (the erratic maxima after the linear regime)
    usable = errs <= slack * np.abs(slopes)
    runs = []
    for i in range(nb):
        for j in range(i + 1, nb + 1):
            if not usable[j - 1]:
                break
            s = slopes[i:j]
            med = np.median(s)
            if np.all(np.abs(s - med) <= slack * abs(med) + 2 * errs[i:j]):
                runs.append((abs(med) * (tk[edges[j] - 1] - tk[edges[i]]), med, i, j))
    if not runs:
        return 0, m
    best = max(runs)
    if best[1] < 0:
        best = max((r for r in runs if r[0] >= 0.5 * best[0]), key=lambda r: (r[1], r[0]))
    return edges[best[2]], edges[best[3]]


def _noise(zk):
    """Scatter of single maxima about a smooth envelope, from second
    differences (which cancel the envelope's slope and curvature)."""
    if zk.size < 5:
        return 0.0
    d2 = np.diff(zk, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def _theil_sen(x, y, max_points=200):
    """Median of pairwise slopes and the median intercept (on at most
    max_points evenly spaced points)."""
    if x.size > max_points:
        pick = np.linspace(0, x.size - 1, max_points).astype(int)
        x, y = x[pick], y[pick]
    i, j = np.triu_indices(x.size, 1)
    b = float(np.median((y[j] - y[i]) / (x[j] - x[i])))
    return float(np.median(y - b * x)), b


def _refine_window(tk, zk, lo, hi, tol, min_points):
    """Move [lo, hi) to the longest run of consecutive maxima meeting it
    that lies within tol_eff of the line fitted to it (Theil-Sen first,
    least squares after), refitting until the window is stable;
    tol_eff = max(tol, 4 x the scatter of single maxima)."""
    tol_eff = max(tol, 4.0 * _noise(zk[lo:hi]))
    seen = set()
    for it in range(100):
        if hi - lo < max(min_points, 3) or (lo, hi) in seen:
            break
        seen.add((lo, hi))
        # the first line is robust (Theil-Sen) against curved ends of the run
        a, b = _theil_sen(tk[lo:hi], zk[lo:hi]) if it == 0 else _line(tk[lo:hi], zk[lo:hi])[:2]
        res = np.abs(zk - a - b * tk) <= tol_eff
        # runs of consecutive maxima within tol_eff; the longest that meets [lo, hi)
        d = np.diff(np.concatenate([[0], res.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        meet = (ends > lo) & (starts < hi)
        if not np.any(meet):
            break
        k = np.argmax(np.where(meet, ends - starts, -1))
        lo, hi = int(starts[k]), int(ends[k])
    return lo, hi


def _auto_window(tk, zk, tol, slack, min_points):
    """The straight stretch of the log-envelope, searched from the start:
    the window is found in the first L maxima, L = 64, 128, ... doubling
    until a growing stretch of at least 16 maxima and one e-fold ends well
    inside them (so a long record of the nonlinear regime after it does not
    dilute the search; shorter stretches may be beats of stable modes). A decay is searched in the whole record (its
    slowest decay comes last)."""
    m = tk.size
    length = min(m, 64)
    while True:
        lo, hi = _coarse_run(tk[:length], zk[:length], slack)
        lo, hi = _refine_window(tk[:length], zk[:length], lo, hi, tol, min_points)
        if length == m:
            break
        inside = hi - lo >= max(min_points, 16) and hi <= length - max(3, length // 8)
        if inside:
            slope = _line(tk[lo:hi], zk[lo:hi])[1]
            if slope > 0 and slope * (tk[hi - 1] - tk[lo]) >= 1.0:
                break
        length = min(m, 2 * length)
    return lo, hi


def envelope_fit(
    tk: np.ndarray,
    yk: np.ndarray,
    power: float,
    window: tuple[float, float] | None,
    tol: float,
    slack: float,
    min_points: int,
) -> EnvelopeFit | None:
    """The envelope method on the maxima (tk, yk) of find_maxima: in
    `window` if given, else in the automatic window (_auto_window). None
    when fewer than min_points maxima remain."""
    if tk.size < min_points:
        return None
    zk = np.log(yk)
    if window is not None:
        sel = np.flatnonzero((tk >= window[0]) & (tk <= window[1]))
        if sel.size < max(min_points, 3):
            return None
        lo, hi = int(sel[0]), int(sel[-1]) + 1
    else:
        lo, hi = _auto_window(tk, zk, tol, slack, min_points)
        if hi - lo < min_points:
            return None
    tw, zw = tk[lo:hi], zk[lo:hi]
    a, b, se, _ = _line(tw, zw)
    omega_r, omega_r_err = _frequency(tw)
    return EnvelopeFit(
        float(b / power), float(se / power), omega_r, omega_r_err, (float(tw[0]), float(tw[-1])), hi - lo, float(a)
    )


def _frequency(tw) -> tuple[float, float]:
    """omega_r and its error from the times of consecutive maxima: they are
    numbered by whole periods (a missed maximum does not shift the rest)
    and fitted by a line of slope pi / omega_r."""
    spacing = np.median(np.diff(tw))
    kk = np.round((tw - tw[0]) / spacing)
    if np.unique(kk).size < 3:
        return float("nan"), float("nan")
    _, period, period_err, _ = _line(kk, tw)
    return float(np.pi / period), float(np.pi * period_err / period**2)
