"""One HDF5 file per run: the scene, the protocol, per-step records, complex
pairs, events and full states (positions, angles, velocities, contacts with
their history) at events and checkpoints.

Crash safety: the file on disk is only ever replaced whole. A commit reads
the current file, appends to that copy in memory, writes it to a temporary
file, flushes it to disk and renames it over the original (an atomic
rename on POSIX), so a run killed at any moment (SIGKILL included) leaves either the previous or the new complete file,
never a torn one. Between commits the run keeps its new rows in memory; a
resumed run recomputes them deterministically from the last checkpoint.

A failed write (disk full, permission denied, a kill) leaves the previous
file as it was and no temporary file behind; it is a StorageError naming
the file and the cause. The names of every group, column and attribute,
and the schema version, are granstab.schema's; every dataset and group
carries a digest (granstab.digests) checked on every read, so a changed
bit is an InvalidInput naming the dataset, never a resumed run.

Layout (h5py; every group readable with any HDF5 tool):
  /                attrs: format, schema (version of this layout), granstab version
  /scene           attrs: n, phi, seed, model fields; datasets: radii, masses
  /protocol        attrs: the AQS options
  /records/<col>   one row per AQS step (gamma, sigma_xy, pressure, ...)
  /pairs/<col>     one row per (step, complex pair): step, gamma, track, re, im, omega_i
  /events/table/<col>   one row per birth/death of a pair
  /events/probes/<col>  the probes of every event (schema.PROBE_COLUMNS)
  /states/<name>   full states (groups with datasets and attrs)
  /checkpoint      attrs: step, name of its state, births, events,
                   finished, gamma; datasets: the tracker's state

A state group (write_state / read_state) holds the datasets positions
(wrapped into the primary cell), images (their int64 image counts), angles,
velocities, angular_velocities, radii, masses, contact_i, contact_j,
contact_tau, contact_sliding and the attrs box, gamma
(granstab.state.PackingState). Files from before the `schema` attribute
are version 1; their states have no images and unwrapped positions,
wrapped on reading; states before version 3 have no sliding flags. A file
of a newer version than SCHEMA_VERSION is refused (its layout may mean
something else).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
from dataclasses import dataclass

import h5py
import numpy as np

from . import digests
from .box import Box
from .errors import InvalidInput, StorageError
from .schema import (
    CHECKPOINT,
    DIGESTED_SINCE,
    FORMAT,
    PROTOCOL,
    SCENE,
    SCHEMA_VERSION,
    STATES,
    TABLES,
    UNRECORDED_PREPARATION,
    column_array,
    read_attrs,
    write_attrs,
)
from .state import PackingState

__all__ = [
    "FORMAT",
    "SCHEMA_VERSION",
    "RunData",
    "RunFile",
    "open_file",
    "read_attrs",
    "read_state",
    "schema_version",
    "stamp_schema",
    "writable_path",
    "write_state",
]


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
    if version > SCHEMA_VERSION or version < 1:
        raise InvalidInput(
            f"{where}: written in schema version {version}, which this granstab does not read "
            f"(it reads 1 to {SCHEMA_VERSION}); read it with a newer granstab"
        )
    return version


def writable_path(path) -> str:
    """`path` as a string, refused up front (InvalidInput naming it) when it
    is empty, a directory, or in a directory that is missing or not writable."""
    if path is None or not os.fspath(path):
        raise InvalidInput("path: empty file name")
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise InvalidInput(f"{path}: is a directory, not a file")
    if not os.path.isdir(folder):
        raise InvalidInput(f"{path}: directory {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InvalidInput(f"{path}: permission denied (cannot write in {folder})")
    if os.path.exists(path) and not os.access(path, os.R_OK):
        raise InvalidInput(f"{path}: permission denied (cannot read it)")
    return path


@contextlib.contextmanager
def open_file(path, mode: str = "r"):
    """An h5py.File: for reading ("r"), a missing, truncated or corrupt file
    or a newer schema is an InvalidInput naming the file; for writing ("w"),
    the file is stamped with SCHEMA_VERSION (and a failure is a
    StorageError naming it, see written)."""
    path = os.fspath(path)
    if mode != "r":
        with written(path) as f:
            yield f
        return
    if not os.path.exists(path):
        raise InvalidInput(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InvalidInput(f"{path}: not a readable HDF5 file (truncated or corrupt?): {exc}") from None
    with f:
        schema_version(f, path)
        yield f


@contextlib.contextmanager
def written(path: str, source: str | None = None, changed=None):
    """An h5py.File open for writing (a copy of `source` if given, else new
    and stamped with the schema), built in memory, signed (granstab.digests)
    when the block ends, then written to a temporary name beside `path`,
    synced and renamed over it. The disk is touched only by that plain
    write, so a full disk or a refused write is an OSError there, never a
    half-written HDF5 file in h5py's hands; it becomes a StorageError
    naming `path` and the cause. On any failure, or an exception in the
    block, `path` is left as it was and the temporary file removed.
    `changed`: the groups whose existing datasets the block modifies (the
    others keep their digests; new datasets are signed in any case; None:
    every dataset is signed afresh)."""
    path = writable_path(path)
    tmp = path + ".tmp"
    try:
        buffer = io.BytesIO(_read_bytes(source) if source is not None else b"")
        with h5py.File(buffer, "a" if source is not None else "w") as f:
            if source is None:
                stamp_schema(f)
            yield f
            digests.sign(f, changed)
        _write_bytes(tmp, buffer.getbuffer())
        os.replace(tmp, path)
        _fsync(os.path.dirname(os.path.abspath(path)))  # the rename itself survives a power loss
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, StorageError):
            raise StorageError(f"{path}: cannot write ({_cause(exc)}); the previous file is unchanged") from None
        raise


def _read_bytes(path: str) -> bytes:
    with open(path, "rb") as fh:
        return fh.read()


def _write_bytes(path: str, data) -> None:
    """`data` into a new file at `path`, synced to disk."""
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _cause(exc: OSError) -> str:
    """The cause of a failed write in words."""
    if exc.errno:
        return os.strerror(exc.errno)
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_state(group, state: PackingState, **attrs) -> None:
    """Write `state` into an empty h5py group (extra `attrs`, e.g. a step, as attributes)."""
    if not isinstance(state, PackingState):
        raise InvalidInput(f"state: expected granstab.PackingState, got {type(state).__name__}")
    for k, v in state.as_arrays().items():
        if np.ndim(v) == 0:
            group.attrs[k] = v
        else:
            group.create_dataset(k, data=np.asarray(v))
    write_attrs(group, attrs)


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
    wrapped, images = Box(state.box_side, state.gamma).wrap(state.positions)
    return dataclasses.replace(state, positions=wrapped, images=images)


def _append_columns(f, path: str, rows: dict):
    """Append equal-length columns under group `path`, creating them as needed."""
    lengths = {len(v) for v in rows.values()}
    if len(lengths) > 1:
        raise InvalidInput(f"{path}: columns of unequal length {sorted(lengths)}")
    if lengths <= {0}:
        return
    g = f.require_group(path)
    for name, values in rows.items():
        values = column_array(name, values)
        if name in g:
            d = g[name]
            old = d.shape[0]
            d.resize(old + values.shape[0], axis=0)
            d[old:] = values
        else:
            g.create_dataset(name, data=values, maxshape=(None,) + values.shape[1:], chunks=True)


def _replace_state(f, name: str, state: PackingState, extra: dict | None = None):
    path = f"{STATES}/{name}"
    if path in f:
        del f[path]
    write_state(f.create_group(path), state, **(extra or {}))


@dataclass(frozen=True)
class RunData:
    """A run file's contents (RunFile.read): scene and protocol attributes,
    radii and masses, the columns of records, pairs, events and probes, the
    names of its states, the checkpoint's attributes (None before the first),
    the tracker's state and the number of digests checked (0 for files
    before schema 3). Also readable as run["records"] etc."""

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
    digests_checked: int = 0

    def __getitem__(self, key: str):
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)


class RunFile:
    """The HDF5 file of one AQS run, written by whole-file replacement."""

    def __init__(self, path):
        if path is None or not os.fspath(path):
            raise InvalidInput("path: empty file name")
        self.path = os.fspath(path)

    def exists(self) -> bool:
        return os.path.exists(self.path)

    def create(self, scene: dict, protocol: dict, radii, masses, version: str):
        with written(self.path) as f:
            f.attrs["format"] = FORMAT
            f.attrs["granstab_version"] = version
            s = f.create_group(SCENE)
            write_attrs(s, scene)
            s.create_dataset("radii", data=radii)
            s.create_dataset("masses", data=masses)
            write_attrs(f.create_group(PROTOCOL), protocol)

    def commit(
        self,
        tables: dict,
        states: dict,
        checkpoint: dict | None = None,
        tracker: dict | None = None,
    ):
        """Append rows ({"records": columns, "pairs": ..., "events": ...,
        "probes": ...}) and states ({name: (PackingState, attrs)}) in one
        atomic file replacement."""
        with written(self.path, source=self.path, changed=[TABLES[t] for t in tables]) as f:
            for table, rows in tables.items():
                _append_columns(f, TABLES[table], rows)
            for name, (state, extra) in states.items():
                _replace_state(f, name, state, extra)
            if checkpoint is not None:
                if CHECKPOINT in f:
                    del f[CHECKPOINT]
                c = f.create_group(CHECKPOINT)
                write_attrs(c, checkpoint)
                for k, v in (tracker or {}).items():
                    c.create_dataset(k, data=np.asarray(v))

    # ---------------------------------------------------------------- reading
    def read(self) -> RunData:
        """The whole run (states by name only; see state), its digests
        checked. A file that is not a complete run file, or whose contents
        do not match their digests, is an InvalidInput naming it and what
        is wrong."""
        with open_file(self.path) as f:
            if f.attrs.get("format") != FORMAT:
                raise InvalidInput(f"{self.path}: not a granstab AQS run file (format {f.attrs.get('format')!r})")
            version = schema_version(f, self.path)
            checked = digests.verify(f, self.path) if version >= DIGESTED_SINCE else 0
            try:
                return self._contents(f, version, checked)
            except (OSError, KeyError) as exc:
                raise InvalidInput(f"{self.path}: incomplete or corrupt run file ({exc})") from None

    def _contents(self, f, version: int, checked: int) -> RunData:
        def columns(path):
            return {k: f[path][k][()] for k in f[path].keys()} if path in f else {}

        ck = f.get(CHECKPOINT)
        return RunData(
            path=self.path,
            schema=version,
            scene={**UNRECORDED_PREPARATION, **read_attrs(f[SCENE])},
            radii=f[f"{SCENE}/radii"][()],
            masses=f[f"{SCENE}/masses"][()],
            protocol=read_attrs(f[PROTOCOL]),
            **{table: columns(path) for table, path in TABLES.items()},
            states=sorted(f[STATES].keys()) if STATES in f else [],
            checkpoint=None if ck is None else read_attrs(ck),
            tracker={} if ck is None else {k: ck[k][()] for k in ck.keys()},
            digests_checked=checked,
        )

    def state(self, name: str) -> PackingState:
        """The state stored under `name` (an InvalidInput naming the file and
        the states it has if there is none)."""
        with open_file(self.path) as f:
            group = f.get(f"{STATES}/{name}")
            if not isinstance(group, h5py.Group):
                have = sorted(f[STATES].keys()) if STATES in f else []
                listed = ", ".join(have[:5]) + (", ..." if len(have) > 5 else "")
                raise InvalidInput(f"{self.path}: no state {name!r} (the file has {len(have)}: {listed})")
            if schema_version(f, self.path) >= DIGESTED_SINCE:
                digests.verify(group, self.path)  # the state's own digests (read() checks the whole file)
            return read_state(group)

    def state_attrs(self, name: str) -> dict:
        """The attributes stored with the state `name` (step, or event and kind)."""
        self.state(name)  # the same error as state() when there is none
        with open_file(self.path) as f:
            return read_attrs(f[f"{STATES}/{name}"])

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
