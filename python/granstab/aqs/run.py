"""The AQS loop and its resume (AQSRun): step, relax, census, tracking,
bracketing of events, rows and checkpoints into the run file.

Reproducibility: every step starts from a Packing rebuilt from the previous
step's state (positions, angles, velocities, contact histories with their
sliding flags), so the run does not depend on when checkpoints were
written, and a run resumed from its last checkpoint ends with the same
records, bit for bit.
"""

from __future__ import annotations

import contextlib
import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..bracketing import EVENT_BIRTH, EVENT_DEATH, EventPool, EventsInFlight, event_workers, submit_events
from ..budget import check_memory, dense_spectrum_bytes, packing_bytes
from ..errors import InvalidInput
from ..model import Model
from ..packing import Packing
from ..prepare import random_packing
from ..progress import Stages, progress_bar
from ..runcheck import check_checkpoint, check_equilibrium
from ..runlock import exclusive_writer
from ..schema import UNRECORDED_PREPARATION as PREPARATION_ATTRS
from ..schema import checkpoint_name
from ..stepping import AQSStep, Relaxation, step
from ..storage import RunData, RunFile, writable_path
from ..tracking import PairTracker
from ..version import __version__
from .census import StepCensus, step_census
from .protocol import Protocol, Scene
from .rows import PendingRows

CROWDED_STEP = 8
"""This many events in one AQS step are warned about (the step is too large)."""


@dataclass
class _StepInFlight:
    """An AQS step whose events are being bracketed while the run takes the
    next step: what its rows need once they are (AQSRun._land)."""

    number: int
    step: AQSStep
    census: StepCensus
    kinds: list  # (EVENT_BIRTH or EVENT_DEATH, track id) of each event, in the order submitted
    events: EventsInFlight | None  # None: not bracketed
    births: int = 0  # births so far, this step's included
    new_tracks: list = field(default_factory=list)  # the tracks opened by this step, in the order of `born`
    seconds_bracket: float = 0.0


JAMMED_Z = 3.0
"""Below this mean contact number (isostatic for frictional disks) a scene is not jammed."""


