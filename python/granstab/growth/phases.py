"""Stages of a kicked unstable packing from M(t) (paper §VII.B, Fig. 7a):
the end of the exponential growth, the plateau, the second instability."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
from .fit import GrowthFit, fit_growth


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
    fit = fit_growth(t, M, power=2) if growth is None else growth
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
