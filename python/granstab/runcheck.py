"""Checks of a run file's meaning, after its digests (granstab.digests) have
proved that it is what was written: the checkpoint agrees with the records
and events, and the state it names is in equilibrium at the run's
tolerance. A resumed run and `granstab inspect` both run them; a failed
check is an InvalidInput naming the file and the attribute."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput
from .schema import checkpoint_name
from .storage import RunData, RunFile


@dataclass(frozen=True)
class RunChecks:
    """What the checks found: the digests verified (0 for files before
    schema 3), the checkpoint's step, the records and events, and the
    checkpoint state's max|f| against the tolerance."""

    digests: int
    step: int
    records: int
    events: int
    max_force: float
    tol: float

    def lines(self, schema: int) -> list[str]:
        digests = f"{self.digests} digests verified" if self.digests else f"no digests (schema {schema})"
        return [
            f"  checks: {digests}; checkpoint step {self.step} consistent with {self.records} records "
            f"and {self.events} events",
            f"  every stored state in equilibrium: max|f| <= {self.max_force:.2e} <= tol {self.tol:g}",
        ]


def planned_steps(protocol: dict) -> int:
    """The run's number of AQS steps from its stored protocol (Protocol.steps)."""
    from .aqs.protocol import whole_steps

    return whole_steps(float(protocol["dgamma"]), float(protocol["gamma_max"]))


def check_checkpoint(data: RunData) -> dict:
    """The checkpoint's attributes, checked against the records and events."""
    ck, where = data.checkpoint, f"{data.path}: checkpoint"
    if ck is None:
        raise InvalidInput(f"{data.path}: no checkpoint yet")
    for name in ("step", "births", "events", "gamma", "state", "finished"):
        if name not in ck:
            raise InvalidInput(f"{where} has no attribute {name!r}")
    steps = planned_steps(data.protocol)
    step = ck["step"]
    if not isinstance(step, int) or not 0 <= step <= steps:
        raise InvalidInput(f"{where} attribute step = {step!r} is not a step of the run (0..{steps})")
    rec_steps = np.asarray(data.records.get("step", []))
    if not np.array_equal(rec_steps, np.arange(step + 1)):
        raise InvalidInput(f"{where} attribute step = {step} but the records hold {rec_steps.size} rows")
    if ck["gamma"] != data.records["gamma"][-1]:
        raise InvalidInput(f"{where} attribute gamma = {ck['gamma']!r} is not the last record's strain")
    if ck["state"] != checkpoint_name(step) or ck["state"] not in data.states:
        raise InvalidInput(f"{where} attribute state = {ck['state']!r} does not name its step's state")
    index = np.asarray(data.events.get("index", []))
    if ck["events"] != index.size or not np.array_equal(index, np.arange(index.size)):
        raise InvalidInput(f"{where} attribute events = {ck['events']!r} but the events table has {index.size} rows")
    from .bracketing import EVENT_BIRTH

    births = int(np.sum(np.asarray(data.events.get("kind", [])) == EVENT_BIRTH))
    if ck["births"] != births:
        raise InvalidInput(f"{where} attribute births = {ck['births']!r} but the events table has {births}")
    stop = int(data.protocol.get("stop_after_births", 0))
    if ck["finished"] and not (step == steps or (stop and births >= stop)):
        raise InvalidInput(f"{where} says finished at step {step} of {steps}")
    return ck


def check_equilibrium(path: str, packing, tol: float, what: str = "the checkpoint's state") -> float:
    """max|f| of a stored state's packing; above the run's tolerance (a state
    that was not written as relaxed) it is an InvalidInput naming the file
    and `what`."""
    f = packing.max_force()
    if not (math.isfinite(f) and f <= tol):
        raise InvalidInput(f"{path}: {what} is not in equilibrium (max|f| = {f:.3e} > tol {tol:g})")
    return f


def check_run(run: RunFile) -> tuple[RunData, RunChecks]:
    """Every check of a run file with a checkpoint: the digests, the
    checkpoint against the records, and every stored state (the initial
    one, the events', the checkpoint's) in equilibrium; max_force is the
    largest max|f| of them."""
    from .model import Model
    from .packing import Packing

    data = run.read()
    ck = check_checkpoint(data)
    model, tol = Model.from_attrs(data.scene), float(data.protocol["tol"])
    f = 0.0
    for name in data.states:
        packing = Packing.from_state(run.state(name), model)
        f = max(f, check_equilibrium(run.path, packing, tol, f"state {name}"))
    n_events = len(data.events.get("index", []))
    return data, RunChecks(data.digests_checked, ck["step"], len(data.records["step"]), n_events, f, tol)
