"""A parameter sweep: the product of the listed values of a TOML file, times
the seeds.

The file has a `[scene]` and a `[protocol]` table. Their keys are the
fields of granstab.aqs.Scene and granstab.model.Model (scene) and of
granstab.aqs.Protocol (protocol), so the keys and their types have one
source; `stiffness` and `births` are accepted under the names the
`granstab aqs` options give them. Any value may be a list of values (a
field whose value is itself a list, `band` or `targets`, takes a list of
lists). The samples are `seeds = [0, 1, ...]` or `seeds = {count = 100}`
(optionally `start = ...`) at the top level, or `seed` in `[scene]`.

Every member is built (and so validated by Scene, Model and Protocol) when
the file is read: a bad file fails before any run starts, with an
InvalidInput naming the key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import tomllib
import typing
from dataclasses import dataclass

import numpy as np

from .._arrays import count
from ..aqs import Protocol, Scene
from ..budget import MEMBER_BYTES, check_memory
from ..errors import InvalidInput
from ..model import Model

# The `granstab aqs` option names that differ from the field they set.
ALIASES = {"stiffness": "tangential_stiffness", "births": "stop_after_births"}
# Scene fields that are not parameters of a sample: the model is built from
# its own fields, the seed comes from `seeds`, the threads from the worker.
_SCENE_NOT_KEYS = ("model", "seed", "threads")


def _fields(cls, skip=()) -> dict:
    """Name -> type of the init fields of a dataclass (None | T taken as T)."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if f.init and f.name not in skip:
            t = hints[f.name]
            args = [a for a in typing.get_args(t) if a is not type(None)]
            out[f.name] = args[0] if args else t
    return out


MODEL_KEYS = _fields(Model)
SCENE_KEYS = {**_fields(Scene, skip=_SCENE_NOT_KEYS), **MODEL_KEYS}
PROTOCOL_KEYS = _fields(Protocol)
TABLES = {"scene": SCENE_KEYS, "protocol": PROTOCOL_KEYS}


_KIND_TEXT = {bool: "true or false", int: "an integer", float: "a number", str: "a string", tuple: "a list of numbers"}


def _typed(table: str, key: str, kind, value):
    """One value of `table.key`, checked against the field's type."""
    where = f"[{table}] {key}"
    if kind is bool:
        ok = isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif kind is str:
        ok = isinstance(value, str)
    elif kind is tuple:
        ok = isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        value = tuple(float(v) for v in value) if ok else value
    else:  # a field type this reader does not know: refuse rather than guess
        ok = False
    if not ok:
        want = _KIND_TEXT.get(kind, kind.__name__)
        raise InvalidInput(f"{where}: expected {want}, got {value!r} ({type(value).__name__})")
    return value


def _choices(table: str, key: str, kind, value) -> list:
    """The values a key takes in the sweep: a list is a sweep, except for a
    list-valued field, whose sweep is a list of lists."""
    is_sweep = isinstance(value, list) and (kind is not tuple or any(isinstance(v, list) for v in value))
    values = value if is_sweep else [value]
    if not values:
        raise InvalidInput(f"[{table}] {key}: empty list (give at least one value)")
    return [_typed(table, key, kind, v) for v in values]


def _table(raw: dict, table: str) -> dict:
    """key -> list of values, keys under their field names."""
    given = raw.get(table, {})
    if not isinstance(given, dict):
        raise InvalidInput(f"[{table}]: expected a table, got {given!r}")
    keys = TABLES[table]
    out = {}
    for name, value in given.items():
        if table == "scene" and name == "seed":
            continue  # read by _seeds
        key = ALIASES.get(name, name)
        if key not in keys:
            allowed = ", ".join(sorted(set(keys) | {a for a, k in ALIASES.items() if k in keys}))
            raise InvalidInput(f"[{table}] {name}: unknown key (allowed: {allowed})")
        if key in out:
            raise InvalidInput(f"[{table}] {name}: given twice (as {key} and an alias)")
        out[key] = _choices(table, name, keys[key], value)
    return out


