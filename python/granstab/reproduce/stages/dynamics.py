"""The dynamics stage (Figs. 5-11): kicks along the dominant pair of the
ranked states (stages.kicks), a long Newtonian run of each, then from the
primary state the spiral frames and the damped runs. Everything the
figures read goes into dynamics.h5 and the trajectory files."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from ...analysis import contact_pressures
from ...dynamics import kick, kick_direction, spectrum_dense
from ...growth import damped_growth, pencil_growth, pencil_threshold
from ...io import GSDWriter, write_extxyz
from ...packing import Packing
from ...progress import Stages
from ...spectrum import dense_spectrum, eigenvector
from ...storage import open_file, write_state
from ..presets import FILES, Preset, damping_file, newton_file
from ..runs import follow_with_bar, model_of_run, phases, read_run
from .kicks import KickCandidate, fewest_pairs_state, rank_kick_states

LATE_FRACTION = 0.3  # contact statistics over the last 30 % of the Newtonian run
XYZ_FRAMES = 120  # spiral frames written to spiral.extxyz and spiral.gsd, at most
LONG_FRAMES = 400  # frames of a long Newtonian run in its GSD trajectory, about


def gsd_beside(path: str) -> str:
    """The GSD trajectory written beside a trajectory file (x.h5 -> x.gsd)."""
    return os.path.splitext(path)[0] + ".gsd"


class _Observer:
    """on_frame callback of the long Newtonian run: dense spectra of D at log-
    and linearly spaced times (Fig. 8), and contact statistics (z_i, P_i,
    P_ij) at `late` evenly spaced times over the last 30 % (Figs. 9, 10)."""

    def __init__(self, t_end: float, count: int, t_first: float, late: int = 20):
        half = max(count // 2, 2)
        lin = np.linspace(0.0, t_end, half)
        log = np.geomspace(max(t_first, 1e-3), t_end, count - half)
        self.times = np.unique(np.concatenate([lin, log]))
        self.k = 0
        self.t: list[float] = []
        self.values: list[np.ndarray] = []
        self.late_times = np.linspace((1 - LATE_FRACTION) * t_end, t_end, late)
        self.j = 0
        self.late: dict[str, list] = {"t": [], "z": [], "pi": [], "pij": [], "pij_snapshot": []}

    def __call__(self, packing, t):
        if self.k < self.times.size and t >= self.times[self.k] - 1e-9:
            self.t.append(t)
            self.values.append(spectrum_dense(packing))
            while self.k < self.times.size and self.times[self.k] <= t + 1e-9:
                self.k += 1
        if self.j < self.late_times.size and t >= self.late_times[self.j] - 1e-9:
            pij = contact_pressures(packing)
            self.late["pij_snapshot"].append(np.full(pij.size, len(self.late["t"])))
            self.late["t"].append(t)
            self.late["z"].append(packing.contact_numbers())
            self.late["pi"].append(packing.particle_pressure())
            self.late["pij"].append(pij)
            while self.j < self.late_times.size and self.late_times[self.j] <= t + 1e-9:
                self.j += 1

    def late_arrays(self) -> dict:
        L = self.late
        if not L["t"]:
            return {}
        return {
            "t": np.array(L["t"]),
            "z": np.array(L["z"]),
            "pi": np.array(L["pi"]),
            "pij": np.concatenate(L["pij"]),
            "pij_snapshot": np.concatenate(L["pij_snapshot"]),
        }


@dataclass(frozen=True)
class KickedRun:
    """A kicked state and its long Newtonian run (saved at `tmp` until ranked)."""

    candidate: KickCandidate
    p0: Packing  # the packing at the state
    final: Packing  # the packing at the end of the run
    lam: complex  # the dominant pair, refined by inverse iteration
    u: np.ndarray  # its right eigenvector
    w: np.ndarray  # the kick direction
    pairs: np.ndarray  # every pair of the dense spectrum
    residual: float  # of the eigenpair
    t_long: float
    t_end: float  # end of the exponential growth
    t_second: float  # onset of the second instability (nan: none)
    tmp: str
    late: dict  # contact statistics late in the run
    dt: float
    rec_dt: float


def _kicked_run(
    k: int,
    count: int,
    c: KickCandidate,
    model,
    preset: Preset,
    out: str,
    prog: Stages,
    t_long: float | None = None,
    with_phases: bool = True,
) -> KickedRun:
    """Kick `c`'s state along its dominant pair and follow it for `t_long`
    (default: preset.t_long_factor / omega_i within the preset's bounds);
    k of count: the kick's place in the progress lines and its file.
    with_phases: find the end of the growth and the second instability
    (a fit of M; else both nan)."""
    p0 = Packing.from_state(c.state, model)
    S = dense_spectrum(p0)
    pairs = S.pairs
    ep = eigenvector(p0, None, pairs[int(np.argmax(S.growth_rates))])
    lam, u = ep.value, ep.right
    omega = np.sqrt(lam)
    w = kick_direction(p0, lam, u)
    if t_long is None:
        t_long = float(np.clip(preset.t_long_factor / omega.imag, preset.t_long_min, preset.t_long_max))
    q = p0.copy()
    kick(q, w, preset.kick_amplitude)
    obs = _Observer(t_long, preset.spectra, t_first=1.0 / omega.imag * 0.05)
    rec_dt = preset.record_interval(omega.real)
    tmp = os.path.join(out, f"traj_newton_candidate{k}.h5")
    every = max(1, int(t_long / rec_dt / LONG_FRAMES))
    tr = follow_with_bar(
        prog,
        f"kick {k + 1}/{count}: Newtonian run",
        q,
        t_long,
        record_every=rec_dt,
        on_frame=obs,
        trajectory=gsd_beside(tmp),
        trajectory_every=every,
    )
    tr = dataclasses.replace(
        tr,
        spectrum_t=np.asarray(obs.t, float),
        spectrum=obs.values,
        meta={**tr.meta, "step": c.step, "efolds": c.efolds, "lam_re": lam.real, "lam_im": lam.imag},
    )
    tr.save(tmp)
    t_end = t_second = float("nan")
    try:
        if with_phases:
            ph = phases(tr.t, tr.msd)
            t_end, t_second = ph.t_end, ph.t_second
    except ValueError:
        t_end = min(t_long, 10.0 / omega.imag)
    prog.say(
        f"  kick {k + 1}/{count}: step {c.step} (gamma = {p0.gamma:.5f}, {pairs.size} pairs, "
        f"{c.efolds:.1f} e-folds of linear regime), lambda = {lam.real:.6f} + {lam.imag:.3e}i, "
        f"omega_i = {omega.imag:.4e}; {t_long:.0f} time units in {tr.meta['seconds']:.1f} s"
        + (
            (f": growth ends at t = {t_end:.0f}")
            + (f", second instability at t = {t_second:.0f}" if np.isfinite(t_second) else ", no second instability")
            if with_phases
            else ""
        )
    )
    return KickedRun(
        c, p0, q, lam, u, w, pairs, ep.residual, t_long, t_end, t_second, tmp, obs.late_arrays(), tr.meta["dt"], rec_dt
    )


@dataclass(frozen=True)
class SpiralFrames:
    """Frames of the kicked packing a few periods inside the linear regime (Fig. 5)."""

    t0: float
    t1: float
    t: np.ndarray
    positions: np.ndarray
    angles: np.ndarray


def _spiral_frames(r: KickedRun, preset: Preset, out: str, prog: Stages) -> SpiralFrames:
    """The same kick again, recorded from a few periods before the end of the
    linear regime; every few frames also into spiral.extxyz."""
    omega = np.sqrt(r.lam)
    period = 2 * np.pi / omega.real
    ts1 = max(r.t_end - 1.0 / omega.imag, 0.5 * r.t_end)
    ts0 = max(ts1 - preset.spiral_periods * period, 0.0)
    frames_t: list[float] = []
    frames_x: list[np.ndarray] = []
    frames_a: list[np.ndarray] = []
    xyz = os.path.join(out, FILES["spiral_xyz"])
    if os.path.exists(xyz):
        os.remove(xyz)
    frame_dt = period / preset.frames_per_period
    xyz_every = max(1, int(math.ceil(preset.spiral_periods * preset.frames_per_period / XYZ_FRAMES)))

    def grab(pk, t):
        if t >= ts0 - 1e-9:
            if len(frames_t) % xyz_every == 0:
                write_extxyz(pk, xyz, append=True, time=f"{t:.6g}")
                frames_gsd.append(pk, len(frames_t), {"t": t})
            frames_t.append(t)
            frames_x.append(pk.positions.copy())
            frames_a.append(pk.angles.copy())

    q2 = r.p0.copy()
    kick(q2, r.w, preset.kick_amplitude)
    with GSDWriter(gsd_beside(xyz)) as frames_gsd:
        follow_with_bar(prog, "spiral frames", q2, ts1, record_every=frame_dt, on_frame=grab, full_every=10**9)
    return SpiralFrames(ts0, ts1, np.array(frames_t), np.array(frames_x), np.array(frames_a))


def critical_damping(lam: complex) -> float:
    """eta_c = Im lambda / sqrt(Re lambda): the damping at which the pair's growth stops."""
    return lam.imag / math.sqrt(lam.real)


@dataclass(frozen=True)
class DampedRun:
    """One damped run: its damping, whether rotations are damped too
    (granstab's option; the paper damps translations only), the growth rate
    the linear theory predicts (the pencil root, or s^2 + eta s + lambda = 0
    with rotations), the time followed."""

    eta: float
    rotations: bool
    predicted: float
    time: float


def _damped_runs(r: KickedRun, preset: Preset, out: str, prog: Stages) -> tuple[list[DampedRun], float]:
    """The same kick under each damping of the preset, in units of the
    paper's threshold (translations damped only: the pencil's), and the
    paper's eta0; and at eta0 granstab's damping of every DOF beside it. A
    growing run is followed as long as the Newtonian one in units of its
    growth (its plateau and second instability, with P and sigma_xy in every
    record), a decaying one until its slowest mode shows. Returns the runs
    and the threshold."""
    lam, omega = r.lam, np.sqrt(r.lam)
    d = r.p0.dynamical_matrix()
    eta_c = pencil_threshold(d, lam)
    etas = sorted({float(f * eta_c) for f in preset.damping_factors} | {float(preset.eta_paper)})
    plan = [(eta, False) for eta in etas] + [(float(preset.eta_paper), True)]
    damped = []
    for k, (eta, rotations) in enumerate(plan):
        s_pred = damped_growth(lam, eta)[0] if rotations else pencil_growth(d, lam, eta).real
        growing = s_pred > 0.05 * omega.imag
        if growing:  # as long as the Newtonian run in units of its growth: its plateau and second instability
            T = min(preset.t_long_max, r.t_long * omega.imag / s_pred)
        else:  # a decay: long enough for its slowest mode to show over a few e-folds
            T = min(max(r.t_end, 5.0 / omega.imag, 8.0 / max(abs(s_pred), 1e-300)), r.t_long)
        q3 = r.p0.copy()
        kick(q3, r.w, preset.kick_amplitude)
        trd = follow_with_bar(
            prog,
            f"damped run {k + 1}/{len(plan)} (eta = {eta:.3g}{', rotations too' if rotations else ''})",
            q3,
            T,
            eta=eta if eta > 0 else None,
            eta_rot=(eta if rotations else 0.0) if eta > 0 else None,
            record_every=r.rec_dt,
            full_every=1 if growing else 20,  # P and sigma_xy of every record where they show the features
        )
        trd = dataclasses.replace(trd, meta={**trd.meta, "eta_value": eta, "eta_over_eta_c": eta / eta_c})
        trd.save(os.path.join(out, damping_file(k)))
        damped.append(DampedRun(eta, rotations, s_pred, T))
    runs = ", ".join(f"{d.eta:.3g}" for d in damped)
    prog.say(f"  damping: eta_c = {eta_c:.4g} (translations only), runs at eta = {runs}")
    return damped, eta_c


def _write_dynamics(
    path: str,
    ranked: list[KickedRun],
    spiral: SpiralFrames,
    damping: tuple[list[DampedRun], float],
    amp: float,
    single: KickedRun,
) -> None:
    """dynamics.h5: the primary state (ranked[0]) and its pair, kick, spiral
    frames, late contact statistics and damped runs, every kick's pair, and
    how Fig. 8's single-pair start was chosen."""
    r = ranked[0]
    c = r.candidate
    damped, eta_c = damping
    with open_file(path, "w") as f:
        f.attrs.update(
            dict(
                step=c.step,
                why=c.why,
                gamma=r.p0.gamma,
                lam_re=r.lam.real,
                lam_im=r.lam.imag,
                n_pairs=int(r.pairs.size),
                amplitude=amp,
                t_long=r.t_long,
                efolds=c.efolds,
                eigen_residual=r.residual,
                t_end_estimate=r.t_end,
                spiral_t0=spiral.t0,
                spiral_t1=spiral.t1,
                eta_c=eta_c,  # translations damped only (the paper's), the pencil's threshold
                eta_c_all=critical_damping(r.lam),  # every DOF damped
                n_damped=len(damped),
                dt=r.dt,
                n_kicks=len(ranked),
                replay_identical=bool(c.identical),
                single_step=single.candidate.step,
                single_why=single.candidate.why,
                single_n_pairs=int(single.pairs.size),
                single_lam_re=single.lam.real,
                single_lam_im=single.lam.imag,
            )
        )
        f["pairs"] = r.pairs
        f["u"] = r.u
        f["kick"] = r.w
        write_state(f.create_group("initial"), r.p0.state)
        write_state(f.create_group("final"), r.final.state)
        g = f.create_group("spiral")
        g["t"], g["positions"], g["angles"] = spiral.t, spiral.positions, spiral.angles
        g = f.create_group("late")
        for k, v in r.late.items():
            g[k] = v
        f["damping"] = np.array([dataclasses.astuple(d) for d in damped])
        f["kicks_step"] = np.array([x.candidate.step for x in ranked])
        f["kicks_lam"] = np.array([x.lam for x in ranked])
        f["kicks_efolds"] = np.array([x.candidate.efolds for x in ranked])


def _single_pair_run(main_path: str, model, k: int, preset: Preset, out: str, prog: Stages) -> KickedRun:
    """Fig. 8's start as the paper's: the state of the main run with the
    fewest complex pairs (stages.kicks.fewest_pairs_state), kicked along its
    pair and followed for preset.single_efolds / omega_i (within
    [t_long_min, t_single_max]) into FILES["single"]; k: its number among the kicks."""
    c = fewest_pairs_state(main_path, preset)
    t_long = float(np.clip(preset.single_efolds / c.omega_i, preset.t_long_min, preset.t_single_max))
    r = _kicked_run(k, k + 1, c, model, preset, out, prog, t_long=t_long, with_phases=False)
    path = os.path.join(out, FILES["single"])
    os.replace(r.tmp, path)
    os.replace(gsd_beside(r.tmp), gsd_beside(path))
    return r


def stage_dynamics(main_path: str, preset: Preset, out: str, prog: Stages) -> None:
    """Kicks along the dominant pair of up to `preset.kicks` states of the
    main run (rank_kick_states), a long Newtonian run of each (dense spectra
    and late contact statistics along it); the primary state is the first in
    rank whose run shows a second instability (else the first). From the
    primary state: the spiral frames (the same kick again, a few periods in
    the linear regime) and the damped runs."""
    model = model_of_run(read_run(main_path))
    cands = rank_kick_states(main_path, preset, prog)
    runs = [_kicked_run(k, len(cands), c, model, preset, out, prog) for k, c in enumerate(cands)]
    primary = next((k for k, r in enumerate(runs) if np.isfinite(r.t_second)), 0)
    ranked = [runs[primary]] + [r for k, r in enumerate(runs) if k != primary]
    for slot, r in enumerate(ranked):
        os.replace(r.tmp, os.path.join(out, newton_file(slot)))
        os.replace(gsd_beside(r.tmp), gsd_beside(os.path.join(out, newton_file(slot))))
    prog.say(f"  primary state (Figs. 5, 6, 8-11): step {ranked[0].candidate.step}")
    spiral = _spiral_frames(ranked[0], preset, out, prog)
    damped = _damped_runs(ranked[0], preset, out, prog)
    single = _single_pair_run(main_path, model, len(ranked), preset, out, prog)
    _write_dynamics(os.path.join(out, FILES["dynamics"]), ranked, spiral, damped, preset.kick_amplitude, single)
