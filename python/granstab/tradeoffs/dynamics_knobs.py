"""The dynamics knobs, measured with granstab.dynamics on one state with a
complex pair: the Verlet time step (the growth rate measured from M(t) and,
frictionless, the energy error) and the kick amplitude (the growth rate
against Im sqrt(lambda) as the kick leaves the linear regime)."""

from __future__ import annotations

import math
import time

import numpy as np

from .. import _core
from ..analysis import fit_growth
from ..dynamics import dominant_pair, follow, kick, kick_direction, linear_horizon
from ..packing import Packing
from ..spectrum import growth_rate
from .result import Knob, Setting

EFOLDS = 6.0
"""Length of each followed run, in e-foldings 1 / omega_i of the pair."""
RECORDS_PER_PERIOD = 16
"""Records per half period pi / omega_r: several per maximum of M(t)."""
ENERGY_TIME = 200.0
"""Time units of the frictionless energy runs."""


class Pair:
    """The dominant complex pair of a state: lambda, its eigenvector, the
    predicted omega_i = Im sqrt(lambda) and the half period pi / omega_r."""

    def __init__(self, p: Packing):
        self.state = p
        self.lam, self.u = dominant_pair(p)
        self.omega_i = float(growth_rate(self.lam))
        self.half_period = math.pi / float(np.sqrt(complex(self.lam)).real)

    def measured_growth(self, amplitude: float, dt: float, record_every: float):
        """Kick along the pair, follow EFOLDS e-foldings of Newtonian dynamics,
        fit omega_i from M(t): (omega_i, its standard error, CPU seconds)."""
        q = self.state.copy()
        kick(q, kick_direction(q, self.lam, self.u), amplitude)
        t = time.process_time()
        tr = follow(q, EFOLDS / self.omega_i, dt=dt, record_every=record_every)
        cpu = time.process_time() - t
        fit = fit_growth(tr.t, tr.msd, power=2)
        return fit.omega_i, fit.omega_i_err, cpu


def _against_theory(omega_i: float, pair: Pair) -> dict:
    """The measured rate's relative error against Im sqrt(lambda): a value of
    each setting (its reference is the theory, not the knob's reference)."""
    return {"omega_i_vs_theory": abs(omega_i / pair.omega_i - 1.0)}


def _dt_of(p: Packing, fraction: float) -> float:
    """The Verlet step at `fraction` of the stability limit (the default is _core's fraction)."""
    return p.default_dt() * fraction / _core.DYNAMICS_DT_FRACTION


def _energy_error(p: Packing, dt: float) -> float:
    """max |dE| / E over ENERGY_TIME of frictionless Verlet from random velocities."""
    q = p.with_model(p.model.frictionless())
    v = 1e-3 * np.random.default_rng(0).standard_normal((q.n, 2))
    q.set_velocities(v - v.mean(0))
    e0 = q.kinetic_energy() + q.potential_energy()
    chunk = max(1, int(round(ENERGY_TIME / dt / 20)))
    worst = 0.0
    for _ in range(20):
        q.run(chunk, dt)
        worst = max(worst, abs(q.kinetic_energy() + q.potential_energy() - e0) / e0)
    return worst


def dt_knob(pair: Pair, fractions, amplitude: float, bar=None) -> Knob:
    """Verlet dt at each fraction of 2 / omega_max (records at the same times
    for all): the error of the measured omega_i against the smallest dt's;
    beside it (values) its error against Im sqrt(lambda) and the
    frictionless energy error. Cost: CPU seconds per unit time of the
    followed run, its records included."""
    p = pair.state
    dt_max = _dt_of(p, max(fractions))
    record_every = dt_max * max(1, round(pair.half_period / RECORDS_PER_PERIOD / dt_max))
    runs = {}
    for f in fractions:
        dt = _dt_of(p, f)
        om, err, cpu = pair.measured_growth(amplitude, dt, record_every)
        runs[f] = (dt, om, err, cpu, _energy_error(p, dt))
        if bar is not None:
            bar.update(1)
    tight = min(fractions)
    om_ref = runs[tight][1]
    settings = []
    for f, (dt, om, err, cpu, energy) in runs.items():
        errors = {"omega_i_rel": abs(om / om_ref - 1.0)}
        values = {"dt": dt, "omega_i": om, "omega_i_fit_err": err, **_against_theory(om, pair)}
        values["energy_error_mu0"] = energy
        settings.append(Setting(f"{f:g}", cpu * pair.omega_i / EFOLDS, errors, values))
    note = (
        f"dt as a fraction of 2 / omega_max (default {_core.DYNAMICS_DT_FRACTION:g}); kick {amplitude:.0e} along "
        f"the pair lambda = {pair.lam.real:.6g} + {pair.lam.imag:.3e} i (Im sqrt(lambda) = {pair.omega_i:.4e}), "
        f"{EFOLDS:g} e-foldings followed; energy error: frictionless, {ENERGY_TIME:g} time units"
    )
    return Knob(
        "dt", "Verlet time step dt", f"{tight:g}", "the smallest", "omega_i_rel", settings, "CPU s per unit time", note
    )


def amplitude_knob(pair: Pair, amplitudes, bar=None) -> Knob:
    """Kick amplitude (max norm of q'): the error of the measured omega_i
    against the smallest kick's; beside it its error against Im sqrt(lambda)
    and the linear horizon
    (granstab.dynamics.linear_horizon) in e-foldings."""
    p = pair.state
    dt = p.default_dt()
    record_every = dt * max(1, round(pair.half_period / RECORDS_PER_PERIOD / dt))
    runs = {}
    for a in amplitudes:
        om, err, cpu = pair.measured_growth(a, dt, record_every)
        horizon = linear_horizon(p, pair.lam, pair.u, a).t * pair.omega_i
        runs[a] = (om, err, cpu, horizon)
        if bar is not None:
            bar.update(1)
    tight = min(amplitudes)
    om_ref = runs[tight][0]
    settings = []
    for a, (om, err, cpu, horizon) in runs.items():
        errors = {"omega_i_rel": abs(om / om_ref - 1.0)}
        values = {"omega_i": om, "omega_i_fit_err": err, **_against_theory(om, pair)}
        values["linear_horizon_efolds"] = horizon
        settings.append(Setting(f"{a:.0e}", cpu, errors, values))
    note = f"Newtonian, default dt, {EFOLDS:g} e-foldings followed; the same pair as the dt knob"
    return Knob("amplitude", "kick amplitude", f"{tight:.0e}", "the smallest", "omega_i_rel", settings, note=note)
