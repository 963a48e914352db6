"""PackingState: everything a Packing needs to be rebuilt bit for bit, as
one frozen value (Packing.state, Packing.from_state). Storage writes and
reads it (granstab.storage); nothing here knows about files or the core."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ._arrays import float_array, index_array, real_number, renamed_property
from .errors import InvalidInput

ARRAY_FIELDS = ("positions", "images", "angles", "velocities", "angular_velocities", "radii", "masses")
CONTACT_FIELDS = ("contact_i", "contact_j", "contact_tau")
SLIDING_FIELD = "contact_sliding"
SCALAR_FIELDS = ("box", "gamma")
"""The names of a state's parts as they are stored (granstab.storage);
SLIDING_FIELD is optional (states written before schema 3 lack it). The
box side is stored as "box" (every schema version), its field is box_side."""
_STORED = {"box": "box_side", "gamma": "gamma"}  # stored name -> field


def image_counts(images, n: int) -> np.ndarray:
    """(n, 2) int64 image counts (integral floats accepted), checked; the
    message names `images`."""
    img = np.asarray(images)
    if img.shape != (n, 2):
        raise InvalidInput(f"images: expected shape ({n}, 2), got {img.shape}")
    return np.column_stack([index_array("images x", img[:, 0]), index_array("images y", img[:, 1])])


def sliding_flags(flags, n: int) -> np.ndarray:
    """(n,) bool sliding flags of n contacts, checked; the message names contact_sliding."""
    f = np.asarray(flags)
    if f.shape != (n,):
        raise InvalidInput(f"{SLIDING_FIELD}: expected shape ({n},) (one flag per contact), got {f.shape}")
    if f.dtype != np.bool_ and not (f.dtype.kind in "iu" and np.isin(f, (0, 1)).all()):
        raise InvalidInput(f"{SLIDING_FIELD}: expected booleans, got dtype {f.dtype}")
    return f.astype(np.bool_)


def _frozen(a) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class PackingState:
    """Positions (N, 2) in the primary cell as the core stores them, their
    int64 image counts (N, 2) (the particles moved to positions + images .
    lattice, Box.unwrap; None: zeros), angles (N,), velocities (N, 2),
    angular velocities (N,), radii (N,), masses (N,), the tangential history
    of every contact as (i, j, tau) with i < j, the box side L and the
    strain gamma, and the sliding flag of every contact as the core held it
    (contact_sliding; None: the core derives it from |tau| / t*, which can
    differ for a contact within 4 ulps of its threshold). Arrays are
    read-only copies; two states are equal when every array and number is
    equal bit for bit."""

    positions: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    radii: np.ndarray
    masses: np.ndarray
    contacts: tuple
    box_side: float
    gamma: float
    images: np.ndarray | None = None
    contact_sliding: np.ndarray | None = None

    def __post_init__(self):
        n = float_array("positions", self.positions, (None, 2)).shape[0]
        shapes = {"positions": (n, 2), "velocities": (n, 2)}
        images = np.zeros((n, 2), dtype=np.int64) if self.images is None else image_counts(self.images, n)
        object.__setattr__(self, "images", _frozen(images))
        for name in ARRAY_FIELDS:
            if name != "images":
                arr = float_array(name, getattr(self, name), shapes.get(name, (n,)))
                object.__setattr__(self, name, _frozen(arr))
        try:
            i, j, tau = self.contacts
        except (TypeError, ValueError):
            raise InvalidInput(f"contacts: expected a tuple of arrays (i, j, tau), got {self.contacts!r:.80}") from None
        i, j, tau = (
            index_array("contacts i", i),
            index_array("contacts j", j),
            float_array("contacts tau", tau, (None,)),
        )
        if not i.shape == j.shape == tau.shape:
            raise InvalidInput(f"contacts: i, j and tau must have the same length, got {i.size}, {j.size}, {tau.size}")
        object.__setattr__(self, "contacts", (_frozen(i), _frozen(j), _frozen(tau)))
        if self.contact_sliding is not None:
            object.__setattr__(self, "contact_sliding", _frozen(sliding_flags(self.contact_sliding, i.size)))
        object.__setattr__(self, "box_side", real_number("box_side", self.box_side, positive=True))
        object.__setattr__(self, "gamma", real_number("gamma", self.gamma))

    @property
    def n(self) -> int:
        return int(self.positions.shape[0])

    box = renamed_property("PackingState", "box", "box_side")

    def __eq__(self, other) -> bool:
        if not isinstance(other, PackingState):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    def as_arrays(self) -> dict:
        """The state under its stored names (contacts as contact_i, contact_j, contact_tau)."""
        out = {name: getattr(self, name) for name in ARRAY_FIELDS}
        out.update(zip(CONTACT_FIELDS, self.contacts))
        if self.contact_sliding is not None:
            out[SLIDING_FIELD] = self.contact_sliding
        out.update({name: getattr(self, _STORED[name]) for name in SCALAR_FIELDS})
        return out

    @classmethod
    def from_arrays(cls, arrays, where: str = "state") -> PackingState:
        """The inverse of as_arrays; a missing part is an InvalidInput naming
        `where` (missing images: zeros, the positions as given)."""
        needed = [k for k in ARRAY_FIELDS + CONTACT_FIELDS + SCALAR_FIELDS if k != "images"]
        missing = [k for k in needed if k not in arrays]
        if missing:
            raise InvalidInput(f"{where}: not a packing state, missing {missing}")
        return cls(
            positions=arrays["positions"],
            images=arrays.get("images"),
            angles=arrays["angles"],
            velocities=arrays["velocities"],
            angular_velocities=arrays["angular_velocities"],
            radii=arrays["radii"],
            masses=arrays["masses"],
            contacts=tuple(arrays[k] for k in CONTACT_FIELDS),
            contact_sliding=arrays.get(SLIDING_FIELD),
            box_side=float(np.asarray(arrays["box"])),
            gamma=float(np.asarray(arrays["gamma"])),
        )


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return np.array_equal(a, b)
