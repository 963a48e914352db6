"""`follow`: Newtonian or damped dynamics in chunks of Packing.run, with the
observables of docs/physics.md §6 recorded in a `Trajectory` (HDF5 save/load),
and `spectrum` callables for spectra along the run."""

from __future__ import annotations

import os
import time as _time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._arrays import count, real_number
from ..budget import RECORD_BYTES, check_memory
from ..errors import InvalidInput, SimulationError
from ..io import GSDWriter
from ..packing import Packing
from ..progress import progress_bar
from ..schema import read_attrs
from ..spectrum import StabilityProblem, census


def spectrum_dense(packing: Packing) -> np.ndarray:
    """Every eigenvalue of D at the packing's current (moving, not
    equilibrium) state, dense LAPACK, sorted by real part: a `spectrum`
    callable for follow() at small N (its cost grows as N^3: benchmarks/README.md)."""
    lam = census(packing, method="dense").eigenvalues
    return lam[np.argsort(lam.real, kind="stable")]


def spectrum_near(sigma: float, k: int = 8):
    """A `spectrum` callable for follow(): the k eigenvalues of D nearest
    the real shift sigma (e.g. Re lambda of the kicked pair), by sparse
    shift-invert (granstab.census), sorted by real part. A real shift finds
    both members of a pair alike."""
    sigma = real_number("sigma", sigma)
    k = count("k", k, minimum=1)

    def spectrum(packing: Packing) -> np.ndarray:
        prob = StabilityProblem.of(packing)
        lam = census(prob, near=sigma, k=min(k, prob.near_limit()), method="shift-invert").eigenvalues
        return lam[np.argsort(lam.real, kind="stable")]

    return spectrum


# ------------------------------------------------------------- trajectory
_SERIES = (
    "t",
    "msd",
    "asd",
    "pressure",
    "shear_stress",
    "z_mean",
    "contacts",
    "sliding",
    "births",
    "breaks",
    "kinetic",
)


@dataclass(frozen=True)
class Trajectory:
    """Records of `follow`, one row per record (t = 0 first).

    t: time; msd: M(t) = (1/N) sum |r_i(t) - r_i(0)|^2 (unwrapped positions);
    asd: A(t) = (1/N) sum (theta_i(t) - theta_i(0))^2; pressure; shear_stress
    (sigma_xy); z_mean: 2 contacts / N; contacts: number of contacts;
    sliding: contacts at the Coulomb threshold; births, breaks: contacts
    present now and absent at the previous record and vice versa (contacts
    born and broken between two records are not seen); kinetic: kinetic
    energy (translation + rotation). With follow(full_every=m > 1) the
    contact observables are NaN / -1 except every m-th record. spectrum_t, spectrum: the times and
    results of the `spectrum` callable. meta: n, dt, eta, eta_rot,
    record_steps, full_every, steps, box, gamma, model, seconds, seconds_per_unit_time,
    stopped (True when `stop` ended the run early). positions0, angles0: the
    state at t = 0.
    """

    t: np.ndarray
    msd: np.ndarray
    asd: np.ndarray
    pressure: np.ndarray
    shear_stress: np.ndarray
    z_mean: np.ndarray
    contacts: np.ndarray
    sliding: np.ndarray
    births: np.ndarray
    breaks: np.ndarray
    kinetic: np.ndarray
    spectrum_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spectrum: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    positions0: np.ndarray | None = None
    angles0: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.t.size)

    def save(self, path) -> None:
        """Write to an HDF5 file (overwritten): datasets /t, /msd, ...;
        /spectrum/<k> one dataset per spectrum result and /spectrum_t; the
        meta values as root attributes."""
        from ..storage import open_file

        with open_file(path, "w") as f:  # stamps the schema version
            f.attrs["format"] = "granstab-trajectory-1"
            for k, v in self.meta.items():
                f.attrs[k] = "" if v is None else v
            f.attrs["_none"] = [k for k, v in self.meta.items() if v is None] or [""]
            for name in _SERIES:
                f.create_dataset(name, data=np.asarray(getattr(self, name)))
            f.create_dataset("spectrum_t", data=np.asarray(self.spectrum_t, float))
            g = f.create_group("spectrum")
            for k, s in enumerate(self.spectrum):
                g.create_dataset(f"{k:08d}", data=np.asarray(s))
            if self.positions0 is not None:
                f.create_dataset("positions0", data=self.positions0)
                f.create_dataset("angles0", data=self.angles0)

    @classmethod
    def load(cls, path) -> Trajectory:
        from ..storage import open_file

        with open_file(path) as f:  # refuses truncated files and newer schemas
            if f.attrs.get("format") != "granstab-trajectory-1":
                raise InvalidInput(f"path: {path} is not a granstab trajectory file")
            none = {str(k) for k in np.atleast_1d(f.attrs["_none"])}
            meta = {}
            for k, v in read_attrs(f).items():  # the digest left out
                if k not in ("format", "schema", "_none"):
                    meta[k] = None if k in none else v
            series = {name: f[name][()] for name in _SERIES}
            spec = [f["spectrum"][k][()] for k in sorted(f["spectrum"].keys())]
            return cls(
                **series,
                spectrum_t=f["spectrum_t"][()],
                spectrum=spec,
                meta=meta,
                positions0=f["positions0"][()] if "positions0" in f else None,
                angles0=f["angles0"][()] if "angles0" in f else None,
            )


