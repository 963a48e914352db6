"""One HDF5 file per run: the scene, the protocol, per-step records, complex
pairs, events and full states (positions, angles, velocities, contacts with
their history) at events and checkpoints.

Crash safety: the file on disk is only ever replaced whole. A commit copies
the current file, appends to the copy, flushes it to disk and renames it
over the original (an atomic rename on POSIX), so a run killed at any moment
(SIGKILL included) leaves either the previous or the new complete file,
never a torn one. Between commits the run keeps its new rows in memory; a
resumed run recomputes them deterministically from the last checkpoint.

Layout (h5py; every group readable with any HDF5 tool):
  /                attrs: format, schema (version of this layout), granstab version
  /scene           attrs: n, phi, seed, model fields; datasets: radii, masses
  /protocol        attrs: the AQS options
  /records/<col>   one row per AQS step (gamma, sigma_xy, pressure, ...)
  /pairs/<col>     one row per (step, complex pair): step, track, re, im
  /events/table/<col>   one row per birth/death of a pair
  /events/probes/<col>  bisection probes of every event
  /states/<name>   full states (groups with datasets and attrs)
  /checkpoint      attrs: step, name of its state; the tracker's state

A state group (write_state / read_state) holds the datasets positions
(wrapped into the primary cell), images (their int64 image counts), angles, velocities, angular_velocities, radii, masses, contact_i, contact_j,
contact_tau and the attrs box, gamma (granstab.state.PackingState). Files
from before the `schema` attribute are version 1; their states have no
images and unwrapped positions, wrapped on reading. A file of a newer version
than SCHEMA_VERSION is refused (its layout may mean something else).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
from dataclasses import dataclass

import h5py
import numpy as np

from .box import Box
from .errors import InvalidInput
from .state import PackingState

FORMAT = "granstab-aqs-1"
SCHEMA_VERSION = 2
"""Version of the HDF5 layout written here (run files, state groups)."""


# ------------------------------------------------------------ the schema
def stamp_schema(f) -> None:
    """Mark an HDF5 file (opened for writing) as written in this schema."""
    f.attrs["schema"] = SCHEMA_VERSION


def schema_version(f, where: str) -> int:
    """The schema of an open file: 1 without the attribute (files written
    before it), refused when newer than this granstab reads."""
    version = f.attrs.get("schema", 1)
    try:
        version = int(version)
    except (TypeError, ValueError):
        raise InvalidInput(f"{where}: schema attribute is {version!r}, not a version number") from None
    if version > SCHEMA_VERSION:
        raise InvalidInput(
            f"{where}: written in schema version {version}, newer than this granstab reads "
            f"(up to {SCHEMA_VERSION}); read it with a newer granstab"
        )
    return version


@contextlib.contextmanager
def open_file(path, mode: str = "r"):
    """An h5py.File: for reading ("r"), a missing, truncated or corrupt file
    or a newer schema is an InvalidInput naming the file; for writing ("w"),
    the file is stamped with SCHEMA_VERSION."""
    path = os.fspath(path)
    if mode == "r" and not os.path.exists(path):
        raise InvalidInput(f"{path}: no such file")
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise InvalidInput(f"{path}: not a readable HDF5 file (truncated or corrupt?): {exc}") from None
    with f:
        if mode == "r":
            schema_version(f, path)
        else:
            stamp_schema(f)
        yield f


def write_state(group, state: PackingState, **attrs) -> None:
    """Write `state` into an empty h5py group (extra `attrs`, e.g. a step, as attributes)."""
    if not isinstance(state, PackingState):
        raise InvalidInput(f"state: expected granstab.PackingState, got {type(state).__name__}")
    for k, v in state.as_arrays().items():
        if np.ndim(v) == 0:
            group.attrs[k] = v
        else:
            group.create_dataset(k, data=np.asarray(v))
    _write_attrs(group, attrs)


def read_state(group) -> PackingState:
    """The PackingState in an h5py group written by write_state (or by any
    granstab that wrote schema version 1: its positions are wrapped here)."""
    where = f"{group.file.filename}:{group.name}"
    try:
        arrays = {k: group[k][()] for k in group.keys()}
        arrays.update(read_attrs(group))
    except (OSError, KeyError) as exc:
        raise InvalidInput(f"{where}: unreadable state ({exc})") from None
    state = PackingState.from_arrays(arrays, where)
    if "images" in arrays:
        return state
    wrapped, images = Box(state.box, state.gamma).wrap(state.positions)
    return dataclasses.replace(state, positions=wrapped, images=images)


def _write_attrs(group, attrs: dict):
    for k, v in attrs.items():
        group.attrs[k] = "" if v is None else v


def read_attrs(group) -> dict:
    """The attributes of an HDF5 object as Python values (bytes decoded, numpy scalars as Python ones)."""
    out = {}
    for k, v in group.attrs.items():
        if isinstance(v, bytes):
            v = v.decode()
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out


def _append_columns(f, path: str, rows: dict):
    """Append equal-length columns under group `path`, creating them as needed."""
    if not rows:
        return
    g = f.require_group(path)
    lengths = {len(v) for v in rows.values()}
    if len(lengths) != 1:
        raise InvalidInput(f"{path}: columns of unequal length {sorted(lengths)}")
    if lengths == {0}:
        return
    for name, values in rows.items():
        values = np.asarray(values)
        if name in g:
            d = g[name]
            old = d.shape[0]
            d.resize(old + values.shape[0], axis=0)
            d[old:] = values
        else:
            g.create_dataset(name, data=values, maxshape=(None,) + values.shape[1:], chunks=True)


def _replace_state(f, name: str, state: PackingState, extra: dict | None = None):
    path = f"states/{name}"
    if path in f:
        del f[path]
    write_state(f.create_group(path), state, **(extra or {}))


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@dataclass(frozen=True)
class RunData:
    """A run file's contents (RunFile.read): scene and protocol attributes,
    radii and masses, the columns of records, pairs, events and probes, the
    names of its states, the checkpoint's attributes (None before the first)
    and the tracker's state. Also readable as run["records"] etc."""

    path: str
    schema: int
    scene: dict
    radii: np.ndarray
    masses: np.ndarray
    protocol: dict
    records: dict
    pairs: dict
    events: dict
    probes: dict
    states: list
    checkpoint: dict | None
    tracker: dict

    def __getitem__(self, key: str):
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)


