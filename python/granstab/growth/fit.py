"""fit_growth: the growth rate and frequency of a kicked pair's observable,
with an error bar, a goodness of fit and a verdict on whether the data
show an exponential at all (docs/physics.md §6).

Steps: (1) a coarse window and rate from the running maximum of |y| (from
the start for a growth, from the end for a decay): the stretch of its log
whose slope is steady and that explains the largest change; (2) a first
frequency from the spectrum of y with that growth divided out; (3) a grid
and a least-squares fit of the linear-theory form (linear_theory.py);
(4) the window moved to the longest stretch where the fitted form explains
y to `tol` of its envelope (averaged over one period, so that noise does
not end it), refitting until the window is stable; (5) the envelope method
(envelope.py) as an independent cross-check.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._arrays import count, float_array, real_number
from ..errors import InvalidInput
from .envelope import EnvelopeFit, _coarse_run, _line, envelope_fit, find_maxima
from .linear_theory import ModelFit, fit_model, grid_start

#: at least this many e-folds of y in the window, and |omega_i| this many
#: standard errors from 0, for the data to count as an exponential
MIN_EFOLDS = 1.0
MIN_SIGNIFICANCE = 5.0
#: largest rms misfit, relative to the envelope, of a supported fit
MAX_MISFIT = 0.3
#: smallest fraction of the window where the fitted form explains y to the
#: tolerance (averaged over a period), for a supported fit
MIN_EXPLAINED = 0.9


@dataclass(frozen=True)
class GrowthFit:
    """Result of fit_growth.

    omega_i, omega_i_err: growth rate (y's envelope grows as
      e^{power omega_i t}; negative for a decay) and its standard error;
    omega_r, omega_r_err: frequency (nan when no oscillation is seen);
    window: (t0, t1) of the samples fitted; points: their number;
    efolds: power |omega_i| (t1 - t0), the change of log y explained;
    misfit: rms of (y - model) / envelope in the window (goodness of fit);
    explained: fraction of the window where the model explains y to the
      tolerance, its residual averaged over a period (fit_growth's `tol`);
    supported: whether the data show an exponential (efolds >= MIN_EFOLDS,
      |omega_i| >= MIN_SIGNIFICANCE errors, misfit <= MAX_MISFIT, explained
      >= MIN_EXPLAINED); reason: why not ("" when supported);
    method: "linear-theory" (oscillating form) or "monotone" (no oscillation);
    model: the fitted form (callable on t); envelope_check: the envelope
      method's own fit (None when it finds too few maxima);
    t_max, y_max: every local maximum of y found; used: those in the window;
    intercept: log of the envelope at t = 0."""

    omega_i: float
    omega_i_err: float
    omega_r: float
    omega_r_err: float
    window: tuple[float, float]
    points: int
    power: int
    efolds: float
    misfit: float
    explained: float
    supported: bool
    reason: str
    method: str
    model: ModelFit
    envelope_check: EnvelopeFit | None
    t_max: np.ndarray
    y_max: np.ndarray
    used: np.ndarray
    intercept: float

    def envelope(self, t):
        """The fitted envelope of the growing part, exp(intercept + power omega_i t)."""
        return np.exp(self.intercept + self.power * self.omega_i * np.asarray(t, float))


def _checked(t, y, power, window, tol, slack, min_points, prominence):
    t = float_array("t", t, (None,))
    y = float_array("y", y, (None,))
    if t.shape != y.shape:
        raise InvalidInput(f"t, y: expected two 1-d arrays of the same length, got {t.shape} and {y.shape}")
    if t.size < 8:
        raise InvalidInput(f"t: at least 8 samples are needed, got {t.size}")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise InvalidInput(f"t: must be strictly increasing (t[{k}] = {t[k]}, t[{k + 1}] = {t[k + 1]})")
    if isinstance(power, bool) or power not in (1, 2):
        raise InvalidInput(f"power: 2 for a quadratic observable (M, A), 1 for a linear one (P - P(0)), got {power!r}")
    if window is not None:
        try:
            t0, t1 = (real_number("window", w) for w in window)
        except TypeError:
            raise InvalidInput(f"window: expected (t0, t1), got {window!r}") from None
        if not t0 < t1:
            raise InvalidInput(f"window: expected (t0, t1) with t0 < t1, got {window}")
        window = (t0, t1)
    tol = real_number("tol", tol, positive=True)
    slack = real_number("slack", slack, positive=True)
    min_points = count("min_points", min_points, minimum=3)
    if prominence is not None:
        prominence = real_number("prominence", prominence, minimum=0.0)
    return t, y, int(power), window, tol, slack, min_points, prominence


def _coarse(t, a, power, slack):
    """Coarse (lo, hi, omega_i) from the running maximum of a = |y|, for a
    growth (the steady stretch of log max_{t' <= t} a that explains the most
    change) and for a decay (the same of log max_{t' >= t} a): a list of
    both, the one explaining more first."""
    pick = np.unique(np.linspace(0, t.size - 1, min(t.size, 400)).astype(int))
    positive = a[a > 0]
    floor = np.min(positive) if positive.size else 1e-300  # M(0) = 0 is no growth from -inf
    found = []
    for direction in (1, -1):
        run = np.maximum.accumulate(a[::direction])[::direction]
        z = np.log(np.maximum(run, floor))[pick]
        tp = t[pick]
        lo, hi = _coarse_run(tp, z, slack)
        hi = max(hi, lo + 2)
        slope = _line(tp[lo:hi], z[lo:hi])[1] if hi - lo >= 3 else 0.0
        change = abs(slope) * (tp[hi - 1] - tp[lo])
        found.append((change, int(pick[lo]), int(pick[min(hi, pick.size) - 1]) + 1, slope / power))
    found.sort(key=lambda f: -f[0])
    return [f[1:] for f in found]


def _first_frequency(t, y, power, omega_i):
    """omega_r from the peak of the spectrum of y e^{-power omega_i t} (on a
    uniform grid, Hann window), or None when that signal does not oscillate."""
    grid = np.linspace(t[0], t[-1], max(64, min(8192, 4 * t.size)))
    d = np.interp(grid, t, y) * np.exp(-power * omega_i * (grid - grid[-1]))
    mean = np.mean(d)
    wiggle = d - mean
    if np.std(wiggle) < 0.02 * max(abs(mean), 1e-300) or np.std(wiggle) == 0:
        return None
    spec = np.abs(np.fft.rfft(wiggle * np.hanning(grid.size)))
    spec[0] = 0.0
    k = int(np.argmax(spec))
    if k == 0:
        return None
    if 0 < k < spec.size - 1:  # parabolic refinement of the peak
        a, b, c = np.log(spec[k - 1 : k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c < 0 else k
    omega = 2 * np.pi * k / (grid[-1] - grid[0]) * (grid.size - 1) / grid.size
    return omega / power


def _run_within(good, lo, hi):
    """The longest run of True in `good` that meets [lo, hi); (lo, hi) if none."""
    d = np.diff(np.concatenate([[0], good.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    meet = (ends > lo) & (starts < hi)
    if not np.any(meet):
        return lo, hi
    k = int(np.argmax(np.where(meet, ends - starts, -1)))
    return int(starts[k]), int(ends[k])


def _smoothed(t, x, width):
    """Running mean of x over [t - width/2, t + width/2]."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


def _departure(t, y, fit: ModelFit, lo, hi, tol):
    """Samples where the fitted form explains y to tol_eff of its envelope,
    the residual averaged over one period or a quarter e-fold, whichever is
    longer. tol_eff = max(tol, 5 x the noise left after averaging): the
    noise of single samples from second differences of the residual inside
    [lo, hi) (which cancel a smooth misfit, so a wrong form is not taken
    for noise), over the square root of the samples averaged."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        rho = (y - fit(t)) / fit.envelope(t)
    finite = np.isfinite(rho) & (np.abs(rho) < 1e100)  # beyond: the form fails there anyway
    width = 0.25 / max(fit.power * abs(fit.omega_i), 1e-300)
    if fit.oscillating and np.isfinite(fit.omega_r) and fit.omega_r > 0:
        width = max(width, (np.pi if fit.power == 2 else 2 * np.pi) / fit.omega_r)
    width = min(width, 0.25 * (t[hi - 1] - t[lo]))
    smooth = _smoothed(t, np.where(finite, rho, 0.0), width)
    smooth[_smoothed(t, (~finite).astype(float), width) > 0] = np.inf
    per = np.maximum(np.searchsorted(t, t + width / 2) - np.searchsorted(t, t - width / 2), 1)
    d2 = np.diff(rho[lo:hi], 2)
    d2 = d2[np.isfinite(d2)]
    sigma = 1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0) if d2.size else np.inf
    tol_eff = max(tol, 5.0 * sigma / np.sqrt(np.median(per[lo:hi])))
    return finite & (np.abs(smooth) <= tol_eff), rho


def fit_growth(
    t,
    y,
    power: int = 2,
    window: tuple | None = None,
    tol: float = 0.002,
    slack: float = 0.25,
    min_points: int = 5,
    prominence: float | None = None,
) -> GrowthFit:
    """Growth rate omega_i and frequency omega_r of an observable y(t) of a
    kicked pair, by least squares of the linear-theory form
    (linear_theory.py): power 2 for quadratic observables (M(t), A(t)),
    power 1 for linear ones (P(t) - P(0), signed; an absolute value
    |P - P(0)| is fitted through its square, which is quadratic).

    window: (t0, t1) to fit exactly the samples in it; default automatic
    (module text): the longest stretch where the fitted form explains y to
    `tol` of its envelope (averaged over a period; at least 4 times the
    scatter that remains after averaging, so noisy data are not cut short).
    slack: relative agreement of block slopes in the coarse first window.
    min_points, prominence: of the envelope method's maxima (cross-check).

    Never raises for data that do not grow: the result says so
    (`supported`, `reason`). InvalidInput for malformed input."""
    t, y, power, window, tol, slack, min_points, prominence = _checked(
        t, y, power, window, tol, slack, min_points, prominence
    )
    tk, yk = find_maxima(t, np.abs(y), prominence)
    if power == 1 and np.all(y >= 0):  # |x| of a linear observable: x^2 is quadratic
        inner = fit_growth(t, y * y, 2, window, 2 * tol, slack, min_points, prominence)
        return _with_envelope(inner, tk, yk, 1, tol, slack, min_points, halve=True)
    if window is not None:
        inside = np.flatnonzero((t >= window[0]) & (t <= window[1]))
        if inside.size < 8:
            raise InvalidInput(f"window: only {inside.size} samples within {window} (at least 8 are needed)")
        lo, hi = int(inside[0]), int(inside[-1]) + 1
        omega_i0 = _line(t[lo:hi], np.log(np.maximum(np.abs(y[lo:hi]), 1e-300)))[1] / power
        fit, lo, hi = _fit_window(t, y, power, lo, hi, omega_i0, tol, adapt=False)
        return _with_envelope(_result(t, y, fit, lo, hi, tk, yk, power, tol), tk, yk, power, tol, slack, min_points)
    best = None
    env = envelope_fit(tk, yk, power, None, max(tol, 0.01), slack, min_points)
    tried = set()
    for lo, hi, omega_i0 in _candidates(t, y, power, slack, env):
        if (lo, hi) in tried:
            continue
        tried.add((lo, hi))
        fit, lo, hi = _fit_window(t, y, power, lo, hi, omega_i0, tol, adapt=True)
        result = _result(t, y, fit, lo, hi, tk, yk, power, tol)
        # the form that explains the data over the most e-folds wins; of two
        # decays, the slower (the asymptotic one, which the faster hide early on)
        pace = result.efolds if result.omega_i > 0 else -abs(result.omega_i)
        score = (result.supported, result.explained >= MIN_EXPLAINED, result.omega_i > 0, pace)
        if best is None or score > best[0]:
            best = (score, result)
        if result.supported and hi - lo == t.size:
            break  # the whole record is explained: no other start can do better
    assert best is not None
    return replace(best[1], envelope_check=env)


def _candidates(t, y, power, slack, env):
    """First windows (lo, hi, omega_i0) to start from: the coarse stretch of
    the running maximum, the first half, three quarters and all of the
    record (a kick along a pair is linear from the start), for a decay its
    last three quarters and half, and the envelope method's window."""
    (lo, hi, wi), (dlo, dhi, dwi) = _coarse(t, np.abs(y), power, slack)
    out = [(0, t.size, wi), (lo, hi, wi)] + [(0, int(f * t.size), wi) for f in (0.5, 0.75)]
    for w in (wi, dwi):
        if w < 0:  # a decay: its slowest mode shows last, once the faster ones are gone
            out += [(dlo, dhi, w)] + [(int(f * t.size), t.size, w) for f in (0.25, 0.5)]
    if env is not None:
        a, b = np.searchsorted(t, env.window[0]), np.searchsorted(t, env.window[1], side="right")
        if b - a >= 8:
            out.append((int(a), int(b), env.omega_i))
    return out


def _initial(t, y, power, lo, hi, omega_i0):
    """First (omega_i, omega_r, oscillating) on [lo, hi)."""
    span = t[hi - 1] - t[lo]
    if not np.isfinite(omega_i0) or abs(omega_i0) * span < 1e-3:
        omega_i0 = 1e-3 / span
    wr = _first_frequency(t[lo:hi], y[lo:hi], power, omega_i0)
    if wr is None:
        return omega_i0, float("nan"), False
    return omega_i0, wr, True


def _fit_window(t, y, power, lo, hi, omega_i0, tol, adapt):
    """Fit on [lo, hi), then (adapt) move the window to where the fit holds
    and refit, until the window is stable (at most 8 rounds); windows of
    more than CHOSEN_THINNED samples are chosen on thinned fits (MAX_SAMPLES),
    the last one then polished on all its samples."""
    wi, wr, osc = _initial(t, y, power, lo, hi, omega_i0)
    start = grid_start(t[lo:hi], y[lo:hi], _weights(t[lo:hi], power, wi), power, osc, wi, wr, t[hi - 1], t[lo])
    fit = _fit_on(t, y, power, osc, start, lo, hi, polish=not adapt or hi - lo <= CHOSEN_THINNED)
    if not adapt:
        return fit, lo, hi
    seen = {(lo, hi)}
    for _ in range(8):
        good, _ = _departure(t, y, fit, lo, hi, tol)
        nlo, nhi = _run_within(good, lo, hi)
        if nhi - nlo < 8 or (nlo, nhi) in seen:
            break
        seen.add((nlo, nhi))
        lo, hi = nlo, nhi
        fit = _fit_on(t, y, power, osc, (fit.omega_i, fit.omega_r), lo, hi, polish=hi - lo <= CHOSEN_THINNED)
    if hi - lo > CHOSEN_THINNED:
        fit = fit_model(t[lo:hi], y[lo:hi], power, osc, _rates(fit), t[hi - 1], t[lo], max_nfev=15)[0]
    return fit, lo, hi


#: a window longer than this is fitted first on every k-th sample (the
#: frequency is known well enough from the grid that no alias is reached),
#: then polished on all of them
MAX_SAMPLES = 3000
#: windows longer than this are chosen on the thinned fits alone (polishing
#: each costs a minute at 1e5 samples); shorter ones on polished fits
CHOSEN_THINNED = 20000


def _fit_on(t, y, power, osc, start, lo, hi, polish: bool = True) -> ModelFit:
    """fit_model on [lo, hi), on MAX_SAMPLES of them first when longer,
    then (polish) on all of them."""
    n = hi - lo
    if n > MAX_SAMPLES:
        idx = np.unique(np.linspace(lo, hi - 1, MAX_SAMPLES).astype(int))
        thinned = fit_model(t[idx], y[idx], power, osc, start, t[hi - 1], t[lo])[0]
        if not polish:
            return thinned
        return fit_model(t[lo:hi], y[lo:hi], power, osc, _rates(thinned), t[hi - 1], t[lo], max_nfev=15)[0]
    return fit_model(t[lo:hi], y[lo:hi], power, osc, start, t[hi - 1], t[lo])[0]


def _rates(fit: ModelFit) -> tuple[float, float]:
    return fit.omega_i, fit.omega_r


def _weights(t, power, omega_i):
    return np.exp(-power * omega_i * (t - t[-1]))


def _result(t, y, fit: ModelFit, lo, hi, tk, yk, power, tol) -> GrowthFit:
    t0, t1 = float(t[lo]), float(t[hi - 1])
    rho = (y[lo:hi] - fit(t[lo:hi])) / fit.envelope(t[lo:hi])
    misfit = float(np.sqrt(np.mean(rho * rho)))
    efolds = float(power * abs(fit.omega_i) * (t1 - t0))
    reasons = []
    if efolds < MIN_EFOLDS:
        reasons.append(f"{efolds:.2g} e-folds in the window (< {MIN_EFOLDS:g})")
    if not abs(fit.omega_i) >= MIN_SIGNIFICANCE * fit.omega_i_err:
        reasons.append(f"omega_i = {fit.omega_i:.3g} +- {fit.omega_i_err:.2g} (< {MIN_SIGNIFICANCE:g} errors from 0)")
    if not misfit <= MAX_MISFIT:
        reasons.append(f"misfit {misfit:.2g} of the envelope (> {MAX_MISFIT:g})")
    scale = float(np.max(np.abs(y[lo:hi])))
    if not fit.amplitude() <= 100 * scale:
        reasons.append(f"cancelling terms (growing part {fit.amplitude():.2g} against max |y| = {scale:.2g})")
    explained = float(np.mean(_departure(t, y, fit, lo, hi, tol)[0][lo:hi]))
    if not explained >= MIN_EXPLAINED:
        reasons.append(f"the form explains y in {explained:.0%} of its window (< {MIN_EXPLAINED:.0%})")
    amp = fit.amplitude()
    intercept = float(np.log(amp) - power * fit.omega_i * fit.t_ref) if amp > 0 else float("-inf")
    return GrowthFit(
        fit.omega_i,
        fit.omega_i_err,
        fit.omega_r,
        fit.omega_r_err,
        (t0, t1),
        hi - lo,
        power,
        efolds,
        misfit,
        explained,
        not reasons,
        "; ".join(reasons),
        "linear-theory" if fit.oscillating else "monotone",
        fit,
        None,
        tk,
        yk,
        (tk >= t0) & (tk <= t1),
        intercept,
    )


def _with_envelope(fit: GrowthFit, tk, yk, power, tol, slack, min_points, halve=False) -> GrowthFit:
    """fit with the envelope method's cross-check (and, for a squared linear
    observable, the rates and window of y itself: omega_i unchanged, power 1)."""
    check = envelope_fit(tk, yk, power, None, max(tol, 0.01), slack, min_points)
    if not halve:
        return replace(fit, envelope_check=check)
    return replace(
        fit,
        power=1,
        efolds=fit.efolds / 2,
        intercept=fit.intercept / 2,
        envelope_check=check,
        t_max=tk,
        y_max=yk,
        used=(tk >= fit.window[0]) & (tk <= fit.window[1]),
    )
