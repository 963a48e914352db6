"""Fig. 5: the spiral paths of the kicked mode in the linear regime, from
the spiral frames in dynamics.h5."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, Polygon

from ...packing import Packing
from ..claims import compare
from ..presets import Preset
from .common import Description, fmt, new_figure, read_kicked_state, rel, save_figure

PAPER = (
    "A typical image of the spiral trajectories of 500 disks in the linear response regime; the "
    "particle displacements are amplified by a factor 10⁶."
)
SPREAD = 0.45  # amplified, 90 % of the disks move at most this far
RATE_AGREES = 0.02  # the turning rate and the growth agree with linear theory to this (relative)
IN_PLANE = 0.99  # "in the pair's plane": at least this fraction of the norm


@dataclass(frozen=True)
class SpiralNumbers:
    amplification: float
    t0: float
    t1: float
    periods: float
    in_plane: float
    spiral_rate: float
    omega_r: float
    sense: float
    growth: float
    growth_pred: float
    t_end: float  # end of the exponential growth (estimated by the stage)
    largest: float  # the largest |dr| of a disk in the window


@dataclass(frozen=True)
class Spiral:
    numbers: SpiralNumbers
    initial: Packing
    omega: complex
    t_end: float  # end of the exponential growth (estimated by the stage)
    t: np.ndarray  # frame times
    disp: np.ndarray  # (frames, N, 2) displacements from the kicked state
    projection: np.ndarray  # (frames, 2) the generalized displacement on the pair's plane
    movers: int  # disks whose turning rate is measured
    aref: float  # the 90th percentile of the largest displacement of each disk


def _amplification(disp: np.ndarray) -> tuple[float, float]:
    """(A, 90th percentile of |dr|): A a round number such that 90 % of the
    disks move at most SPREAD (a localized mode's few large movers move more)."""
    aref = float(np.percentile(np.linalg.norm(disp, axis=2).max(axis=0), 90))
    amp = SPREAD / aref
    amp = 10 ** math.floor(math.log10(amp)) * math.floor(amp / 10 ** math.floor(math.log10(amp)))
    return amp, aref


def _turning_rates(t: np.ndarray, disp: np.ndarray, n: int) -> np.ndarray:
    """d(angle)/dt of the displacement of the largest movers (fitted to the unwrapped angle)."""
    big = np.argsort(-np.abs(disp[-1]).sum(axis=1))[: max(3, n // 5)]
    rates = []
    for i in big:
        ang = np.unwrap(np.arctan2(disp[:, i, 1], disp[:, i, 0]))
        rates.append(np.polyfit(t, ang, 1)[0])
    return np.array(rates)


def measure(out, preset: Preset) -> Spiral:
    ks = read_kicked_state(out)
    init, spiral = ks.initial, ks.spiral
    omega = np.sqrt(ks.lam)
    t = spiral["t"]
    disp = spiral["positions"] - init.positions[None]
    amp, aref = _amplification(disp)
    period = 2 * np.pi / omega.real
    # the generalized displacement projected on the pair's plane span(Re u, Im u): a growing spiral
    rot = (init.radii[None, :] * (spiral["angles"] - init.angles[None, :]))[:, :, None]
    q = np.concatenate([disp, rot], axis=2).reshape(t.size, -1)
    basis, _ = np.linalg.qr(np.column_stack([ks.u.real, ks.u.imag]))
    c = q @ basis
    inplane = float(np.median(np.linalg.norm(c, axis=1) / np.maximum(np.linalg.norm(q, axis=1), 1e-300)))
    rates = _turning_rates(t, disp, init.n)
    first, last = t <= t[0] + period, t >= t[-1] - period
    rms = np.sqrt(np.mean(np.sum(disp**2, axis=2), axis=1))
    numbers = SpiralNumbers(
        amplification=amp,
        t0=float(t[0]),
        t1=float(t[-1]),
        periods=float((t[-1] - t[0]) / period),
        in_plane=inplane,
        spiral_rate=float(np.median(np.abs(rates))),
        omega_r=float(omega.real),
        sense=float(np.mean(rates > 0)),
        growth=float(rms[last].max() / rms[first].max()),
        growth_pred=float(np.exp(omega.imag * (t[last][np.argmax(rms[last])] - t[first][np.argmax(rms[first])]))),
        t_end=float(ks.attrs["t_end_estimate"]),
        largest=float(np.linalg.norm(disp, axis=2).max()),
    )
    return Spiral(numbers, init, omega, ks.attrs["t_end_estimate"], t, disp, c, rates.size, aref)


def _draw_box(axx, init: Packing, base: np.ndarray) -> None:
    """The disks at rest (wrapped into the box) and the sheared cell."""
    cell = init.cell
    L, g = cell.box_side, cell.reduced_gamma
    for (bx, by), r in zip(base, init.radii):
        axx.add_patch(Circle((bx, by), r, fill=False, lw=0.5, color="0.7"))
    a1, a2 = cell.lattice
    corners = [(0.0, 0.0), tuple(a1), tuple(a1 + a2), tuple(a2)]
    axx.add_patch(Polygon(corners, closed=True, fill=False, lw=0.8, ls=":", color="0.4"))
    axx.set_aspect("equal")
    axx.set_xlim(-0.8 + min(0, g * L), L + 0.8 + max(0, g * L))
    axx.set_ylim(-0.8, L + 0.8)
    axx.set_xlabel("x")
    axx.set_ylabel("y")


def _draw_plane(a2, t: np.ndarray, c: np.ndarray) -> None:
    lc2 = LineCollection(list(np.stack([c[:-1], c[1:]], axis=1)), array=t[1:], cmap="viridis", linewidths=1.0)
    a2.add_collection(lc2)
    lim = 1.1 * np.abs(c).max()
    a2.set_xlim(-lim, lim)
    a2.set_ylim(-lim, lim)
    a2.set_aspect("equal")
    a2.axhline(0, color="0.8", lw=0.5)
    a2.axvline(0, color="0.8", lw=0.5)
    a2.ticklabel_format(style="sci", scilimits=(-2, 2))
    a2.set_xlabel("q · e₁ (e₁, e₂: orthonormal basis of the plane)")
    a2.set_ylabel("q · e₂")
    a2.set_title("(c) q(t) projected on the pair's plane span{Re u, Im u}", fontsize=10)


def draw(m: Spiral, out) -> str:
    init, t, disp, amp = m.initial, m.t, m.disp, m.numbers.amplification
    base = init.wrapped_positions()
    fig, ax = new_figure(1, 3, size=(16.5, 5.6))
    a0 = ax[0, 0]
    _draw_box(a0, init, base)
    segs: list[np.ndarray] = []
    cols: list[float] = []
    for i in range(init.n):
        path = base[i] + amp * disp[:, i, :]
        segs.extend(np.stack([path[:-1], path[1:]], axis=1))
        cols.extend(t[1:])
    lc = LineCollection(segs, array=np.array(cols), cmap="viridis", linewidths=0.9)
    a0.add_collection(lc)
    fig.colorbar(lc, ax=a0, shrink=0.7, label="time t")
    a0.set_title(f"(a) traced paths r_i(0) + A Δr_i(t), A = {amp:.0e}", fontsize=10)
    a1 = ax[0, 1]
    _draw_box(a1, init, base)
    arrows = amp * disp[-1]
    a1.quiver(*base.T, *arrows.T, angles="xy", scale_units="xy", scale=1.0, color="C3", width=0.004)
    a1.set_title(f"(b) A Δr_i at t = {t[-1]:.1f}", fontsize=10)
    _draw_plane(ax[0, 2], t, m.projection)
    return save_figure(fig, out, 5)


def describe(m: Spiral, preset: Preset) -> Description:
    n, omega = m.numbers, m.omega
    measured = [
        f"{m.initial.n} disks, kicked along the dominant pair (ω = {fmt(omega.real, 6)} + {fmt(omega.imag, 4)} i), "
        f"frames from t = {n.t0:.1f} to {n.t1:.1f} ({n.periods:.1f} periods 2π/ω_r); displacements amplified by "
        f"A = {n.amplification:.0e} (90 % of the disks move less than {fmt(m.aref, 2)}; the largest |Δr| is "
        f"{fmt(n.largest, 3)}).",
        compare(
            "t1",
            "<",
            "t_end",
            "The window ends before the end of the exponential growth (t_end ≈ {t_end:.0f}): linear response.",
            "The window ends at or after the end of the exponential growth (t_end ≈ {t_end:.0f}).",
            t1=n.t1,
            t_end=n.t_end,
        ),
        compare(
            "spiral_rate",
            "within",
            "omega_r",
            f"The displacement vectors turn at {{spiral_rate:.5f}} rad per time unit (median over the {m.movers} "
            f"largest movers), Re √λ = {{omega_r:.5f}} to {RATE_AGREES:.0%} ({rel(n.spiral_rate, n.omega_r):+.2%}).",
            f"The displacement vectors turn at {{spiral_rate:.5f}} rad per time unit (median over the {m.movers} "
            f"largest movers), not Re √λ = {{omega_r:.5f}} to {RATE_AGREES:.0%} ({rel(n.spiral_rate, n.omega_r):+.2%}).",
            tol=RATE_AGREES,
            spiral_rate=n.spiral_rate,
            omega_r=n.omega_r,
        ),
        f"{n.sense:.0%} of them turn counter-clockwise, the others clockwise (the sense of a disk's ellipse is "
        "the sign of the phase between the x and y entries of its eigenvector).",
        compare(
            "growth",
            "within",
            "growth_pred",
            f"The rms displacement grows by {{growth:.3f}} from the first to the last period of the window, "
            f"exp(ω_i Δt) = {{growth_pred:.3f}} to {RATE_AGREES:.0%}.",
            f"The rms displacement grows by {{growth:.3f}} from the first to the last period of the window, not "
            f"exp(ω_i Δt) = {{growth_pred:.3f}} to {RATE_AGREES:.0%}.",
            tol=RATE_AGREES,
            growth=n.growth,
            growth_pred=n.growth_pred,
        ),
        compare(
            "in_plane",
            ">=",
            "in_plane_min",
            "Projected on the pair's plane span(Re u, Im u) the generalized displacement (x, y, σθ) traces the "
            "spiral of panel (c); the plane holds {in_plane:.2%} of its norm (median over the frames; at least "
            "{in_plane_min:.0%}).",
            "The pair's plane span(Re u, Im u) holds only {in_plane:.2%} of the generalized displacement's norm "
            "(median over the frames; less than {in_plane_min:.0%}): other modes take part.",
            in_plane=n.in_plane,
            in_plane_min=IN_PLANE,
        ),
        f"The frames are in spiral.extxyz (OVITO; actual positions, displacements of order {fmt(n.largest, 2)}).",
    ]
    return Description(measured, [])