class _Recorder:
    """Observables of one state into preallocated arrays, with the contact
    set of the previous record (no per-record Python objects are kept, so a
    run of 1e6 records costs 1e6 x 11 x 8 bytes)."""

    INTS = ("contacts", "sliding", "births", "breaks")

    def __init__(self, p: Packing, capacity: int):
        self.p = p
        self.n = p.n
        self.x0 = p.positions.copy()
        self.a0 = p.angles.copy()
        self.keys: np.ndarray | None = None  # contact keys i N + j at the last full record
        self.size = 0
        self.cols = {name: np.zeros(capacity, dtype=np.int64 if name in self.INTS else float) for name in _SERIES}

    def record(self, t: float, full: bool = True) -> int:
        p = self.p
        dx = p.positions - self.x0
        da = p.angles - self.a0
        k = self.size
        cols = self.cols
        cols["t"][k] = t
        cols["msd"][k] = np.einsum("ij,ij->", dx, dx) / self.n
        cols["asd"][k] = da @ da / self.n
        cols["kinetic"][k] = p.kinetic_energy()
        if full:
            s = p.stress()
            c = p.contact_table()
            keys = c["i"].astype(np.int64) * self.n + c["j"].astype(np.int64)
            if self.keys is None or np.array_equal(keys, self.keys):
                born = broken = 0
            else:
                born = int(np.count_nonzero(~np.isin(keys, self.keys, assume_unique=True)))
                broken = int(np.count_nonzero(~np.isin(self.keys, keys, assume_unique=True)))
            self.keys = keys
            cols["pressure"][k] = -0.5 * (s[0, 0] + s[1, 1])
            cols["shear_stress"][k] = s[0, 1]
            cols["z_mean"][k] = 2.0 * keys.size / self.n
            cols["contacts"][k] = keys.size
            cols["sliding"][k] = np.count_nonzero(c["sliding"])
            cols["births"][k] = born
            cols["breaks"][k] = broken
        else:
            for name in ("pressure", "shear_stress", "z_mean"):
                cols[name][k] = np.nan
            for name in self.INTS:
                cols[name][k] = -1
        self.size = k + 1
        return k

    def row(self, k: int) -> dict:
        return {name: self.cols[name][k].item() for name in _SERIES}

    def arrays(self) -> dict:
        return {name: col[: self.size].copy() for name, col in self.cols.items()}


MAX_STEPS = 2.0**62
"""The core counts steps in 64 bits."""


