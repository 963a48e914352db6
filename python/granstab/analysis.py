"""Growth rates, phases of the instability and contact statistics of the
dynamics that follows a kick (paper §VI, §VII; docs/physics.md §6).

Which signal has which form. In the linear regime every coordinate moves
as q(t) = e^{omega_i t} (a cos omega_r t + b sin omega_r t) + (decaying
part), the decaying part being e^{-omega_i t} times the same kind of terms.
  * M(t) and A(t) are sums of squares of displacements, purely quadratic:
    M = e^{2 omega_i t} (C0 + C1 cos(2 omega_r t + phi)) + (transient), the
    paper's C e^{2 omega_i t} sin^2(omega_r t + phi) when C0 = C1. Since
    M(t + pi/omega_r) = e^{2 pi omega_i / omega_r} M(t) for the growing part,
    its local maxima are spaced exactly pi / omega_r and their logarithm
    grows exactly as 2 omega_i t: fit_growth(t, M, power=2).
  * P(t) - P(0) (and sigma_xy(t) - sigma_xy(0)) has a linear term g . q in
    the displacement (the pressure's gradient is not zero at equilibrium)
    and a quadratic one. The linear term dominates while the motion is
    small: P - P(0) ~ e^{omega_i t} sin(omega_r t + phi), the paper's
    +-exp(omega_i t) envelope. |P - P(0)| has maxima spaced pi / omega_r
    growing as e^{omega_i t}: fit_growth(t, |P - P(0)|, power=1). The
    quadratic term (e^{2 omega_i t}, with a shift of the mean) takes over
    only if g . q vanishes on the pair's plane, or near the end of the
    linear regime; the fit's window then stops where the envelope bends.
The transient: from q(0) = 0 the growing and decaying spirals start with
equal weight, so the envelope of M is like cosh^2(omega_i t): its log-slope
is 2 omega_i tanh(omega_i t), 5 % low at t = 1.8 / omega_i. The automatic
window leaves that part out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput
from .spectrum import growth_rate as undamped_growth  # omega_i = |Im sqrt(lambda)|, Newtonian

__all__ = [
    "GrowthFit",
    "Phases",
    "contact_margins",
    "contact_number_distribution",
    "contact_pressures",
    "damped_growth",
    "find_maxima",
    "fit_growth",
    "growth_phases",
    "particle_pressures",
    "pdf",
    "pressure_by_z",
    "undamped_growth",
]


# ------------------------------------------------------------ predictions
def damped_growth(lam, eta: float):
    """Roots s of s^2 + eta s + lambda = 0 (the mode exp(s t) of
    q'' = -D q - eta q', damping eta on translations and rotations alike):
    returns (max Re s, |Im s| of that root). For eta = 0 this is
    (omega_i, omega_r). Works elementwise on arrays of lambda. The conjugate
    lambda has the conjugate roots, hence |Im s|."""
    eta = float(eta)
    if not np.isfinite(eta) or eta < 0:
        raise InvalidInput(f"eta: must be finite and >= 0, got {eta}")
    lam = np.asarray(lam, dtype=complex)
    disc = np.sqrt(eta * eta - 4.0 * lam)
    s1, s2 = (-eta + disc) / 2.0, (-eta - disc) / 2.0
    s = np.where(s1.real >= s2.real, s1, s2)
    re, im = s.real, np.abs(s.imag)
    if re.ndim == 0:
        return float(re), float(im)
    return re, im


# ------------------------------------------------------------ growth fits
@dataclass(frozen=True)
class GrowthFit:
    """Result of fit_growth. omega_i: growth rate (log of the envelope grows
    as power * omega_i t; negative when it decays); omega_r: frequency from
    the spacing pi / omega_r of the maxima (nan when not measurable); *_err:
    standard errors from the scatter of the fits' residuals; window: (t0, t1)
    of the maxima used; points: their number; t_max, y_max: every maximum
    found (refined), used or not; used: mask of the maxima in the window;
    intercept: log-envelope at t = 0 of the fitted line; method: "maxima",
    or "samples" (too few maxima: log y fitted directly, no omega_r)."""

    omega_i: float
    omega_i_err: float
    omega_r: float
    omega_r_err: float
    window: tuple
    points: int
    power: float
    intercept: float
    t_max: np.ndarray
    y_max: np.ndarray
    used: np.ndarray
    method: str

    def envelope(self, t):
        """The fitted envelope exp(intercept + power omega_i t)."""
        return np.exp(self.intercept + self.power * self.omega_i * np.asarray(t, float))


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


def fit_growth(
    t,
    y,
    power: float = 2.0,
    window: tuple | None = None,
    tol: float = 0.01,
    slack: float = 0.25,
    min_points: int = 5,
    prominence: float | None = None,
) -> GrowthFit:
    """Growth rate and frequency of an oscillating exponential y(t) >= 0.

    The model: y ~ e^{power omega_i t} g(t) with g of period pi / omega_r
    (power 2 for M(t), A(t); power 1 for |P(t) - P(0)|; see the module
    text). The local maxima of log y (find_maxima) are fitted by a line,
    slope power * omega_i, and their times t_k against their numbers k by
    another, slope pi / omega_r (k counts periods, so a missed maximum does
    not shift the rest). Errors are the least-squares standard errors.

    window: (t0, t1) to use the maxima with t0 <= t_k <= t1. Default:
    automatic, searched from the start (in the first 64, 128, ... maxima,
    doubling until a growing stretch of at least 16 maxima and one e-fold
    ends well inside them; a decay in the whole record), in two steps: (1) the maxima are cut into
    up to 40 blocks; the run of consecutive blocks whose slopes agree
    within `slack` (relative) and that explains the largest change of log y
    is the exponential regime (the transient before it, from the decaying
    spiral and the t^2 start of M, and the plateau after it are left out;
    of two decays the slower, asymptotic one); (2) the run is trimmed from
    its ends until all its maxima lie within `tol` of the line fitted to
    them (log units, default 0.01: a 1 % departure of the envelope from its
    straight line; at least 4 times the scatter of single maxima, from
    second differences), then extended over neighbours within tol,
    repeatedly until stable. At least `min_points` maxima must remain.
    If fewer than min_points maxima are found at all (growth faster than the
    oscillation, or no oscillation), log y itself is fitted in the window
    (method "samples") and omega_r is nan.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1:
        raise InvalidInput(f"t, y: expected two 1-d arrays of the same length, got {t.shape} and {y.shape}")
    power = float(power)
    if not np.isfinite(power) or power <= 0:
        raise InvalidInput(f"power: must be positive, got {power}")
    if window is not None:
        t0, t1 = (float(w) for w in window)
        if not t0 < t1:
            raise InvalidInput(f"window: expected (t0, t1) with t0 < t1, got {window}")
    tk, yk = find_maxima(t, y, prominence)
    if tk.size < min_points:
        return _fit_samples(t, y, power, None if window is None else (t0, t1), tk, yk)
    zk = np.log(yk)
    if window is not None:
        sel = np.flatnonzero((tk >= t0) & (tk <= t1))
        if sel.size < 3:
            raise InvalidInput(f"window: only {sel.size} maxima within {window}")
        lo, hi = sel[0], sel[-1] + 1
    else:
        lo, hi = _auto_window(tk, zk, tol, slack, min_points)
        if hi - lo < min_points:
            raise InvalidInput(
                f"y: no straight stretch of at least {min_points} maxima in the log-envelope "
                f"(found {hi - lo}); pass window=(t0, t1)"
            )
    tw, zw = tk[lo:hi], zk[lo:hi]
    a, b, se, _ = _line(tw, zw)
    omega_r, omega_r_err = _frequency(tw)
    used = np.zeros(tk.size, bool)
    used[lo:hi] = True
    return GrowthFit(
        b / power,
        se / power,
        float(omega_r),
        float(omega_r_err),
        (float(tw[0]), float(tw[-1])),
        int(hi - lo),
        power,
        float(a),
        tk,
        yk,
        used,
        "maxima",
    )


def _fit_samples(t, y, power, window, tk, yk) -> GrowthFit:
    """fit_growth's fallback when there are too few maxima: a line through
    log y itself (in the window), no frequency."""
    good = np.isfinite(y) & (y > 0)
    if window is not None:
        good &= (t >= window[0]) & (t <= window[1])
    if np.count_nonzero(good) < 3:
        raise InvalidInput("y: too few positive samples to fit a growth rate")
    a, b, se, _ = _line(t[good], np.log(y[good]))
    return GrowthFit(
        b / power,
        se / power,
        float("nan"),
        float("nan"),
        (float(t[good][0]), float(t[good][-1])),
        int(np.count_nonzero(good)),
        power,
        a,
        tk,
        yk,
        np.zeros(tk.size, bool),
        "samples",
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


# ---------------------------------------------------------------- phases
@dataclass(frozen=True)
class Phases:
    """Stages of a kicked unstable packing (paper §VII.B), from M(t).
    growth: the fit of the exponential growth (GrowthFit);
    t_end, M_end: end of the exponential growth: the last maximum of M in
      the fitted window, and its value;
    t_plateau, M_plateau: start of the plateau and its level (median M over
      the plateau, nan if none);
    t_second, M_second: onset of the second, system-spanning instability
      (nan if none) and M at that time;
    t_rise: when M first reaches `rise` times the plateau level (nan if never)."""

    growth: GrowthFit
    t_end: float
    M_end: float
    t_plateau: float
    M_plateau: float
    t_second: float
    M_second: float
    t_rise: float


def _running_log_mean(t, z, width):
    """Mean of z over the window [t - width/2, t + width/2] at every t."""
    c = np.concatenate([[0.0], np.cumsum(z)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


def growth_phases(
    t,
    M,
    growth: GrowthFit | None = None,
    smooth: float | None = None,
    plateau_slope: float = 0.1,
    plateau_window: float | None = None,
    rise: float = 100.0,
    onset: float = 3.0,
) -> Phases:
    """The end of the exponential growth, the plateau and the onset of the
    second instability in M(t) (paper §VII.B, Fig. 7a).

    Criteria (all on log M smoothed by a running mean over `smooth` time
    units, default 10 oscillation periods pi / omega_r of the fit, which
    removes the sin^2 oscillation; "plateau level" below is that smoothed
    log M at the plateau's start, its median over `plateau_window`):
    * end of growth: the end of fit_growth's automatic window (where the log
      envelope departs from its straight line by more than its tolerance);
      M_end is the last maximum of M in the window. `growth` may be passed in.
    * plateau: the first time after t_end at which the slope of smoothed
      log M, measured over `plateau_window` (default 3 / omega_i of the
      fit), falls below `plateau_slope` times the growth's log-slope
      2 omega_i; M_plateau is the median of M from there to the rise (or
      to the end).
    * second instability: a sustained rise after the plateau: t_rise is the
      first time at which smoothed M exceeds `rise` (default 100, two
      decades) times the plateau level and stays above it until the end;
      the onset t_second is the last time before t_rise at which smoothed M
      was within a factor `onset` (default 3) of the plateau level.
    """
    t = np.asarray(t, float)
    M = np.asarray(M, float)
    if t.shape != M.shape or t.ndim != 1:
        raise InvalidInput(f"t, M: expected two 1-d arrays of the same length, got {t.shape} and {M.shape}")
    fit = fit_growth(t, M, power=2.0) if growth is None else growth
    t_end = fit.window[1]
    used = np.flatnonzero(fit.used)
    M_end = float(fit.y_max[used[-1]]) if used.size else float(fit.envelope(t_end))
    nan = float("nan")
    period = np.pi / fit.omega_r if np.isfinite(fit.omega_r) and fit.omega_r > 0 else (t[-1] - t[0]) / 100
    smooth = 10 * period if smooth is None else float(smooth)
    rate = 2 * fit.omega_i
    plateau_window = (
        (3.0 / abs(fit.omega_i) if fit.omega_i != 0 else (t[-1] - t[0]) / 10)
        if plateau_window is None
        else float(plateau_window)
    )
    good = M > 0
    tg, zg = t[good], np.log(M[good])
    zs = _running_log_mean(tg, zg, smooth)
    after = tg >= t_end
    t_plat = M_plat = t_sec = M_sec = t_rise = nan
    if np.count_nonzero(after) > 2:
        ta, za = tg[after], zs[after]
        j = np.searchsorted(ta, ta + plateau_window)
        ok = j < ta.size
        slope = np.full(ta.size, np.inf)
        slope[ok] = (za[j[ok]] - za[ok]) / (ta[j[ok]] - ta[ok])
        flat = np.flatnonzero(slope < plateau_slope * rate)
        if flat.size:
            i0 = flat[0]
            t_plat = float(ta[i0])
            # the rise: smoothed M above rise * level from some time to the end
            level0 = np.median(za[i0 : i0 + max(1, np.searchsorted(ta, ta[i0] + plateau_window) - i0)])
            high = za > level0 + np.log(rise)
            if high[-1]:
                k = high.size - 1
                while k > i0 and high[k - 1]:
                    k -= 1
                if k > i0:
                    t_rise = float(ta[k])
                    level = np.median(np.exp(zg[after][i0:k]))
                    M_plat = float(level)
                    within = np.flatnonzero(za[i0:k] <= level0 + np.log(onset))
                    if within.size:
                        s = i0 + within[-1]
                        t_sec, M_sec = float(ta[s]), float(np.exp(za[s]))
            if np.isnan(M_plat):
                M_plat = float(np.median(np.exp(zg[after][i0:])))
    return Phases(fit, float(t_end), M_end, t_plat, M_plat, t_sec, M_sec, t_rise)


# ------------------------------------------------------- contact statistics
def contact_number_distribution(packing_or_z):
    """P(z_i): (z values 0..max, fraction of particles with that many
    contacts), rattlers (z = 0) included."""
    z = packing_or_z.contact_numbers() if hasattr(packing_or_z, "contact_numbers") else np.asarray(packing_or_z)
    z = np.asarray(z).astype(np.int64)
    counts = np.bincount(z)
    return np.arange(counts.size), counts / z.size


def contact_margins(packing) -> dict:
    """How far the contacts are from a change of the force law, the bounds
    of the linear regime of a kick: min_overlap, the smallest delta (a
    contact breaks when the relative normal displacement reaches it);
    min_slip, the smallest (1 - s) t* = t* - |tau| over the contacts below
    the Coulomb threshold (the tangential displacement that brings one to
    it; the smooth law is strongly nonlinear there, dF_t/dtau -> 0); the
    contacts (indices into contact_table) where they occur; max_s, the
    largest s = |tau| / t* below the threshold; sliding, the number at it.
    A kick whose motion reaches these displacements leaves the linear regime
    early, whatever M(t) is."""
    c = packing.contact_table()
    out = {
        "contacts": int(c["i"].size),
        "sliding": int(np.count_nonzero(c["sliding"])),
        "min_overlap": float("nan"),
        "min_overlap_contact": -1,
        "min_slip": float("nan"),
        "min_slip_contact": -1,
        "max_s": float("nan"),
    }
    if c["i"].size == 0:
        return out
    k = int(np.argmin(c["delta"]))
    out.update(min_overlap=float(c["delta"][k]), min_overlap_contact=k)
    below = np.flatnonzero(~np.asarray(c["sliding"], bool) & (c["tstar"] > 0))
    if below.size:
        margin = c["tstar"][below] - np.abs(c["tau"][below])
        j = int(np.argmin(margin))
        out.update(
            min_slip=float(margin[j]),
            min_slip_contact=int(below[j]),
            max_s=float(np.max(np.abs(c["tau"][below]) / c["tstar"][below])),
        )
    return out


def contact_pressures(packing) -> np.ndarray:
    """P_ij = r_ij . F_ij for every contact (packing.contact_table order),
    F_ij the force on i from j and r_ij = r_i - r_j (minimum image). The
    tangential force is orthogonal to r_ij, so P_ij = |r_ij| fn with
    |r_ij| = sigma_i + sigma_j - delta: positive for a repulsive contact.
    Each contact appears twice in the pressure's double sum
    P = (1 / 4L^2) sum_i sum_j r_ij . F_ij (r_ji . F_ji = r_ij . F_ij), so
    sum over contacts of P_ij = 2 L^2 P."""
    c = packing.contact_table()
    r = packing.radii
    return (r[c["i"]] + r[c["j"]] - c["delta"]) * c["fn"]


def particle_pressures(packing) -> np.ndarray:
    """P_i = (1 / 4L^2) sum_j P_ij from contact_pressures (equals
    packing.particle_pressure())."""
    c = packing.contact_table()
    pij = contact_pressures(packing)
    n = packing.n
    return (np.bincount(c["i"], pij, minlength=n) + np.bincount(c["j"], pij, minlength=n)) / (4 * packing.box**2)


def pressure_by_z(packing):
    """Mean particle pressure P_i over the particles with z contacts:
    (z values present, mean P_i, number of particles)."""
    z = np.asarray(packing.contact_numbers()).astype(np.int64)
    pi = packing.particle_pressure()
    zs = np.unique(z)
    means = np.array([pi[z == k].mean() for k in zs])
    counts = np.array([np.count_nonzero(z == k) for k in zs])
    return zs, means, counts


def pdf(values, bins=50, log: bool = False, range=None):
    """Histogram normalized as a density: (bin centres, density). log=True
    uses logarithmic bins (positive values only), as for the tail of P_ij."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if log:
        v = v[v > 0]
        if v.size == 0:
            return np.zeros(0), np.zeros(0)
        lo, hi = (v.min(), v.max()) if range is None else range
        edges = np.geomspace(lo, hi * (1 + 1e-12), int(bins) + 1)
        h, e = np.histogram(v, bins=edges, density=True)
        return np.sqrt(e[:-1] * e[1:]), h
    h, e = np.histogram(v, bins=bins, density=True, range=range)
    return 0.5 * (e[:-1] + e[1:]), h
