"""Fig. 11: M(t) after the same kick under several dampings, and the
measured growth rates against the root of s^2 + eta s + lambda = 0."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import damped_growth, fit_growth
from ...dynamics import Trajectory
from ...spectrum import growth_rate
from ..presets import Preset, damping_file
from .common import (
    Description,
    fmt,
    fmt_pm,
    new_figure,
    read_kicked_state,
    read_trajectory,
    rel,
    save_figure,
)

PAPER = (
    "Damping tames but does not kill the instability: for η₀ ≳ ω_i the exponential growth is "
    "suppressed, for η₀ < ω_i M(t) and P(t) behave as without damping (pair ω = 0.39006 ± 2.28e-5 i)."
)
CLEAR_RATE = 0.05  # rates below this fraction of omega_i are "about 0" (no relative error)


@dataclass(frozen=True)
class DampedRun:
    eta: float
    eta_over_eta_c: float
    predicted: float  # max Re s of s^2 + eta s + lambda = 0
    measured: float  # fitted to M(t) (nan: no fit)
    error: float
    trajectory: Trajectory


@dataclass(frozen=True)
class Damping:
    runs: tuple  # DampedRun
    lam: complex
    eta_c: float
    eta_paper: float


def measure(out, preset: Preset) -> Damping:
    ks = read_kicked_state(out)
    eta_c = float(ks.attrs["eta_c"])
    runs = []
    for k in range(int(ks.attrs["n_damped"])):
        tr = read_trajectory(out, damping_file(k))
        eta = float(tr.meta["eta_value"])
        try:
            f = fit_growth(tr.t, tr.msd)
            meas, err = f.omega_i, f.omega_i_err
        except ValueError:
            meas, err = float("nan"), float("nan")
        runs.append(DampedRun(eta, eta / eta_c, damped_growth(ks.lam, eta)[0], meas, err, tr))
    return Damping(tuple(runs), ks.lam, eta_c, preset.eta_paper)


def _is_paper_eta(m: Damping, eta: float) -> bool:
    return abs(eta - m.eta_paper) < 1e-12


def _draw_runs(a0, m: Damping) -> None:
    for k, r in enumerate(m.runs):
        lab = f"η = {r.eta:.3g} ({r.eta_over_eta_c:.2f} η_c)" + (" paper's η₀" if _is_paper_eta(m, r.eta) else "")
        a0.semilogy(r.trajectory.t, np.maximum(r.trajectory.msd, 1e-300), "-", lw=0.6, color=f"C{k}", label=lab)
    a0.set_xlabel("t")
    a0.set_ylabel("M(t)")
    a0.set_title("(a) M(t) after the same kick, damping −mη v, −Iη ω", fontsize=10)
    for h in a0.legend(fontsize=7, loc="lower right").get_lines():
        h.set_linewidth(2.0)
    allm = np.concatenate([r.trajectory.msd for r in m.runs])
    allm = allm[allm > 0]
    a0.set_ylim(np.quantile(allm, 0.01) * 0.1, allm.max() * 10)


def _draw_rates(a1, m: Damping) -> None:
    omega_i = growth_rate(m.lam)
    etas = np.linspace(0, 1.15 * max(r.eta for r in m.runs), 300)
    rates = np.array([damped_growth(m.lam, e)[0] for e in etas])
    a1.plot(etas, rates, "-", color="k", lw=1.2, label="max Re s, s² + ηs + λ = 0")
    a1.plot(etas, omega_i - etas / 2, ":", color="0.4", label="ω_i − η/2")
    eta, meas, err = (np.array([getattr(r, f) for r in m.runs]) for f in ("eta", "measured", "error"))
    label = "measured (fit of M, envelope exp(2 rate t))"
    a1.errorbar(eta, meas, yerr=err, fmt="o", color="C3", ms=5, capsize=3, label=label)
    a1.axhline(0, color="0.7", lw=0.6)
    a1.axvline(m.eta_c, color="C2", ls="--", lw=0.9, label=f"η_c = Im λ/√Re λ = {m.eta_c:.3g}")
    a1.axvline(omega_i, color="C1", ls="-.", lw=0.9, label=f"η = ω_i = {omega_i:.3g}")
    a1.set_xlabel("damping rate η")
    a1.set_ylabel("growth rate")
    a1.set_title("(b) growth rate against damping", fontsize=10)
    a1.legend(fontsize=7)


def draw(m: Damping, out) -> str:
    fig, ax = new_figure(1, 2, size=(11.5, 4.8))
    _draw_runs(ax[0, 0], m)
    _draw_rates(ax[0, 1], m)
    return save_figure(fig, out, 11)


def _relative_error(m: Damping, r: DampedRun) -> float:
    """measured / predicted - 1 where the predicted rate is clear of 0, else nan."""
    return rel(r.measured, r.predicted) if abs(r.predicted) > CLEAR_RATE * growth_rate(m.lam) else float("nan")


def numbers(m: Damping) -> dict:
    errors = [abs(e) for e in map(lambda r: _relative_error(m, r), m.runs) if np.isfinite(e)]
    rows = [[float(x) for x in (r.eta, r.eta_over_eta_c, r.predicted, r.measured, r.error)] for r in m.runs]
    return dict(eta_c=m.eta_c, worst_rel=max([0.0] + errors), rows=rows)


def describe(m: Damping, preset: Preset) -> Description:
    omega_i, eta_c = growth_rate(m.lam), m.eta_c
    lines = [
        f"Same state and kick as Fig. 6 (ω_i = {fmt(omega_i, 5)}); damping on translations and rotations alike, "
        f"so each mode obeys s² + ηs + λ = 0 exactly; growth stops at η_c = Im λ / √(Re λ) = {fmt(eta_c, 4)} "
        f"({eta_c / omega_i:.3f} ω_i).",
        "",
        "| η | η/η_c | predicted max Re s | measured | relative error |",
        "|---|---|---|---|---|",
    ]
    for r in m.runs:
        err = _relative_error(m, r)
        lines.append(
            f"| {fmt(r.eta, 4)} | {r.eta_over_eta_c:.2f} | {r.predicted:.5e} | {fmt_pm(r.measured, r.error, 5)} | "
            + (f"{err:+.2%}" if np.isfinite(err) else "(rate ≈ 0)")
            + " |"
        )
    lines.append("")
    paper = [r for r in m.runs if _is_paper_eta(m, r.eta)]
    if paper:
        p = paper[0]
        lines.append(
            f"The paper's η₀ = {m.eta_paper:g} is {p.eta_over_eta_c:.2f} η_c for this pair: predicted rate "
            f"{p.predicted:.3e}, measured {fmt(p.measured, 3)} ({'suppressed' if p.predicted < 0 else 'still growing'})."
        )
    diffs = [
        f"Fig. 11: the paper puts the threshold at η₀ ≈ ω_i; the linear equation s² + ηs + λ = 0 puts it at "
        f"η_c = Im λ/√Re λ ≈ 2ω_i (here {eta_c / omega_i:.3f} ω_i), and the runs follow the equation: between ω_i "
        "and 2ω_i the growth is slower but not suppressed."
    ]
    return Description(lines, diffs)
