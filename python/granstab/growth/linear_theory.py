"""The linear-theory form of a kicked pair's observables, fitted by
nonlinear least squares (docs/physics.md §6).

In the linear regime every coordinate is q(t) = e^{omega_i t} (a cos omega_r t
+ b sin omega_r t) plus terms that decay relative to it. Hence
  * a quadratic observable (M, A; power 2) is
      y = e^{2 omega_i t} (c1 + c2 cos 2 omega_r t + c3 sin 2 omega_r t)
          + (c4 + c5 cos 2 omega_r t + c6 sin 2 omega_r t)
          + e^{-2 omega_i t} (c7 + c8 cos 2 omega_r t + c9 sin 2 omega_r t),
    the second bracket being the cross term of the growing and the decaying
    spiral, the third the decaying spiral itself (exact without damping; with
    damping both decay faster and these columns only approximate them);
  * a linear observable (P - P(0); power 1) is
      y = e^{omega_i t} (c1 cos omega_r t + c2 sin omega_r t) + c3
          + c4 e^{2 omega_i t} + e^{-omega_i t} (c5 cos omega_r t + c6 sin omega_r t),
    c4 the mean shift of its second-order part (the pressure's Hessian
    along the plane) late in the linear regime; that part's oscillation at
    2 omega_r is left out, because with it (omega_i / 2, omega_r / 2) would
    reproduce the first-order part exactly.
Without oscillation (growth faster than any visible period) the cos and
sin columns are dropped. The model is linear in the c's: for given
(omega_i, omega_r) they follow from a weighted linear least-squares problem
(variable projection), and scipy.optimize.least_squares moves the two
rates. Residuals are weighted by the growing envelope, so every part of the
window counts alike under multiplicative noise; the covariance is the
sandwich (heteroscedasticity-robust) estimate from the full Jacobian, so the
error bars follow the scatter actually present.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lstsq
from scipy.optimize import least_squares


@dataclass(frozen=True)
class ModelFit:
    """(omega_i, omega_r) with standard errors; coefficients c of the
    columns of `basis`; the residual weights' reference time t_ref (the
    growing column is e^{power omega_i (t - t_ref)}); oscillating: whether
    the cos/sin columns are present; mirror: whether the decaying
    spiral's columns are (for a growth only: the model is symmetric under
    omega_i -> -omega_i with them, so omega_i is kept > 0)."""

    omega_i: float
    omega_i_err: float
    omega_r: float
    omega_r_err: float
    coefficients: np.ndarray
    power: int
    t_ref: float
    t_phase: float
    oscillating: bool
    mirror: bool

    def columns(self, t) -> np.ndarray:
        return basis(
            np.asarray(t, float),
            self.omega_i,
            self.omega_r,
            self.power,
            self.t_ref,
            self.t_phase,
            self.oscillating,
            self.mirror,
        )

    def __call__(self, t) -> np.ndarray:
        """The fitted y(t)."""
        return self.columns(t) @ self.coefficients

    def amplitude(self) -> float:
        """Envelope of the growing part at t_ref: |c1| + |(c2, c3)| (power 2),
        |(c1, c2)| (power 1)."""
        c = self.coefficients
        if self.power == 2:
            return float(abs(c[0]) + (np.hypot(c[1], c[2]) if self.oscillating else 0.0))
        return float(np.hypot(c[0], c[1]) if self.oscillating else abs(c[0]))

    def envelope(self, t) -> np.ndarray:
        """The growing part's envelope, amplitude() e^{power omega_i (t - t_ref)}."""
        return self.amplitude() * np.exp(self.power * self.omega_i * (np.asarray(t, float) - self.t_ref))


def basis(t, omega_i, omega_r, power, t_ref, t_phase, oscillating, mirror) -> np.ndarray:
    """Columns of the model (module text), the growing one normalized to 1
    at t_ref, the decaying one at t_phase (the window's start)."""
    g = np.exp(power * omega_i * (t - t_ref))
    h = np.exp(-power * omega_i * (t - t_phase))
    one = np.ones_like(t)
    if not oscillating:
        return np.column_stack([g, one] if power == 2 else [g, one, g * g])
    ph = power * omega_r * (t - t_phase)
    c, s = np.cos(ph), np.sin(ph)
    if power == 2:
        cols = [g, g * c, g * s, one, c, s] + ([h, h * c, h * s] if mirror else [])
    else:
        cols = [g * c, g * s, one, g * g] + ([h * c, h * s] if mirror else [])
    return np.column_stack(cols)


def _solve_linear(B, y, w):
    """Weighted linear least squares with column scaling: (c, weighted residual)."""
    Bw = B * w[:, None]
    norms = np.linalg.norm(Bw, axis=0)
    norms[norms == 0] = 1.0
    c = lstsq(Bw / norms, y * w, lapack_driver="gelsy", check_finite=False)[0]
    c = c / norms
    return c, (y - B @ c) * w


def _projected_residual(rates, t, y, w, power, t_ref, t_phase, oscillating, mirror):
    B = basis(t, rates[0], rates[1], power, t_ref, t_phase, oscillating, mirror)
    return _solve_linear(B, y, w)[1]


def _monotone_residual(x, *args):
    return _projected_residual((x[0], 0.0), *args)


