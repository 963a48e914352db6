"""GSD trajectories in the HOOMD schema: HOOMD-blue, OVITO and freud read
them (gsd.hoomd.open; freud.box.Box.from_box(frame.configuration.box)).

A frame holds what HOOMD knows of a disk packing, in HOOMD's conventions:

- the box [L, L, 0, xy, 0, 0] (2D: Lz = 0, configuration/dimensions = 2)
  with xy = g the reduced strain (granstab.Box.lattice: a2 = (g L, L);
  the lattice of gamma and gamma +- 1 is the same, and |xy| <= 1/2 keeps
  HOOMD's and freud's minimum image valid);
- positions (x, y, 0) in HOOMD's primary cell, centred on the origin:
  fractional coordinates in [-1/2, 1/2), i.e. granstab's wrapped position
  minus (L/2, L/2) plus a whole multiple of a1; image flags such that
  position + ix a1 + iy a2 = Packing.positions - (L/2, L/2) (the unwrapped
  trajectory, shifted), from the core's int64 image counts;
- two types, "S" (the smallest radius) and "L", diameter 2 sigma, mass m,
  moment of inertia (0, 0, I0 m sigma^2), the orientation of the angle
  theta as the quaternion (cos theta/2, 0, 0, sin theta/2), the velocity
  (v_x, v_y, 0) and HOOMD's angular momentum quaternion P = 2 q x (0, 0, 0,
  I omega);
- per-frame values under log/ (gamma, sigma_xy, pressure, max_force, z and
  what the writer adds: a record of an AQS step, a time), per-disk values
  OVITO shows under log/particles/ (force, torque, contact_number).

HOOMD's fields are single precision, so the frame also carries the exact
state under log/granstab/ (the names of granstab.state.PackingState's parts:
positions, images, angles, velocities, ..., contact_i, contact_j,
contact_tau, box, gamma, in double precision and int64): read_gsd rebuilds
the PackingState bit for bit from them. A frame another program wrote (no
log/granstab/) is read from its HOOMD fields, without contact histories.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import gsd.hoomd
import numpy as np

from ..box import Box
from ..errors import InvalidInput
from ..packing import Packing
from ..state import PackingState

TYPES = ("S", "L")
"""Particle type names: S for disks of the smallest radius, L for the others."""
STATE_VALUES = ("gamma", "sigma_xy", "pressure", "max_force", "z")
"""The per-frame values every frame computes from its packing (log/<name>)."""
STATE_LOG = "granstab/"
"""Prefix, under log/, of the exact state (PackingState.as_arrays names)."""


def gsd_box(box: Box) -> np.ndarray:
    """HOOMD's box [Lx, Ly, Lz, xy, xz, yz] of a Lees-Edwards box (2D: Lz = 0)."""
    return np.array([box.box_side, box.box_side, 0.0, box.reduced_gamma, 0.0, 0.0])