class AQSRun:
    """An AQS run bound to its HDF5 file. `run()` starts it or resumes it.
    progress: True, a bar on stderr (tqdm on a terminal, a line every 30 s
    otherwise); a granstab.progress.Stages, a bar of its current stage;
    False, silent. on_step: callable(step, packing, record) after each step
    is recorded (record: that step's row, a dict of schema.RECORD_COLUMNS),
    e.g. a granstab.io.StepFrames trajectory; a resumed run calls it again
    from the step after its checkpoint. memory_limit: bytes the scene may
    take (default: the memory available; -1: no check), granstab.budget."""

    def __init__(
        self,
        path,
        scene: Scene | None = None,
        protocol: Protocol | None = None,
        progress: bool | Stages = True,
        packing=None,
        on_step=None,
        memory_limit: int | None = None,
    ):
        self.file = RunFile(path)
        self.scene = scene or Scene()
        self.proto = protocol or Protocol()
        self.progress = progress
        self._initial = packing
        self._on_step = on_step
        self.memory_limit = memory_limit
        self._warned_crowded = False
        self._pool: EventPool | None = None  # worker processes for the events of a step (bracket_workers > 1)

    # -------------------------------------------------------- relaxation
    def _relax_start(self, p):
        """The prepared state with friction on (an equilibrium already: every
        history is zero); "tangent" needs a state before a step, so FIRE."""
        method = "fire" if self.proto.relax == "tangent" else self.proto.relax
        return p.relax(method, tol=self.proto.tol)

    # ------------------------------------------------------------ start
    def _start(self):
        s = self.scene
        if self._initial is None:
            dense = dense_spectrum_bytes(s.n) if self.proto.spectrum == "dense" else 0
            check_memory(f"n = {s.n}", packing_bytes(s.n) + dense, self.memory_limit)
        p = (
            self._initial
            if self._initial is not None
            else random_packing(s.n, phi=s.phi, seed=s.seed, model=s.model, relax=s.prepare_relax, threads=s.threads)
        )
        p.reachable_tolerance(self.proto.tol)  # refused before the file is written
        z = float(p.contact_numbers().mean())
        if z < JAMMED_Z:
            warnings.warn(
                f"scene n = {s.n}, phi = {s.phi}: mean contact number z = {z:.2f} < {JAMMED_Z:g}, "
                "the packing is not jammed (no rigid contact network: its spectrum is that of loose disks)",
                stacklevel=3,
            )
        self.file.create(s.attrs(), self.proto.attrs(), p.radii, p.masses, __version__)
        return p

    def _check_same(self, data):
        """The file's scene and protocol are this run's. How the packing was
        prepared is not compared once the file has a checkpoint: the run goes
        on from its stored state (an older file, prepared by an older default,
        resumes)."""
        want_s, want_p = self.scene.attrs(), self.proto.attrs()
        if data["checkpoint"] is not None:
            want_s = {k: v for k, v in want_s.items() if k not in PREPARATION_ATTRS}
        for name, want, got in (("scene", want_s, data["scene"]), ("protocol", want_p, data["protocol"])):
            for key, v in want.items():
                g = got.get(key)
                same = np.array_equal(np.asarray(v), np.asarray(g)) if isinstance(v, np.ndarray) else v == g
                if not same:
                    raise InvalidInput(
                        f"{self.file.path}: exists with {name} {key} = {g!r}, not {v!r}; "
                        "use another output file (or delete it) to start a new run"
                    )

    def run(self) -> RunData:
        """Start or resume the run, as the only writer of its file (a second
        writer is refused, see granstab.runlock); a resumed file must pass
        every check of granstab.runcheck first."""
        writable_path(self.file.path)
        with exclusive_writer(self.file.path):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.file.path + ".tmp")  # left by a writer that was killed
            workers = event_workers(self.proto.bracket_workers, self.scene.n) if self.proto.bracket else 1
            with EventPool(workers) if workers > 1 else contextlib.nullcontext() as pool:
                self._pool = pool
                return self._run()

    def _run(self) -> RunData:
        proto = self.proto
        data = self.file.read() if self.file.exists() else None
        if data is not None:
            self._check_same(data)
        if data is not None and data["checkpoint"] is not None:
            ck = check_checkpoint(data)
            state = self.file.state(ck["state"])
            p = Packing.from_state(state, Model.from_attrs(data["scene"]), threads=self.scene.threads)
            check_equilibrium(self.file.path, p, proto.tol)
            tracker = PairTracker.from_state(data["tracker"], proto.min_overlap)
            step_no, births, n_events = int(ck["step"]), int(ck["births"]), int(ck["events"])
            fresh = False
            if ck.get("finished"):
                return self.file.read()
        else:  # new, or killed before its first checkpoint
            p = self._start()
            step_no, births, n_events = 0, 0, 0
            tracker = PairTracker(proto.min_overlap)
            fresh = True
        pending = PendingRows()
        if fresh:
            # step 0: the prepared state, relaxed (friction just switched on)
            t = time.perf_counter()
            r = self._relax_start(p)
            t_relax = time.perf_counter() - t
            census = step_census(p, self.proto, [t.lam for t in tracker.tracks])
            m = tracker.match(census.pairs, census.vectors)
            tracker.apply(m, census.pairs, census.vectors, [float("nan")] * len(census.pairs))
            pending.add_step(0, p, r, census, tracker, 0.0, t_relax, 0.0)
            self._recorded(0, p, pending)
            pending.states["initial"] = (p.state, {"step": 0})
            self._checkpoint(pending, p, tracker, 0, births, n_events)
        bar = self._bar(step_no)
        self._last_ck = time.perf_counter()
        n_steps = proto.steps
        flight: _StepInFlight | None = None
        try:
            while step_no < n_steps and not (proto.stop_after_births and births >= proto.stop_after_births):
                step_no += 1
                s = step(p, proto.dgamma, Relaxation(proto.relax, proto.tol), threads=self.scene.threads)
                p = s.after
                census = step_census(p, self.proto, [t.lam for t in tracker.tracks])
                m = tracker.match(census.pairs, census.vectors)
                if flight is not None:  # its events were bracketed while this step relaxed and took its census
                    n_events = self._land(flight, pending, tracker, n_events, bar)
                t = time.perf_counter()
                flight = self._submit(step_no, s, m, census, tracker.next_id)
                births += len(m.born)
                flight.births = births
                # the births' strains are the step's end until their brackets land (_land)
                flight.new_tracks = tracker.apply(m, census.pairs, census.vectors, [p.gamma] * len(census.pairs))
                flight.seconds_bracket = time.perf_counter() - t
            if flight is not None:
                n_events = self._land(flight, pending, tracker, n_events, bar, checkpoint=False)
            self._checkpoint(pending, p, tracker, step_no, births, n_events, finished=True)
        finally:
            if bar is not None:
                bar.close()
        return self.file.read()

    # -------------------------------------------------------------- helpers
    def _submit(self, step_no, s, m, census, next_id) -> _StepInFlight:
        """The births and deaths of the AQS step `s` sent to be bracketed (when
        the protocol says so) from the state before the step with the step's
        own relaxation: in the event pool's workers while the run goes on, or
        here and now without one. New tracks are numbered from next_id on."""
        proto = self.proto
        requests = [(census.pairs[i], census.vectors[i], True) for i in m.born]
        requests += [(t.lam, t.vector, False) for t in m.died]
        if len(requests) >= CROWDED_STEP and not self._warned_crowded:
            self._warned_crowded = True
            warnings.warn(
                f"step {step_no}: {len(requests)} births and deaths of pairs within one step of dgamma = {proto.dgamma:g}; "
                "events that close together may be merged or missed by the tracking: use a smaller dgamma",
                stacklevel=4,
            )
        kinds = [(EVENT_BIRTH, next_id + k) for k in range(len(m.born))] + [(EVENT_DEATH, t.id) for t in m.died]
        found = None
        if proto.bracket and requests:
            after = s.after
            found = submit_events(
                s.before, after.gamma, proto.bracket_precision, s.relax, requests, after=after, pool=self._pool
            )
        return _StepInFlight(step_no, s, census, kinds, found)

    def _land(self, flight: _StepInFlight, pending, tracker, n_events, bar, checkpoint=True) -> int:
        """The rows of a step in flight once its events are bracketed: the
        events (the bracketed birth strains into the new tracks), the step's
        record and pairs, and a checkpoint when one is due. Returns the next
        event index."""
        proto, s = self.proto, flight.step
        t = time.perf_counter()
        found = flight.events.result() if flight.events is not None else [None] * len(flight.kinds)
        g_step = (s.before.gamma, s.after.gamma)
        for k, ((kind, track), b) in enumerate(zip(flight.kinds, found)):
            lo, hi, probes, state = (
                (s.before.gamma, s.after.gamma, [], None) if b is None else (b.lo, b.hi, b.probes, b.state)
            )
            if kind == EVENT_BIRTH and probes:
                flight.new_tracks[k].born = 0.5 * (lo + hi)
            pending.add_event(
                kind, track, flight.number, lo, hi, probes, g_step, state, n_events, proto.bracket_precision
            )
            n_events += 1
        seconds = flight.seconds_bracket + time.perf_counter() - t
        p, r = s.after, s.relaxation
        pending.add_step(flight.number, p, r, flight.census, tracker, s.seconds_shear, s.seconds_relax, seconds)
        self._recorded(flight.number, p, pending)
        if bar is not None:
            bar.update(
                1,
                postfix=f"gamma={p.gamma:.6f} |f|={r.max_force:.1e} pairs={len(flight.census.pairs)} born={flight.births}",
            )
        if checkpoint and time.perf_counter() - self._last_ck > proto.checkpoint_seconds:
            self._checkpoint(pending, p, tracker, flight.number, flight.births, n_events)
            self._last_ck = time.perf_counter()
        return n_events

    def _recorded(self, step, p, pending):
        if self._on_step is not None:
            self._on_step(step, p, {k: v[-1] for k, v in pending.tables["records"].items()})

    def _bar(self, step):
        return progress_bar(self.progress, self.proto.steps, "AQS", unit="step", initial=step)

    def _checkpoint(self, pending, p, tracker, step, births, n_events, finished=False):
        name = checkpoint_name(step)
        pending.states[name] = (p.state, {"step": step})
        ck = {
            "step": step,
            "state": name,
            "births": births,
            "events": n_events,
            "finished": bool(finished),
            "gamma": p.gamma,
        }
        self.file.commit(pending.tables, pending.states, checkpoint=ck, tracker=tracker.state())
        pending.clear()
