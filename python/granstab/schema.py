"""The run file's contract: the names of its groups, columns and attributes,
the schema version, and the codec of HDF5 attribute values. Every writer
and reader of run files (aqs, storage, cli inspect, ensemble, reproduce,
tradeoffs, the tests) takes these names from here, so adding a column
touches this file only. Nothing here opens a file (granstab.storage does).

Versions: 1, files from before the `schema` attribute (states without
image counts, positions unwrapped); 2, states with image counts; 3, the
sliding flag of every contact in the states, the probes with their signed
squared gap and role, and a digest of every group (storage checks it on
every read). Versions 1-3 are read; a newer one is refused.
"""

from __future__ import annotations

import numpy as np

FORMAT = "granstab-aqs-1"
SCHEMA_VERSION = 3
"""Version of the HDF5 layout written here (run files, state groups)."""
DIGESTED_SINCE = 3
"""The first schema whose groups carry a digest (older files are read unchecked)."""

# ------------------------------------------------------------- group paths
RECORDS = "records"
PAIRS = "pairs"
EVENTS = "events/table"
PROBES = "events/probes"
STATES = "states"
CHECKPOINT = "checkpoint"
SCENE = "scene"
PROTOCOL = "protocol"
TABLES = {"records": RECORDS, "pairs": PAIRS, "events": EVENTS, "probes": PROBES}
"""RunData's name of each table -> its group in the file."""

UNRECORDED_PREPARATION = {"prepare_start": "uniform", "prepare_finish": "relax"}
"""The scene attributes of a file written before the scene recorded how its
packing was prepared: the preparation of that time (readers fill them in)."""

# ------------------------------------------------------------------ columns
TIMING_COLUMNS = ("t_shear", "t_relax", "t_assembly", "t_spectrum", "t_bracket")
"""Seconds spent per step in each stage: the only columns that differ between
two runs of the same command."""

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
    *TIMING_COLUMNS,
)
"""One row per AQS step (step 0: the prepared state, relaxed)."""

PAIR_COLUMNS = ("step", "gamma", "track", "re", "im", "omega_i")
"""One row per (step, complex pair): its track id (-1: untracked) and eigenvalue."""

EVENT_COLUMNS = (
    "index",
    "kind",
    "track",
    "step",
    "gamma_step_lo",
    "gamma_step_hi",
    "gamma_lo",
    "gamma_hi",
    "gamma_c",
    "lam_c",
    "probes",
    "x_complex",
    "x_complex_err",
    "gamma_c_fit_complex",
    "gamma_c_fit_complex_err",
    "x_real",
    "x_real_err",
    "gamma_c_fit_real",
    "gamma_c_fit_real_err",
)
"""One row per birth or death of a pair (bracketing.EventSummary's fields and the event's index)."""

PROBE_COLUMNS = ("event", "gamma", "complex", "re", "im", "delta", "gap2", "role")
"""One row per probe of an event: the fields of rootfind.Probe (lam as re, im)."""
PROBE_ROLE_DTYPE = "S4"
"""Roles ("end", "root", "fit") are stored as fixed-length byte strings."""

CHECKPOINT_ATTRS = ("step", "state", "births", "events", "finished", "gamma")
"""The checkpoint's attributes; its datasets are the tracker's state."""

STATE_DIGEST = "digest"
"""The attribute of every group that holds the digest of its contents."""


def checkpoint_name(step: int) -> str:
    return f"checkpoint_{step:08d}"


def event_state_name(index: int) -> str:
    return f"event_{index:05d}"


def empty_table(columns) -> dict:
    """A table to fill row by row: {column: []}."""
    return {c: [] for c in columns}


def probe_row(event: int, probe) -> dict:
    """The probe columns of one rootfind.Probe of event `event`."""
    return {
        "event": event,
        "gamma": probe.gamma,
        "complex": probe.complex_,
        "re": probe.lam.real,
        "im": probe.lam.imag,
        "delta": probe.delta,
        "gap2": probe.gap2,
        "role": probe.role,
    }


def column_array(name: str, values) -> np.ndarray:
    """A column as it is stored (roles as fixed-length bytes)."""
    if name == "role":
        return np.asarray(values, dtype=PROBE_ROLE_DTYPE)
    return np.asarray(values)


def event_probes(probes: dict, event: int) -> list:
    """The rootfind.Probe records of event `event` from a probes table read
    back (bracketing.summarize_event recomputes the event's row from them).
    Files before schema 3 have no gap2 or role: nan and "root"."""
    from .rootfind import Probe

    rows = np.flatnonzero(np.asarray(probes.get("event", []), dtype=np.int64) == event)
    n = len(probes.get("event", []))
    gap2 = probes.get("gap2", np.full(n, np.nan))
    role = probes.get("role", ["root"] * n)
    return [
        Probe(
            gamma=float(probes["gamma"][k]),
            complex_=bool(probes["complex"][k]),
            lam=complex(probes["re"][k], probes["im"][k]),
            delta=float(probes["delta"][k]),
            gap2=float(gap2[k]),
            role=decode_value(role[k]),
        )
        for k in rows
    ]


# --------------------------------------------------------- attribute codec
def encode_value(value):
    """An attribute value as HDF5 stores it: None as "" (HDF5 has no null)."""
    return "" if value is None else value


def decode_value(value):
    """An HDF5 attribute or table value as a Python value: bytes decoded,
    numpy scalars as Python numbers, arrays as they are."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_attrs(obj, attrs: dict) -> None:
    """Set attributes of an HDF5 object (encode_value of each)."""
    for k, v in attrs.items():
        obj.attrs[k] = encode_value(v)


def read_attrs(obj, skip=(STATE_DIGEST,)) -> dict:
    """The attributes of an HDF5 object as Python values (decode_value),
    without the digest (and the other names in `skip`)."""
    return {k: decode_value(v) for k, v in obj.attrs.items() if k not in skip}