def hoomd_positions(wrapped, images, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """(position (N, 3) float32, image (N, 3) int32) in HOOMD's convention of
    granstab's wrapped positions in [0, L)^2 and their image counts."""
    L, g = box.box_side, box.reduced_gamma
    y = wrapped[:, 1] - 0.5 * L
    x = wrapped[:, 0] - 0.5 * L
    k = -np.floor((x - g * y) / L + 0.5)  # whole a1 that bring x - g y into [-L/2, L/2)
    ix = images[:, 0] - k.astype(np.int64)
    flags = np.column_stack([ix, images[:, 1], np.zeros_like(ix)])
    if np.abs(flags).max(initial=0) > np.iinfo(np.int32).max:
        raise InvalidInput("images: image counts beyond HOOMD's 32-bit image flags")
    pos = np.column_stack([x + k * L, y, np.zeros_like(x)]).astype(np.float32)
    # single precision can round a disk onto an upper face, which belongs to the next cell
    up = pos[:, 1] >= 0.5 * L
    pos[up, 1] = np.nextafter(pos[up, 1], np.float32(0))
    right = (pos[:, 0] - g * pos[:, 1].astype(float)) / L >= 0.5
    pos[right, 0] = np.nextafter(pos[right, 0], np.float32(-np.inf))
    return pos, flags.astype(np.int32)


def gsd_frame(packing: Packing, step: int = 0, log: dict | None = None) -> gsd.hoomd.Frame:
    """The HOOMD frame of `packing` (see the module's docstring) at time step
    `step`; `log`: extra per-frame values (numbers or arrays) under log/."""
    if not isinstance(packing, Packing):
        raise InvalidInput(f"packing: expected granstab.Packing, got {type(packing).__name__}")
    state = packing.state
    box = packing.cell
    f = gsd.hoomd.Frame()
    f.configuration.step = int(step)
    f.configuration.dimensions = 2
    f.configuration.box = gsd_box(box)
    n, r, m = state.n, state.radii, state.masses
    inertia = packing.model.I0 * m * r**2
    half = 0.5 * state.angles
    q = np.column_stack([np.cos(half), np.zeros(n), np.zeros(n), np.sin(half)])
    spin = inertia * state.angular_velocities
    p = f.particles
    p.N = n
    p.types = list(TYPES)
    p.typeid = np.where(r == r.min(), 0, 1).astype(np.uint32)
    p.diameter = 2.0 * r
    p.mass = m
    p.moment_inertia = np.column_stack([np.zeros(n), np.zeros(n), inertia])
    p.position, p.image = hoomd_positions(state.positions, state.images, box)
    p.orientation = q
    p.velocity = np.column_stack([state.velocities, np.zeros(n)])
    p.angmom = 2.0 * np.column_stack([-q[:, 3] * spin, np.zeros(n), np.zeros(n), q[:, 0] * spin])
    forces = packing.forces()
    z = packing.contact_numbers()
    values = dict(zip(STATE_VALUES, (state.gamma, packing.shear_stress(), packing.pressure(), packing.max_force())))
    values.update({"z": float(z.mean()), **(log or {})})
    f.log = {k: np.atleast_1d(np.asarray(v)) for k, v in values.items()}
    f.log["particles/force"] = np.column_stack([forces[:, :2], np.zeros(n)])
    f.log["particles/torque"] = np.column_stack([np.zeros((n, 2)), forces[:, 2] * r])
    f.log["particles/contact_number"] = z
    f.log.update({STATE_LOG + k: np.atleast_1d(_gsd_array(v)) for k, v in state.as_arrays().items()})
    return f


class GSDWriter:
    """Frames appended to a GSD file (HOOMD schema), one per append().
    mode "w" starts a new file, "a" appends to an existing one (or starts
    it). Every frame carries the per-frame values of the first: one it
    lacks is written as NaN (a GSD reader would otherwise repeat frame 0's)."""

    def __init__(self, path, mode: str = "w"):
        if mode not in ("w", "a"):
            raise InvalidInput(f"mode: expected 'w' or 'a', got {mode!r}")
        self.path = os.fspath(path)
        append = mode == "a" and os.path.exists(self.path)
        self._file = gsd.hoomd.open(self.path, "r+" if append else "w")
        self._scalars: set[str] | None = None
        if append and len(self._file):
            self._scalars = set(_scalar_logs(self._file[0].log))

    def append(self, packing: Packing, step: int = 0, log: dict | None = None) -> None:
        """Write the frame of `packing` (gsd_frame) with the extra per-frame values `log`."""
        frame = gsd_frame(packing, step, log)
        if self._scalars is None:
            self._scalars = set(_scalar_logs(frame.log))
        for name in self._scalars - frame.log.keys():
            frame.log[name] = np.array([np.nan])
        self._file.append(frame)

    def __len__(self) -> int:
        return len(self._file)

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> GSDWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _scalar_logs(log: dict) -> list[str]:
    return [k for k in log if not k.startswith((STATE_LOG, "particles/"))]


def write_gsd(packing: Packing, path, append: bool = False, step: int = 0, log: dict | None = None) -> None:
    """Write (or append) one frame of `packing` to a GSD file."""
    with GSDWriter(path, "a" if append else "w") as w:
        w.append(packing, step, log)


@dataclass(frozen=True)
class GSDFrame:
    """One frame read back: its time step, the PackingState (bit for bit when
    the frame has granstab's exact state, `exact`; otherwise from the single-
    precision HOOMD fields, without contact histories) and the per-frame
    values under log/ (scalars as Python numbers, arrays as arrays)."""

    step: int
    state: PackingState
    log: dict
    exact: bool


def read_gsd(path) -> list[GSDFrame]:
    """Every frame of a GSD file (HOOMD schema). A file that is not one is an
    InvalidInput naming it."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InvalidInput(f"{path}: no such file")
    try:
        traj = gsd.hoomd.open(path, "r")
    except (RuntimeError, OSError, ValueError) as exc:
        raise InvalidInput(f"{path}: not a GSD file of the HOOMD schema ({exc})") from None
    with traj:
        return [_read_frame(frame, f"{path}: frame {k}") for k, frame in enumerate(traj)]


def _gsd_array(value) -> np.ndarray:
    """GSD has no boolean chunks: flags (contact_sliding) as uint8 0/1."""
    a = np.asarray(value)
    return a.astype(np.uint8) if a.dtype == np.bool_ else a


def _read_frame(frame, where: str) -> GSDFrame:
    exact = {k[len(STATE_LOG) :]: v for k, v in frame.log.items() if k.startswith(STATE_LOG)}
    log = {
        k: v.item() if v.size == 1 and not k.startswith("particles/") else v
        for k, v in frame.log.items()
        if not k.startswith(STATE_LOG)
    }
    if exact:
        scalars = {k: exact[k][0] for k in ("box", "gamma") if k in exact}
        state = PackingState.from_arrays({**exact, **scalars}, where)
    else:
        state = _hoomd_state(frame, log.get("gamma"), where)
    return GSDFrame(int(frame.configuration.step), state, log, bool(exact))


def _hoomd_state(frame, gamma, where: str) -> PackingState:
    """A PackingState from HOOMD's fields (2D, square box, disks about z)."""
    Lx, Ly, _, xy, _, _ = (float(v) for v in frame.configuration.box)
    if Lx != Ly:
        raise InvalidInput(f"{where}: box {Lx} x {Ly} is not square (granstab's Lees-Edwards box is)")
    p = frame.particles
    a1, a2 = np.array([Lx, 0.0]), np.array([xy * Ly, Ly])
    img = p.image[:, :2].astype(float)
    unwrapped = p.position[:, :2].astype(float) + 0.5 * Lx + img[:, :1] * a1 + img[:, 1:] * a2
    box = Box(Lx, xy if gamma is None else float(gamma))
    wrapped, images = box.wrap(unwrapped)
    q = p.orientation.astype(float)
    P = p.angmom.astype(float)
    spin = 0.5 * (q[:, 0] * P[:, 3] - q[:, 3] * P[:, 0])  # S_z of S = im(q* x P) / 2
    Iz = p.moment_inertia[:, 2].astype(float)
    omega = np.divide(spin, Iz, out=np.zeros_like(spin), where=Iz > 0)
    return PackingState(
        positions=wrapped,
        images=images,
        angles=2.0 * np.arctan2(q[:, 3], q[:, 0]),
        velocities=p.velocity[:, :2].astype(float),
        angular_velocities=omega,
        radii=0.5 * p.diameter.astype(float),
        masses=p.mass.astype(float),
        contacts=(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)),
        box_side=Lx,
        gamma=box.gamma,
    )


class StepFrames:
    """A callable(step, packing, record) writing every `every`-th step into a
    GSD file with the record's values under log/ (AQSRun's on_step). The
    first call drops the frames of that step and later ones, so a resumed
    run rewrites the frames it recomputes and the file ends as an
    uninterrupted run's."""

    def __init__(self, path, every: int = 1):
        self.path = os.fspath(path)
        self.every = every
        self._writer: GSDWriter | None = None

    def __call__(self, step: int, packing: Packing, record: dict) -> None:
        if self._writer is None:
            keep_frames_before(self.path, step)
            self._writer = GSDWriter(self.path, "a")
        if step % self.every == 0:
            self._writer.append(packing, step, record)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def keep_frames_before(path, step: int) -> None:
    """Drop the frames of time step `step` and later from a GSD file (rewritten
    whole through a temporary file; nothing to do if there is no file)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        return
    tmp = path + ".tmp"
    with gsd.hoomd.open(path, "r") as old, gsd.hoomd.open(tmp, "w") as new:
        for frame in old:
            if frame.configuration.step < step:
                new.append(frame)
    os.replace(tmp, path)
