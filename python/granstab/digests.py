"""Digests of a run file's contents, so that a flipped bit or a changed value
anywhere is found on reading instead of being resumed or reported.

Every dataset carries the SHA-256 of its dtype, shape and bytes as its
`digest` attribute; every group carries the digest of its attributes and of
the names of its members (so a removed or renamed dataset is found too).
storage writes them (sign) and checks them on every read (verify); files
of a schema before schema.DIGESTED_SINCE have none and are read unchecked.
"""

from __future__ import annotations

import hashlib

import h5py
import numpy as np

from .errors import InvalidInput
from .schema import STATE_DIGEST, decode_value


def _hash_value(h, value) -> None:
    a = np.asarray(value.encode() if isinstance(value, str) else value)
    h.update(str(a.dtype).encode())
    h.update(repr(a.shape).encode())
    if a.dtype.kind == "O":  # variable-length strings
        h.update(repr(a.tolist()).encode())
    else:
        h.update(np.ascontiguousarray(a).tobytes())


def _attrs_hash(h, obj) -> None:
    for name in sorted(obj.attrs.keys()):
        if name != STATE_DIGEST:
            h.update(name.encode())
            _hash_value(h, obj.attrs[name])


def dataset_digest(d: h5py.Dataset) -> str:
    h = hashlib.sha256()
    _hash_value(h, d[()])
    _attrs_hash(h, d)
    return h.hexdigest()


def group_digest(g: h5py.Group) -> str:
    h = hashlib.sha256()
    _attrs_hash(h, g)
    for name in sorted(g.keys()):
        h.update(name.encode())
        h.update(b"/" if isinstance(g[name], h5py.Group) else b".")
    return h.hexdigest()


def sign(obj, changed=None) -> None:
    """Set the digest of a dataset, or of a group and of what is below it:
    every group, and every dataset without a digest or under one of the
    paths in `changed` (None: all; a commit names the tables it appended
    to, so that the unchanged states are not read again)."""
    if isinstance(obj, h5py.Dataset):
        stale = changed is None or STATE_DIGEST not in obj.attrs
        if stale or any(obj.name.startswith(f"/{path.strip('/')}/") for path in changed):
            obj.attrs[STATE_DIGEST] = dataset_digest(obj)
        return
    for member in obj.values():
        sign(member, changed)
    obj.attrs[STATE_DIGEST] = group_digest(obj)


def verify(f, where: str) -> int:
    """Check every digest of an open file, or of a group and what is below
    it; a missing or wrong one is an InvalidInput naming the file and the
    dataset or group. Returns the number of objects checked."""
    checked = 0
    objects = [(f.name.lstrip("/") or "/", f)]
    f.visititems(lambda name, obj: objects.append((obj.name.lstrip("/"), obj)))
    for name, obj in objects:
        what = "dataset" if isinstance(obj, h5py.Dataset) else "group"
        stored = obj.attrs.get(STATE_DIGEST)
        if stored is None:
            raise InvalidInput(f"{where}: {what} {name} has no digest (the file was altered or not written whole)")
        try:
            actual = dataset_digest(obj) if isinstance(obj, h5py.Dataset) else group_digest(obj)
        except OSError as exc:
            raise InvalidInput(f"{where}: {what} {name} is unreadable ({exc})") from None
        stored = str(decode_value(stored))
        if stored != actual:
            part = "its values" if what == "dataset" else "its attributes or members"
            raise InvalidInput(f"{where}: {what} {name} is corrupt ({part} do not match its digest)")
        checked += 1
    return checked