def _seeds(raw: dict) -> list:
    given = [
        (w, v)
        for w, v in (("seeds", raw.get("seeds")), ("[scene] seed", raw.get("scene", {}).get("seed")))
        if v is not None
    ]
    if len(given) > 1:
        raise InvalidInput("seeds: give either `seeds` or `[scene] seed`, not both")
    if not given:
        return [Scene.seed]  # the field's default
    where, value = given[0]
    if isinstance(value, dict):
        unknown = set(value) - {"count", "start"}
        if unknown or "count" not in value:
            raise InvalidInput(f"{where}: expected {{count = K}} or {{count = K, start = S}}, got {value!r}")
        k = count(f"{where}.count", value["count"], minimum=1)
        check_memory(f"{where}.count = {k}", k * MEMBER_BYTES)  # before the members are made
        s = count(f"{where}.start", value.get("start", 0))
        return list(range(s, s + k))
    values = _choices("scene", "seed", int, value)
    if len(set(values)) != len(values):
        raise InvalidInput(f"{where}: repeated seeds in {values}")
    return values


@dataclass(frozen=True)
class Member:
    """One run of the sweep: its scene (with its seed) and protocol."""

    scene: Scene
    protocol: Protocol

    @property
    def group(self) -> str:
        """Hash of every parameter but the seed: the runs of one group are
        samples of the same experiment."""
        return group_hash(self.scene.attrs(), self.protocol.attrs())

    @property
    def name(self) -> str:
        return f"{self.group}_seed{self.scene.seed}"


def group_hash(scene_attrs: dict, protocol_attrs: dict) -> str:
    """12 hex digits of a hash of scene and protocol attributes (the run
    file's own), without the seed."""

    def plain(v):
        if isinstance(v, np.ndarray):
            return v.tolist()
        return v.item() if isinstance(v, np.generic) else v

    s = {k: plain(v) for k, v in scene_attrs.items() if k != "seed"}
    p = {k: plain(v) for k, v in protocol_attrs.items()}
    text = json.dumps({"scene": s, "protocol": p}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _member(scene_values: dict, protocol_values: dict, seed: int) -> Member:
    """Build and validate one member; a refusal is re-raised naming its key."""
    model_kw = {k: v for k, v in scene_values.items() if k in MODEL_KEYS}
    scene_kw = {k: v for k, v in scene_values.items() if k not in MODEL_KEYS}
    try:
        scene = Scene(seed=seed, model=Model(**model_kw), **scene_kw)
    except (ValueError, TypeError) as exc:  # InvalidInput included
        raise InvalidInput(f"[scene] {exc}") from None
    try:
        protocol = Protocol(**protocol_values)
    except (ValueError, TypeError) as exc:
        raise InvalidInput(f"[protocol] {exc}") from None
    return Member(scene, protocol)


@dataclass(frozen=True)
class Sweep:
    """The parameters of a sweep: per table, key -> the values it takes."""

    scene: dict
    protocol: dict
    seeds: tuple

    @classmethod
    def from_toml(cls, path) -> Sweep:
        try:
            with open(path, "rb") as f:
                raw = tomllib.load(f)
        except tomllib.TOMLDecodeError as exc:
            raise InvalidInput(f"{path}: not a valid TOML file ({exc})") from None
        return cls.from_dict(raw)

    @classmethod
    def from_dict(cls, raw: dict) -> Sweep:
        unknown = set(raw) - {"scene", "protocol", "seeds"}
        if unknown:
            raise InvalidInput(f"{sorted(unknown)[0]}: unknown key (allowed: [scene], [protocol], seeds)")
        sweep = cls(_table(raw, "scene"), _table(raw, "protocol"), tuple(_seeds(raw)))
        members = sweep.members()  # validates every combination now
        names = [m.name for m in members]
        if len(set(names)) != len(names):
            raise InvalidInput("sweep: two members have the same parameters (a value is listed twice)")
        return sweep

    def members(self) -> list[Member]:
        """Every combination, in a fixed order: the product of the scene's
        lists, then the protocol's, then the seeds (fastest)."""
        skeys, pkeys = list(self.scene), list(self.protocol)
        out = []
        for svals in itertools.product(*(self.scene[k] for k in skeys)):
            for pvals in itertools.product(*(self.protocol[k] for k in pkeys)):
                for seed in self.seeds:
                    out.append(_member(dict(zip(skeys, svals)), dict(zip(pkeys, pvals)), seed))
        return out
