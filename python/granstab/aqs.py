"""Athermal quasi-static shear with eigen-tracking of complex pairs (paper §V).

Each step: affine shear by dgamma, relaxation to max|f| < tol, records
(strain, stresses, z, sliding contacts, residual, timings), a census of the
complex pairs of D (granstab.census), their tracking by eigenvector
overlap, and, when the set of pairs changes within the step, bracketing of
each event (granstab.bracketing): a root-find on the pair's signed squared
gap over probes that are each one AQS sub-step from the saved state before
the step, until gamma_c is known to `bracket_precision`, plus probes at
fixed distances on both sides for the square-root law. Bracketing is a
side computation: the main run stays on its uniform grid of strains.

Reproducibility: every step starts from a Packing rebuilt from the previous
step's state (positions, angles, velocities, contact histories), so the run
does not depend on when checkpoints were written, and a run resumed from its
last checkpoint ends with the same records, bit for bit.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ._arrays import choice, count, float_array, real_number
from .bracketing import EVENT_BIRTH, EVENT_DEATH, bracket_events, summarize_event
from .errors import InvalidInput
from .model import Model
from .packing import RELAX_METHODS, Packing
from .prepare import random_packing
from .progress import Stages, progress_bar
from .spectrum import StabilityProblem, census, growth_rate, pair_vectors
from .stepping import step
from .storage import RunData, RunFile
from .tracking import PairTracker

SPECTRUM_METHODS = ("dense", "slicing", "shift-invert", "none")


@dataclass(frozen=True)
class Protocol:
    """AQS options. Every speed/accuracy trade is here (benchmarks/bench_aqs.py)."""

    dgamma: float = 1e-4
    gamma_max: float = 1e-2
    relax: str = "fire"  # "fire" | "damped" | "newton"
    tol: float = 5e-14
    spectrum: str = "dense"  # "dense" | "slicing" | "shift-invert" | "none"
    k: int = 20  # eigenvalues per shift (shift-invert, slicing)
    targets: tuple = ()  # shifts for "shift-invert" (default: 0 and the tracked pairs)
    band: tuple | None = None  # Re-lambda band of the slicing census (None: all)
    bracket: bool = True
    bracket_precision: float = 1e-9
    bracket_workers: int = 1  # threads for the events of one step (results identical for any number)
    stop_after_births: int = 0  # 0: run to gamma_max
    checkpoint_seconds: float = 60.0
    min_overlap: float = 0.5

    def __post_init__(self):
        for name in ("dgamma", "gamma_max", "tol", "bracket_precision"):
            real_number(name, getattr(self, name), positive=True)
        choice("relax", self.relax, RELAX_METHODS)
        choice("spectrum", self.spectrum, SPECTRUM_METHODS)
        count("k", self.k, minimum=2)
        if self.bracket_precision >= self.dgamma:
            raise InvalidInput(
                f"bracket_precision: must be finer than dgamma ({self.dgamma}), got {self.bracket_precision}"
            )
        count("bracket_workers", self.bracket_workers, minimum=1)
        count("stop_after_births", self.stop_after_births)
        real_number("checkpoint_seconds", self.checkpoint_seconds, minimum=0.0)
        real_number("min_overlap", self.min_overlap, positive=True, below=1.0)
        float_array("targets", self.targets, (None,))
        if self.band is not None:
            lo, hi = float_array("band", self.band, (2,))
            if not lo < hi:
                raise InvalidInput(f"band: expected (low, high) with low < high, got {self.band}")

    @property
    def steps(self) -> int:
        """AQS steps of the whole run: gamma_max / dgamma, to the nearest whole step."""
        return int(round(self.gamma_max / self.dgamma))

    def attrs(self) -> dict:
        d = dataclasses.asdict(self)
        for how in ("bracket_workers", "checkpoint_seconds"):  # how the work is spread and saved, not what is computed
            d.pop(how)
        d["targets"] = np.asarray(self.targets, float)
        d["band"] = np.asarray(self.band if self.band is not None else [], float)
        return d


# ------------------------------------------------------------------ census
@dataclass(frozen=True)
class StepCensus:
    """The complex pairs of one AQS state, as the tracker needs them."""

    pairs: np.ndarray  # eigenvalues (Im > 0 member) of the complex pairs found
    vectors: list  # their right eigenvectors (3N, complex, unit)
    threshold: float
    eigenvalues: np.ndarray | None  # the whole list found (dense / slicing)
    seconds_assembly: float = 0.0
    seconds_spectrum: float = 0.0


def take_census(p, proto: Protocol, tracked=()) -> StepCensus:
    """Complex pairs of D at the packing's state, with their eigenvectors
    (granstab.census; `tracked`: the eigenvalues of the live tracks)."""
    t0 = time.perf_counter()
    prob = StabilityProblem.of(p)
    t1 = time.perf_counter()
    if proto.spectrum in ("dense", "slicing"):
        c = census(
            prob,
            band=proto.band if proto.spectrum == "slicing" else None,
            method=proto.spectrum,
            vectors=True,
            expected_pairs=len(tracked),
            per_shift=proto.k if proto.spectrum == "slicing" else None,
        )
        assert c.vectors is not None  # asked for with vectors=True
        lams, vectors, thr, allv = c.pairs, list(c.vectors.T), c.threshold, c.eigenvalues
    else:
        targets = (list(proto.targets) or [0.0]) + [t.real for t in tracked]
        found = [census(prob, near=sigma, k=proto.k, method="shift-invert") for sigma in targets]
        allv = np.unique(np.concatenate([c.eigenvalues for c in found]))
        thr = max(c.threshold for c in found)
        lams = _dedupe(np.sort_complex(allv[allv.imag > thr]), thr)
        vectors = list(pair_vectors(prob, lams).T)
    t2 = time.perf_counter()
    return StepCensus(np.asarray(lams, complex), vectors, thr, allv, t1 - t0, t2 - t1)


def _dedupe(lams, thr):
    out = []
    for lam in lams:
        if not any(abs(lam - o) <= 10 * thr for o in out):
            out.append(lam)
    return np.asarray(out, complex)


# ---------------------------------------------------------------- the run
@dataclass(frozen=True)
class Scene:
    """The AQS run's packing: n disks at packing fraction phi from `seed`
    (granstab.random_packing, relaxed by `prepare_relax`) under `model`;
    `threads` of the force passes (not part of the results)."""

    n: int = 500
    phi: float = 0.88
    seed: int = 0
    model: Model = field(default_factory=Model)
    prepare_relax: str = "fire"
    threads: int = 1

    def __post_init__(self):
        count("n", self.n, minimum=2)
        real_number("phi", self.phi, positive=True, below=1.0)
        count("seed", self.seed)
        if not isinstance(self.model, Model):
            raise InvalidInput(f"model: expected granstab.Model, got {type(self.model).__name__}")
        choice("prepare_relax", self.prepare_relax, RELAX_METHODS)
        count("threads", self.threads, minimum=1)

    def attrs(self) -> dict:
        return {
            "n": self.n,
            "phi": self.phi,
            "seed": self.seed,
            "prepare_relax": self.prepare_relax,
            **self.model.to_attrs(),
        }


RECORD_COLUMNS = (
    "step",
    "gamma",
    "sigma_xy",
    "pressure",
    "z",
    "sliding",
    "contacts",
    "residual",
    "relax_iterations",
    "n_pairs",
    "max_omega_i",
    "t_shear",
    "t_relax",
    "t_assembly",
    "t_spectrum",
    "t_bracket",
)


class AQSRun:
    """An AQS run bound to its HDF5 file. `run()` starts it or resumes it.
    progress: True, a bar on stderr (tqdm on a terminal, a line every 30 s
    otherwise); a granstab.progress.Stages, a bar of its current stage;
    False, silent. on_step: callable(step, packing, record) after each step
    is recorded (record: that step's row, a dict of RECORD_COLUMNS), e.g. a
    granstab.io.StepFrames trajectory; a resumed run calls it again from
    the step after its checkpoint."""

    def __init__(
        self,
        path,
        scene: Scene | None = None,
        protocol: Protocol | None = None,
        progress: bool | Stages = True,
        packing=None,
        on_step=None,
    ):
        self.file = RunFile(path)
        self.scene = scene or Scene()
        self.proto = protocol or Protocol()
        self.progress = progress
        self._initial = packing
        self._on_step = on_step

    # -------------------------------------------------------- relaxation
    def _relax(self, p):
        if self.proto.relax == "newton":
            return p.relax("newton", tol=self.proto.tol)
        return p.relax(self.proto.relax, tol=self.proto.tol)

    # ------------------------------------------------------------ start
    def _start(self):
        from . import __version__  # the package's, read once from its metadata

        s = self.scene
        p = (
            self._initial
            if self._initial is not None
            else random_packing(s.n, phi=s.phi, seed=s.seed, model=s.model, relax=s.prepare_relax, threads=s.threads)
        )
        self.file.create(s.attrs(), self.proto.attrs(), p.radii, p.masses, __version__)
        return p

    def _check_same(self, data):
        want_s, want_p = self.scene.attrs(), self.proto.attrs()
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
        proto = self.proto
        data = self.file.read() if self.file.exists() else None
        if data is not None:
            self._check_same(data)
        if data is not None and data["checkpoint"] is not None:
            ck, state = self.file.checkpoint_state()
            p = Packing.from_state(state, Model.from_attrs(data["scene"]), threads=self.scene.threads)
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
        pending = _Pending()
        if fresh:
            # step 0: the prepared state, relaxed (friction just switched on)
            t = time.perf_counter()
            r = self._relax(p)
            t_relax = time.perf_counter() - t
            census = self._census(p, tracker)
            m = tracker.match(census.pairs, census.vectors)
            tracker.apply(m, census.pairs, census.vectors, [float("nan")] * len(census.pairs))
            pending.add_step(0, p, r, census, tracker, 0.0, t_relax, 0.0)
            self._recorded(0, p, pending)
            pending.states["initial"] = (p.state, {"step": 0})
            self._checkpoint(pending, p, tracker, 0, births, n_events)
        bar = self._bar(step_no, p.gamma)
        last_ck = time.perf_counter()
        n_steps = proto.steps
        try:
            while step_no < n_steps and not (proto.stop_after_births and births >= proto.stop_after_births):
                step_no += 1
                s = step(p, proto.dgamma, self._relax, threads=self.scene.threads)
                before, p, r = s.before, s.after, s.relaxation
                census = self._census(p, tracker)
                m = tracker.match(census.pairs, census.vectors)
                born_at = [p.gamma] * len(census.pairs)
                t3 = time.perf_counter()
                n_events = self._events(step_no, before, p, m, census, born_at, pending, n_events, tracker.next_id)
                births += len(m.born)
                tracker.apply(m, census.pairs, census.vectors, born_at)
                t4 = time.perf_counter()
                pending.add_step(step_no, p, r, census, tracker, s.seconds_shear, s.seconds_relax, t4 - t3)
                self._recorded(step_no, p, pending)
                if bar is not None:
                    bar.update(
                        1, postfix=f"gamma={p.gamma:.6f} |f|={r.max_force:.1e} pairs={len(census.pairs)} born={births}"
                    )
                if time.perf_counter() - last_ck > proto.checkpoint_seconds:
                    self._checkpoint(pending, p, tracker, step_no, births, n_events)
                    last_ck = time.perf_counter()
            self._checkpoint(pending, p, tracker, step_no, births, n_events, finished=True)
        finally:
            if bar is not None:
                bar.close()
        return self.file.read()

    # -------------------------------------------------------------- helpers
    def _events(self, step, before, p, m, census, born_at, pending, n_events, next_id) -> int:
        """Rows for the births and deaths of one step, each bracketed (when the
        protocol says so) from the state `before` the step; born_at is
        updated with the bracketed strains; new tracks are numbered from
        next_id on. Returns the next event index."""
        proto, g_step = self.proto, (before.gamma, p.gamma)
        requests = [(census.pairs[i], census.vectors[i], True) for i in m.born]
        requests += [(t.lam, t.vector, False) for t in m.died]
        if proto.bracket and requests:
            found = bracket_events(
                before, p.gamma, proto.bracket_precision, self._relax, requests, after=p, workers=proto.bracket_workers
            )
        else:
            found = [(before.gamma, p.gamma, [], None)] * len(requests)
        for k, (lo, hi, probes, state) in enumerate(found):
            if k < len(m.born):
                kind, track = EVENT_BIRTH, next_id + k
                if probes:
                    born_at[m.born[k]] = 0.5 * (lo + hi)
            else:
                kind, track = EVENT_DEATH, m.died[k - len(m.born)].id
            pending.add_event(kind, track, step, lo, hi, probes, g_step, state, n_events, proto.bracket_precision)
            n_events += 1
        return n_events

    def _recorded(self, step, p, pending):
        if self._on_step is not None:
            self._on_step(step, p, {k: v[-1] for k, v in pending.records.items()})

    def _census(self, p, tracker) -> StepCensus:
        if self.proto.spectrum == "none":
            return StepCensus(np.zeros(0, complex), [], 0.0, None)
        return take_census(p, self.proto, [t.lam for t in tracker.tracks])

    def _bar(self, step, gamma):
        return progress_bar(self.progress, self.proto.steps, "AQS", unit="step", initial=step)

    def _checkpoint(self, pending, p, tracker, step, births, n_events, finished=False):
        name = f"checkpoint_{step:08d}"
        pending.states[name] = (p.state, {"step": step})
        ck = {
            "step": step,
            "state": name,
            "births": births,
            "events": n_events,
            "finished": bool(finished),
            "gamma": p.gamma,
        }
        self.file.commit(
            pending.records,
            pending.pairs,
            pending.events,
            pending.probes,
            pending.states,
            checkpoint=ck,
            tracker=tracker.state(),
        )
        pending.clear()


class _Pending:
    """Rows produced since the last commit."""

    def __init__(self):
        self.clear()

    def clear(self):
        self.records = {c: [] for c in RECORD_COLUMNS}
        self.pairs = {"step": [], "gamma": [], "track": [], "re": [], "im": [], "omega_i": []}
        self.events = {}
        self.probes = {"event": [], "gamma": [], "complex": [], "re": [], "im": [], "delta": []}
        self.states = {}

    def add_step(self, step, p, r, census, tracker, t_shear, t_relax, t_bracket):
        rec = self.records
        z = p.contact_numbers()
        rec["step"].append(step)
        rec["gamma"].append(p.gamma)
        rec["sigma_xy"].append(p.shear_stress())
        rec["pressure"].append(p.pressure())
        rec["z"].append(float(z.mean()))
        rec["sliding"].append(p.sliding_contacts())
        rec["contacts"].append(int(z.sum() // 2))
        rec["residual"].append(r.max_force)
        rec["relax_iterations"].append(r.iterations)
        rec["n_pairs"].append(len(census.pairs))
        rec["max_omega_i"].append(max((growth_rate(l) for l in census.pairs), default=0.0))
        rec["t_shear"].append(t_shear)
        rec["t_relax"].append(t_relax)
        rec["t_assembly"].append(census.seconds_assembly)
        rec["t_spectrum"].append(census.seconds_spectrum)
        rec["t_bracket"].append(t_bracket)
        ids = {}
        for t in tracker.tracks:
            ids[complex(t.lam)] = t.id
        for lam in census.pairs:
            self.pairs["step"].append(step)
            self.pairs["gamma"].append(p.gamma)
            self.pairs["track"].append(ids.get(complex(lam), -1))
            self.pairs["re"].append(lam.real)
            self.pairs["im"].append(lam.imag)
            self.pairs["omega_i"].append(growth_rate(lam))

    def add_event(self, kind, track_id, step, lo, hi, probes, g_step, state, index, precision=None):
        row = summarize_event(kind, track_id, step, lo, hi, probes, g_step, precision=precision).row()
        row["index"] = index
        for k, v in row.items():
            self.events.setdefault(k, []).append(v)
        for pr in probes:
            self.probes["event"].append(index)
            self.probes["gamma"].append(pr.gamma)
            self.probes["complex"].append(pr.complex_)
            self.probes["re"].append(pr.lam.real)
            self.probes["im"].append(pr.lam.imag)
            self.probes["delta"].append(pr.delta)
        if state is not None:
            self.states[f"event_{index:05d}"] = (state.state, {"event": index, "kind": kind})
