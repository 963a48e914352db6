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
  /                attrs: format, granstab version
  /scene           attrs: n, phi, seed, model fields; datasets: radii, masses
  /protocol        attrs: the AQS options
  /records/<col>   one row per AQS step (gamma, sigma_xy, pressure, ...)
  /pairs/<col>     one row per (step, complex pair): step, track, re, im
  /events/table/<col>   one row per birth/death of a pair
  /events/probes/<col>  bisection probes of every event
  /states/<name>   full states (groups with datasets and attrs)
  /checkpoint      attrs: step, name of its state; the tracker's state
"""

from __future__ import annotations

import os
import shutil

import h5py
import numpy as np

FORMAT = "granstab-aqs-1"


def packing_state(p) -> dict:
    """Everything a Packing needs to be rebuilt bit for bit."""
    i, j, tau = p.contacts
    return {
        "positions": p.positions,
        "angles": p.angles,
        "velocities": p.velocities,
        "angular_velocities": p.angular_velocities,
        "radii": p.radii,
        "masses": p.masses,
        "contact_i": i,
        "contact_j": j,
        "contact_tau": tau,
        "box": p.box,
        "gamma": p.gamma,
    }


def packing_from_state(state: dict, model, threads: int = 1):
    from .packing import Packing

    return Packing(
        state["positions"],
        state["radii"],
        box=float(state["box"]),
        gamma=float(state["gamma"]),
        model=model,
        angles=state["angles"],
        velocities=state["velocities"],
        masses=state["masses"],
        angular_velocities=state["angular_velocities"],
        contacts=(state["contact_i"], state["contact_j"], state["contact_tau"]),
        threads=threads,
    )


def _write_attrs(group, attrs: dict):
    for k, v in attrs.items():
        group.attrs[k] = "" if v is None else v


def _read_attrs(group) -> dict:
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
        raise ValueError(f"{path}: columns of unequal length {lengths}")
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


def _write_state(f, name: str, state: dict, extra: dict | None = None):
    path = f"states/{name}"
    if path in f:
        del f[path]
    g = f.create_group(path)
    for k, v in state.items():
        if np.ndim(v) == 0:
            g.attrs[k] = v
        else:
            g.create_dataset(k, data=np.asarray(v))
    _write_attrs(g, extra or {})


def read_state(group) -> dict:
    state = {k: group[k][()] for k in group.keys()}
    state.update({k: v for k, v in _read_attrs(group).items()})
    return state


class RunFile:
    """The HDF5 file of one AQS run, written by whole-file replacement."""

    def __init__(self, path: str):
        self.path = os.fspath(path)

    def exists(self) -> bool:
        return os.path.exists(self.path)

    def create(self, scene: dict, protocol: dict, radii, masses, version: str):
        tmp = self.path + ".tmp"
        with h5py.File(tmp, "w") as f:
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
        """Append rows and states in one atomic file replacement."""
        tmp = self.path + ".tmp"
        shutil.copyfile(self.path, tmp)
        with h5py.File(tmp, "a") as f:
            _append_columns(f, "records", records)
            _append_columns(f, "pairs", pairs)
            _append_columns(f, "events/table", events)
            _append_columns(f, "events/probes", probes)
            for name, (state, extra) in states.items():
                _write_state(f, name, state, extra)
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
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, self.path)

    # ---------------------------------------------------------------- reading
    def read(self) -> dict:
        """The whole run as plain Python / numpy objects (states excluded;
        see read_named_state)."""
        with h5py.File(self.path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ValueError(f"{self.path}: not a granstab AQS run file (format {f.attrs.get('format')!r})")

            def columns(path):
                return {k: f[path][k][()] for k in f[path].keys()} if path in f else {}

            out = {
                "scene": _read_attrs(f["scene"]),
                "radii": f["scene/radii"][()],
                "masses": f["scene/masses"][()],
                "protocol": _read_attrs(f["protocol"]),
                "records": columns("records"),
                "pairs": columns("pairs"),
                "events": columns("events/table"),
                "probes": columns("events/probes"),
                "states": sorted(f["states"].keys()) if "states" in f else [],
                "checkpoint": None,
                "tracker": {},
            }
            if "checkpoint" in f:
                out["checkpoint"] = _read_attrs(f["checkpoint"])
                out["tracker"] = {k: f["checkpoint"][k][()] for k in f["checkpoint"].keys()}
            return out

    def read_named_state(self, name: str) -> dict:
        with h5py.File(self.path, "r") as f:
            if f"states/{name}" not in f:
                raise KeyError(f"{self.path}: no state {name!r}")
            return read_state(f[f"states/{name}"])
