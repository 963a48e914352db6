"""What the stages and the figures both need: the AQS run files read back
(replayed step by step exactly as AQSRun computed them), the growth fit
and the phases of a Newtonian run's M(t), dynamics.follow with a progress
bar, and BLAS held on one thread."""

from __future__ import annotations

import hashlib
from collections import OrderedDict, deque
from collections.abc import Iterator

import numpy as np
from threadpoolctl import threadpool_limits

from ..analysis import GrowthFit, fit_growth, growth_phases
from ..dynamics import follow
from ..model import Model
from ..packing import Packing
from ..progress import Stages
from ..stepping import Relaxation
from ..stepping import step as aqs_step
from ..storage import RunData, RunFile
from .presets import PHASE_RISE, RELAX, TOL


def single_threaded_blas():
    """Context manager: numpy's and scipy's BLAS on one thread inside it
    (threadpoolctl; restored on exit). Dense spectra are then the same bits
    on every run, and a shared 2-core machine does not make BLAS threads spin
    against each other (which makes dense spectra many times slower:
    benchmarks/README.md, "bench_dense.py")."""
    return threadpool_limits(limits=1, user_api="blas")


def read_run(path: str) -> RunData:
    """The whole AQS run file at `path` (storage.RunFile.read)."""
    return RunFile(path).read()


def model_of_run(run: RunData) -> Model:
    """The contact model an AQS run was made with."""
    return Model.from_attrs(run.scene)


def replay_steps(run_path: str, stop: int | None = None) -> Iterator[tuple[int, Packing, bool]]:
    """(step, packing, identical) for step = 0, 1, ... (up to `stop`, else
    every recorded step) of an AQS run, each step recomputed exactly as
    AQSRun did (from a packing rebuilt from the previous state, sheared,
    relaxed: stepping.step); identical says sigma_xy and P equal the records
    bit for bit."""
    rf = RunFile(run_path)
    d = rf.read()
    pr, rec = d.protocol, d.records
    dgamma, method, tol = float(pr["dgamma"]), pr["relax"], float(pr["tol"])
    p = Packing.from_state(rf.state("initial"), model_of_run(d))
    last = len(rec["gamma"]) - 1 if stop is None else stop
    for step in range(last + 1):
        if step:
            p = aqs_step(p, dgamma, Relaxation(method, tol)).after
        same = bool(p.shear_stress() == rec["sigma_xy"][step] and p.pressure() == rec["pressure"][step])
        yield step, p, same


def replay(run_path: str, step: int) -> tuple[Packing, bool]:
    """The packing of an AQS run at `step` (replay_steps) and whether it
    matches the records bit for bit."""
    _, p, same = deque(replay_steps(run_path, step), maxlen=1)[0]
    return p, same


def relax_to_tol(p: Packing):
    """The relaxation of every stage: RELAX to max|f| < TOL (in place)."""
    return p.relax(RELAX, tol=TOL)


def strain_step(p: Packing, dgamma: float) -> Packing:
    """The next strain of the stages' own scans: stepping.step from `p`
    itself (no rebuild from its state) with relax_to_tol."""
    return aqs_step(p, dgamma, relax_to_tol, rebuild=False).after


#: growth fits already made in this process, by the digest of (t, y, power)
_FITS: OrderedDict[str, GrowthFit] = OrderedDict()
_FITS_KEPT = 64


def growth_fit(t, y, power: int = 2) -> GrowthFit:
    """analysis.fit_growth(t, y, power), made once per distinct (t, y, power)
    in this process: several figures fit the same run's M(t) (Figs. 6-11
    through its phases), and one fit costs seconds. The result is frozen,
    so sharing it is safe."""
    t, y = np.ascontiguousarray(t, float), np.ascontiguousarray(y, float)
    key = hashlib.sha1(t.tobytes() + y.tobytes() + str(int(power)).encode()).hexdigest()
    if key not in _FITS:
        _FITS[key] = fit_growth(t, y, power=power)
        while len(_FITS) > _FITS_KEPT:
            _FITS.popitem(last=False)
    return _FITS[key]


def phases(t, M):
    """analysis.growth_phases (on growth_fit of M) with the second
    instability counted when M stays above PHASE_RISE (10) times its plateau
    level (the default 100 is for large packings; a small one's second rise
    is one or two decades)."""
    return growth_phases(t, M, growth=growth_fit(t, M), rise=PHASE_RISE)


def follow_with_bar(prog: Stages, desc: str, packing, time: float, on_frame=None, **kw):
    """dynamics.follow with a bar of its time units in the current stage
    (on_frame, if given, is called as by follow)."""
    with prog.bar(time, desc, unit="time unit", whole=False) as bar:
        now = [0.0]

        def frame(pk, t):
            if on_frame is not None:
                on_frame(pk, t)
            bar.update(t - now[0])
            now[0] = t

        return follow(packing, time, on_frame=frame, **kw)


def orthonormal(a: np.ndarray) -> np.ndarray:
    """An orthonormal basis (QR) of the columns of `a`."""
    q, _ = np.linalg.qr(np.asarray(a, float))
    return q