class RunFile:
    """The HDF5 file of one AQS run, written by whole-file replacement."""

    def __init__(self, path: str):
        self.path = os.fspath(path)

    def exists(self) -> bool:
        return os.path.exists(self.path)

    def create(self, scene: dict, protocol: dict, radii, masses, version: str):
        tmp = self.path + ".tmp"
        with open_file(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["granstab_version"] = version
            s = f.create_group("scene")
            _write_attrs(s, scene)
            s.create_dataset("radii", data=radii)
            s.create_dataset("masses", data=masses)
            _write_attrs(f.create_group("protocol"), protocol)
            f.flush()
        self._publish(tmp)

    def commit(
        self,
        records: dict,
        pairs: dict,
        events: dict,
        probes: dict,
        states: dict,
        checkpoint: dict | None = None,
        tracker: dict | None = None,
    ):
        """Append rows and states ({name: (PackingState, attrs)}) in one atomic
        file replacement."""
        tmp = self.path + ".tmp"
        shutil.copyfile(self.path, tmp)
        with h5py.File(tmp, "a") as f:
            _append_columns(f, "records", records)
            _append_columns(f, "pairs", pairs)
            _append_columns(f, "events/table", events)
            _append_columns(f, "events/probes", probes)
            for name, (state, extra) in states.items():
                _replace_state(f, name, state, extra)
            if checkpoint is not None:
                if "checkpoint" in f:
                    del f["checkpoint"]
                c = f.create_group("checkpoint")
                _write_attrs(c, checkpoint)
                for k, v in (tracker or {}).items():
                    c.create_dataset(k, data=np.asarray(v))
            f.flush()
        self._publish(tmp)

    def _publish(self, tmp: str):
        _fsync(tmp)
        os.replace(tmp, self.path)
        _fsync(os.path.dirname(os.path.abspath(self.path)))  # the rename itself survives a power loss

    # ---------------------------------------------------------------- reading
    def read(self) -> RunData:
        """The whole run (states by name only; see state). A file that is not
        a complete run file is an InvalidInput naming it and what is wrong."""
        with open_file(self.path) as f:
            if f.attrs.get("format") != FORMAT:
                raise InvalidInput(f"{self.path}: not a granstab AQS run file (format {f.attrs.get('format')!r})")
            try:
                return self._contents(f)
            except (OSError, KeyError) as exc:
                raise InvalidInput(f"{self.path}: incomplete or corrupt run file ({exc})") from None

    def _contents(self, f) -> RunData:
        def columns(path):
            return {k: f[path][k][()] for k in f[path].keys()} if path in f else {}

        ck = f.get("checkpoint")
        return RunData(
            path=self.path,
            schema=schema_version(f, self.path),
            scene=read_attrs(f["scene"]),
            radii=f["scene/radii"][()],
            masses=f["scene/masses"][()],
            protocol=read_attrs(f["protocol"]),
            records=columns("records"),
            pairs=columns("pairs"),
            events=columns("events/table"),
            probes=columns("events/probes"),
            states=sorted(f["states"].keys()) if "states" in f else [],
            checkpoint=None if ck is None else read_attrs(ck),
            tracker={} if ck is None else {k: ck[k][()] for k in ck.keys()},
        )

    def state(self, name: str) -> PackingState:
        """The state stored under `name` (an InvalidInput naming the file and
        the states it has if there is none)."""
        with open_file(self.path) as f:
            group = f.get(f"states/{name}")
            if not isinstance(group, h5py.Group):
                have = sorted(f["states"].keys()) if "states" in f else []
                listed = ", ".join(have[:5]) + (", ..." if len(have) > 5 else "")
                raise InvalidInput(f"{self.path}: no state {name!r} (the file has {len(have)}: {listed})")
            return read_state(group)

    def state_attrs(self, name: str) -> dict:
        """The attributes stored with the state `name` (step, or event and kind)."""
        self.state(name)  # the same error as state() when there is none
        with open_file(self.path) as f:
            return read_attrs(f[f"states/{name}"])

    def checkpoint_state(self) -> tuple[dict, PackingState]:
        """The checkpoint's attributes and the state it names."""
        ck = self.read().checkpoint
        if ck is None:
            raise InvalidInput(f"{self.path}: no checkpoint yet")
        if "state" not in ck:
            raise InvalidInput(f"{self.path}: the checkpoint names no state (attributes {sorted(ck)})")
        try:
            return ck, self.state(ck["state"])
        except InvalidInput as exc:
            raise InvalidInput(f"checkpoint: {exc}") from None
