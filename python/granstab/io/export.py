"""`granstab export RUN.h5 --format gsd|extxyz --out FILE`: the states of an
AQS run file (the initial one, every checkpoint's and every event's) as one
trajectory, a frame per distinct state in strain order. Each GSD frame
carries its step's record under log/ (NaN for an event's state, which lies
between two steps) and the event's index, kind and strain."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput
from ..model import Model
from ..packing import Packing
from ..schema import RECORD_COLUMNS
from ..state import PackingState
from ..storage import RunData, RunFile
from .extxyz import write_extxyz
from .gsd import STATE_VALUES, GSDWriter

FORMATS = ("gsd", "extxyz")
EVENT_LOG = ("kind", "track", "gamma_c")
"""Columns of the run file's events/table logged for an event's state (as event_<column>)."""


def stored_states(run: RunFile, data: RunData) -> list[tuple[str, PackingState, dict]]:
    """(name, state, its attributes) of every state of the run in strain order
    (ties: by step, then name); a state equal bit for bit to an earlier one
    (the initial state and the first checkpoint) is kept once."""
    found = [(name, run.state(name), run.state_attrs(name)) for name in data.states]
    found.sort(key=lambda s: (s[1].gamma, _step(s[2], data), s[0]))
    kept: list[tuple[str, PackingState, dict]] = []
    for name, state, attrs in found:
        if not any(state == other for _, other, _ in kept if other.gamma == state.gamma):
            kept.append((name, state, attrs))
    return kept


def _step(attrs: dict, data: RunData) -> int:
    """The AQS step of a state: its own (initial, checkpoints) or its event's."""
    if "step" in attrs:
        return int(attrs["step"])
    return int(data.events["step"][int(attrs["event"])])


def frame_log(attrs: dict, data: RunData) -> dict:
    """The per-frame values of a state: its step's record (for an event's
    state NaN, except what the frame computes from the state: STATE_VALUES)
    and the event's columns (-1 / NaN for a step's state)."""
    rec = data.records
    event = int(attrs.get("event", -1))
    log: dict = {"event": event}
    if event < 0:
        rows = np.flatnonzero(np.asarray(rec["step"]) == int(attrs["step"]))
        log.update({c: rec[c][rows[-1]].item() for c in RECORD_COLUMNS if c in rec and rows.size})
    else:
        log.update({c: float("nan") for c in RECORD_COLUMNS if c in rec and c not in STATE_VALUES and c != "step"})
        log["step"] = _step(attrs, data)
    for c in EVENT_LOG:
        log[f"event_{c}"] = data.events[c][event].item() if event >= 0 else (-1 if c != "gamma_c" else float("nan"))
    return log


def export_run(run_path, out, format: str = "gsd") -> int:
    """Write the run file's states to `out` (overwritten) as a GSD or extended
    XYZ trajectory; the number of frames."""
    if format not in FORMATS:
        raise InvalidInput(f"format: expected one of {', '.join(FORMATS)}, got {format!r}")
    run = RunFile(run_path)
    data = run.read()
    model = Model.from_attrs(data.scene)
    states = stored_states(run, data)
    if not states:
        raise InvalidInput(f"{run.path}: the run file holds no state yet")
    if format == "gsd":
        with GSDWriter(out) as w:
            for _, state, attrs in states:
                w.append(Packing.from_state(state, model), _step(attrs, data), frame_log(attrs, data))
    else:
        for k, (name, state, attrs) in enumerate(states):
            write_extxyz(Packing.from_state(state, model), out, append=k > 0, state=name, step=_step(attrs, data))
    return len(states)


def configure_parser(parser) -> None:
    parser.description = __doc__.split("\n\n")[0]
    parser.add_argument("file", help="an AQS run file (granstab aqs, ensemble or reproduce)")
    parser.add_argument("--format", choices=FORMATS, default="gsd", help="gsd (HOOMD schema; default) or extxyz")
    parser.add_argument("--out", required=True, help="the trajectory file to write (overwritten)")


def run_command(args) -> int:
    n = export_run(args.file, args.out, args.format)
    print(f"granstab export: {n} frames of {args.file} written to {args.out} ({args.format})")
    return 0