def follow(
    packing: Packing,
    time: float,
    dt: float | None = None,
    eta: float | None = None,
    eta_rot: float | None = None,
    record_every: float = 1.0,
    full_every: int = 1,
    spectrum_every: int | None = None,
    spectrum=None,
    on_frame=None,
    frame_every: int = 1,
    stop=None,
    progress=False,
    trajectory=None,
    trajectory_every: int = 1,
    memory_limit: int | None = None,
) -> Trajectory:
    """Run Newtonian (eta None) or damped dynamics (-m eta v, -I eta_rot omega;
    eta_rot defaults to eta) on `packing` (changed in place) for `time` time
    units and record the observables of docs/physics.md §6 (see Trajectory).

    dt: time step (default: packing.default_dt() at the start, a fixed
      fraction 0.05 of the stability limit 2 / omega_max), kept for the run.
    record_every: time between records, rounded to a whole number k >= 1 of
      steps; each chunk is one packing.run(k), so the Python work per record
      (a few Verlet steps' worth: benchmarks/bench_dynamics.py) is spread over k steps;
      the records are preallocated arrays (88 bytes per record).
    full_every: the observables that need the contacts (pressure,
      shear_stress, z_mean, contacts, sliding, births, breaks; about 3/4 of
      a record's cost) every `full_every` records only (t = 0 included);
      in between they are NaN (floats) or -1 (counts), and births/breaks
      count the changes since the previous full record. t, msd, asd and
      kinetic are recorded every time.
      The run has round(time / dt) steps; the last chunk may be shorter.
    spectrum: callable(packing) -> array, called every `spectrum_every`
      records (default 1 when spectrum is given), t = 0 included, e.g. the
      imaginary parts of the eigenvalues of D at the current state.
    on_frame: callable(packing, t), every `frame_every` records (t = 0
      included), e.g. to write extended-XYZ frames with granstab.io.
    trajectory: a GSD file (granstab.io.GSDWriter; overwritten) that gets a
      frame every `trajectory_every` records (t = 0 included): the state,
      its time step, and the record's values (t, msd, ...) under log/.
    stop: callable(packing, row) -> bool with row the latest record (a dict
      of the Trajectory's fields); True ends the run after that record.
    progress: True (a bar on stderr: tqdm on a terminal, a line every 30 s
      otherwise) or a granstab.progress.Stages (a bar of its current stage).
    memory_limit: bytes the records may take (default: the memory
      available; -1: no check), see granstab.budget.

    A SimulationError of the integrator (e.g. an unstable dt) is re-raised
    with the time it happened; its `trajectory` attribute holds the records
    up to then.
    """
    if not isinstance(packing, Packing):
        raise InvalidInput(f"packing: expected granstab.Packing, got {type(packing).__name__}")
    time = real_number("time", time, positive=True)
    dt = packing.default_dt() if dt is None else real_number("dt", dt, positive=True)
    eta, eta_rot = _damping(eta, eta_rot)
    record_every = real_number("record_every", record_every, positive=True)
    spectrum_every = _spectrum_every(spectrum, spectrum_every)
    if on_frame is not None and not callable(on_frame):
        raise InvalidInput("on_frame: expected a callable(packing, t) or None")
    frame_every = count("frame_every", frame_every, minimum=1)
    full_every = count("full_every", full_every, minimum=1)
    trajectory_every = count("trajectory_every", trajectory_every, minimum=1)
    if stop is not None and not callable(stop):
        raise InvalidInput("stop: expected a callable(packing, row) or None")
    if trajectory is not None and not isinstance(trajectory, str | os.PathLike):
        raise InvalidInput(f"trajectory: expected a file name or None, got {type(trajectory).__name__}")

    if not time / dt < MAX_STEPS:
        raise InvalidInput(
            f"time = {time:g}: {time / dt:.3g} steps of dt = {dt:.3g}, more than a run can take ({MAX_STEPS:.3g})"
        )
    total = int(round(time / dt))
    if total < 1:
        raise InvalidInput(f"time: {time} is shorter than one step (dt = {dt:.3g})")
    chunk = max(1, int(round(record_every / dt)))
    check_memory(f"time = {time:g}", (total // chunk + 2) * RECORD_BYTES, memory_limit)
    meta = {
        "n": packing.n,
        "dt": dt,
        "eta": eta,
        "eta_rot": eta_rot,
        "record_steps": chunk,
        "full_every": full_every,
        "steps": 0,
        "box": packing.box_side,
        "gamma": packing.gamma,
        "model": repr(packing.model),
        "time": time,
        "seconds": 0.0,
        "seconds_per_unit_time": float("nan"),
        "stopped": False,
    }
    run = _Run(
        packing, -(-total // chunk) + 1, meta, full_every, (spectrum, spectrum_every), (on_frame, frame_every), stop
    )
    if trajectory is None:
        return _linear_or_warned(run.advance(total, chunk, progress))
    run.trajectory_every = trajectory_every
    with GSDWriter(trajectory) as run.frames:
        return _linear_or_warned(run.advance(total, chunk, progress))


NONLINEAR_BREAKS = 0.5
"""A motion that broke this fraction of the initial contacts has left the
linear regime of D (dynamics.linear_horizon bounds when it does)."""


def _linear_or_warned(trj: Trajectory) -> Trajectory:
    """The trajectory, with a warning when its motion broke many contacts
    (a fit of it then measures no eigenvalue of D)."""
    counts = np.asarray(trj.contacts)
    breaks = np.asarray(trj.breaks)
    if counts.size and counts[0] > 0:
        broken = int(breaks[breaks > 0].sum())
        if broken > NONLINEAR_BREAKS * counts[0]:
            warnings.warn(
                f"follow: {broken} contact breaks for {int(counts[0])} initial contacts: the motion left the "
                "linear regime (kick smaller; dynamics.linear_horizon says how long a kick stays linear)",
                stacklevel=3,
            )
    return trj


class _Run:
    """One follow(): the recorder, the callbacks and the chunked integration."""

    def __init__(self, packing: Packing, capacity: int, meta: dict, full_every: int, spectrum, frames, stop):
        self.packing, self.meta, self.full_every, self.stop = packing, meta, full_every, stop
        self.spectrum, self.spectrum_every = spectrum
        self.on_frame, self.frame_every = frames
        self.rec = _Recorder(packing, capacity)
        self.spec_t: list[float] = []
        self.spec: list[np.ndarray] = []
        self.frames: GSDWriter | None = None
        self.trajectory_every = 1

    def observe(self, index: int, t: float) -> bool:
        """Record the state at time t (the index-th record); True to stop."""
        k = self.rec.record(t, index % self.full_every == 0)
        if self.spectrum is not None and index % self.spectrum_every == 0:
            self.spec_t.append(t)
            self.spec.append(np.asarray(self.spectrum(self.packing)))
        if self.on_frame is not None and index % self.frame_every == 0:
            self.on_frame(self.packing, t)
        if self.frames is not None and index % self.trajectory_every == 0:
            self.frames.append(self.packing, int(round(t / self.meta["dt"])), self.rec.row(k))
        return bool(self.stop(self.packing, self.rec.row(k))) if self.stop is not None else False

    def result(self, steps: int, seconds: float, stopped: bool) -> Trajectory:
        dt = self.meta["dt"]
        self.meta.update(
            steps=steps,
            seconds=seconds,
            stopped=stopped,
            seconds_per_unit_time=seconds / (steps * dt) if steps else float("nan"),
        )
        return Trajectory(
            **self.rec.arrays(),
            spectrum_t=np.asarray(self.spec_t, float),
            spectrum=self.spec,
            meta=dict(self.meta),
            positions0=self.rec.x0,
            angles0=self.rec.a0,
        )

    def advance(self, total: int, chunk: int, progress) -> Trajectory:
        """Integrate `total` steps in chunks of `chunk` steps, one record per chunk."""
        dt, eta, eta_rot = self.meta["dt"], self.meta["eta"], self.meta["eta_rot"]
        bar = progress_bar(progress, -(-total // chunk), "follow", unit="record")
        start = _time.perf_counter()
        done = 0
        stopped = self.observe(0, 0.0)
        try:
            index = 0
            while done < total and not stopped:
                m = min(chunk, total - done)
                try:
                    self.packing.run(m, dt, eta, eta_rot)
                except SimulationError as exc:
                    err = SimulationError(f"follow: at t = {done * dt:.6g} (within the next {m} steps): {exc}")
                    err.trajectory = self.result(done, _time.perf_counter() - start, False)  # type: ignore[attr-defined]
                    raise err from exc
                done += m
                index += 1
                stopped = self.observe(index, done * dt)
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        return self.result(done, _time.perf_counter() - start, stopped)


def _damping(eta, eta_rot) -> tuple[float | None, float | None]:
    """Validated (eta, eta_rot): both None (Newtonian) or both >= 0."""
    if eta is None:
        if eta_rot is not None:
            raise InvalidInput("eta_rot: only meaningful with eta (damped dynamics)")
        return None, None
    eta = real_number("eta", eta)
    if eta < 0:
        raise InvalidInput(f"eta: damping rate must be >= 0, got {eta}")
    eta_rot = eta if eta_rot is None else real_number("eta_rot", eta_rot)
    if eta_rot < 0:
        raise InvalidInput(f"eta_rot: damping rate must be >= 0, got {eta_rot}")
    return eta, eta_rot


def _spectrum_every(spectrum, spectrum_every) -> int:
    """Records between spectrum calls (1 by default when a spectrum is given)."""
    if spectrum is not None and not callable(spectrum):
        raise InvalidInput("spectrum: expected a callable(packing) or None")
    if spectrum_every is None:
        return 1
    spectrum_every = count("spectrum_every", spectrum_every, minimum=1)
    if spectrum is None:
        raise InvalidInput("spectrum_every: given without a spectrum callable")
    return spectrum_every