def grid_start(t, y, w, power, oscillating, omega_i0, omega_r0, t_ref, t_phase):
    """The best (omega_i, omega_r) on a coarse grid around the first guesses
    (0.3 to 2 times omega_i0; 0.4 to 2.5 times omega_r0), by the projected
    residual on at most 400 samples (mirror columns for a growth)."""
    mirror = omega_i0 > 0
    pick = np.linspace(0, t.size - 1, min(t.size, 400)).astype(int)
    ts, ys, ws = t[pick], y[pick], w[pick]
    gi = omega_i0 * np.geomspace(0.3, 2.0, 13)
    gr = omega_r0 * np.geomspace(0.4, 2.5, 37) if oscillating else np.array([omega_r0])
    best, start = np.inf, (omega_i0, omega_r0)
    for wr in gr:
        for wi in gi:
            r = _projected_residual((wi, wr), ts, ys, ws, power, t_ref, t_phase, oscillating, mirror)
            cost = float(r @ r)
            if cost < best:
                best, start = cost, (wi, wr)
    return start


def fit_model(t, y, power, oscillating, start, t_ref, t_phase, max_nfev=60) -> tuple[ModelFit, np.ndarray]:
    """Least-squares fit from `start` = (omega_i, omega_r) on the samples
    (t, y); weights 1 / (the growing envelope), refreshed once with the
    fitted rate; at most max_nfev evaluations each. Returns the fit and
    the weighted residuals."""
    rates = np.array(start, float)
    scale_t = max(t[-1] - t[0], 1e-300)
    # the growing column stays finite over the window, the frequency
    # positive, and a growth stays a growth (module text: mirror)
    wi_max = 300.0 / (power * scale_t)
    mirror = rates[0] > 0
    rates[0] = np.clip(rates[0], -0.99 * wi_max, 0.99 * wi_max)
    # at least one period of the fastest oscillation in the window (else the
    # cos and sin columns are indistinguishable from the growth)
    wr_min = max(0.2 * rates[1], np.pi / scale_t) if oscillating else 0.0
    if oscillating:
        rates[1] = max(rates[1], 1.01 * wr_min)
    lower = np.array([1e-9 / scale_t if mirror else -wi_max, wr_min])
    upper = np.array([wi_max if mirror else 0.0, max(5.0 * rates[1], 2 * wr_min) if oscillating else 1.0])
    for _ in range(2):
        w = 1.0 / np.exp(power * rates[0] * (t - t_ref))
        amp = np.max(np.abs(y * w))
        w = w / (amp if amp > 0 else 1.0)
        x_scale = np.array([1.0 / scale_t, 1.0 / scale_t])
        if oscillating:
            sol = least_squares(
                _projected_residual,
                rates,
                args=(t, y, w, power, t_ref, t_phase, oscillating, mirror),
                bounds=(lower, upper),
                x_scale=x_scale,
                max_nfev=max_nfev,
                xtol=1e-11,
                ftol=1e-11,
                gtol=1e-11,
            )
            rates = sol.x
        else:
            sol = least_squares(
                _monotone_residual,
                rates[:1],
                args=(t, y, w, power, t_ref, t_phase, False, mirror),
                bounds=(lower[:1], upper[:1]),
                x_scale=x_scale[:1],
                max_nfev=max_nfev,
                xtol=1e-11,
                ftol=1e-11,
                gtol=1e-11,
            )
            rates = np.array([sol.x[0], rates[1]])
    B = basis(t, rates[0], rates[1], power, t_ref, t_phase, oscillating, mirror)
    c, r = _solve_linear(B, y, w)
    err = _sandwich_errors(t, w, r, rates, c, power, t_ref, t_phase, oscillating, mirror)
    fit = ModelFit(
        float(rates[0]),
        float(err[0]),
        float(rates[1]) if oscillating else float("nan"),
        float(err[1]) if oscillating else float("nan"),
        c,
        power,
        float(t_ref),
        float(t_phase),
        oscillating,
        bool(mirror),
    )
    return fit, r


def _sandwich_errors(t, w, r, rates, c, power, t_ref, t_phase, oscillating, mirror) -> np.ndarray:
    """Standard errors of (omega_i, omega_r) from the full weighted Jacobian
    J (both rates and every coefficient): cov = (J^T J)^-1 J^T diag(r^2) J
    (J^T J)^-1, scaled by n / (n - p)."""
    cols = []
    scale = max(t[-1] - t[0], 1e-300)
    for k in (0, 1) if oscillating else (0,):
        h = 1e-6 / scale
        up, dn = np.array(rates, float), np.array(rates, float)
        up[k] += h
        dn[k] -= h
        Bu = basis(t, up[0], up[1], power, t_ref, t_phase, oscillating, mirror)
        Bd = basis(t, dn[0], dn[1], power, t_ref, t_phase, oscillating, mirror)
        cols.append((Bu - Bd) @ c / (2 * h))
    B = basis(t, rates[0], rates[1], power, t_ref, t_phase, oscillating, mirror)
    J = np.column_stack([*cols, B]) * w[:, None]
    n, p = J.shape
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    Js = J / norms
    bread = np.linalg.pinv(Js.T @ Js)
    meat = (Js * (r * r)[:, None]).T @ Js
    cov = bread @ meat @ bread * (n / max(n - p, 1)) / np.outer(norms, norms)
    errs = np.sqrt(np.abs(np.diag(cov)))
    return np.array([errs[0], errs[1] if oscillating else np.nan])
