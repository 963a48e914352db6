"""The scene's physics: which force laws, which constants (docs/physics.md §1, §3)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from . import _core
from ._arrays import choice, flag, real_number
from .errors import InvalidInput
from .schema import decode_value

# The laws' names are the core's (rust/core/src/laws/*.rs), per slot.
_LAWS = _core.law_names()
NORMAL_LAWS = tuple(_LAWS["normal"])
TANGENTIAL_LAWS = tuple(_LAWS["tangential"])
TANGENTIAL_STIFFNESS = tuple(_LAWS["tangential_stiffness"])
MODEL_ATTRS = ("normal", "tangential", "mu", "kn", "kt", "I0", "tangential_stiffness", "truncate_history")


@dataclass(frozen=True)
class Model:
    """Contact model of a scene, validated on construction.

    normal: "hertz" (|F_n| = kn delta^3/2, default) or "harmonic" (kn delta).
    tangential: "smooth" (the paper's law, default), "abrupt" (Cundall-Strack
        spring capped at mu |F_n|) or "none". "none", or mu = 0 with any law,
        is the frictionless scene: no history is stored, no torque computed.
    tangential_stiffness: "mindlin" (h = kt delta^1/2, default) or "constant" (h = kt).
    kt: None means 2 kn / 7.  I0: I_i = I0 m_i sigma_i^2.
    truncate_history: while sliding keep |tau| = t* (docs/physics.md §3 default).
    """

    normal: str = "hertz"
    tangential: str = "smooth"
    mu: float = 0.5
    kn: float = 1.0
    kt: float | None = None
    I0: float = 0.5
    tangential_stiffness: str = "mindlin"
    truncate_history: bool = True
    _kt: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        choice("normal", self.normal, NORMAL_LAWS)
        choice("tangential", self.tangential, TANGENTIAL_LAWS)
        choice("tangential_stiffness", self.tangential_stiffness, TANGENTIAL_STIFFNESS)
        real_number("mu", self.mu, minimum=0.0)
        kn = real_number("kn", self.kn, positive=True)
        kt = 2.0 * kn / 7.0 if self.kt is None else real_number("kt", self.kt, positive=True)
        real_number("I0", self.I0, positive=True)
        flag("truncate_history", self.truncate_history)
        object.__setattr__(self, "_kt", kt)

    def to_attrs(self) -> dict:
        """The model as flat HDF5 attributes (kt as used, so a file says which
        constant its run had); Model.from_attrs reads them back."""
        return {
            "normal": self.normal,
            "tangential": self.tangential,
            "mu": self.mu,
            "kn": self.kn,
            "kt": self._kt,
            "I0": self.I0,
            "tangential_stiffness": self.tangential_stiffness,
            "truncate_history": self.truncate_history,
        }

    @classmethod
    def from_attrs(cls, attrs) -> Model:
        """The Model written by to_attrs (extra keys, e.g. a scene's, are ignored)."""
        missing = [k for k in MODEL_ATTRS if k not in attrs]
        if missing:
            raise InvalidInput(f"model attributes: missing {missing}")
        a: dict[str, Any] = {k: decode_value(attrs[k]) for k in MODEL_ATTRS}
        return cls(
            normal=a["normal"],
            tangential=a["tangential"],
            mu=float(a["mu"]),
            kn=float(a["kn"]),
            kt=float(a["kt"]),
            I0=float(a["I0"]),
            tangential_stiffness=a["tangential_stiffness"],
            truncate_history=bool(a["truncate_history"]),
        )

    @property
    def tangential_stiffness_constant(self) -> float:
        """k_t actually used (2 kn / 7 unless given)."""
        return self._kt

    @property
    def frictional(self) -> bool:
        """Friction on: a tangential law other than "none" and mu > 0 (the core's rule)."""
        return _core.frictional(self.tangential, self.mu)

    def frictionless(self) -> Model:
        """The same scene with friction switched off (for preparation, docs/physics.md §6)."""
        return Model(
            self.normal, "none", 0.0, self.kn, self.kt, self.I0, self.tangential_stiffness, self.truncate_history
        )

    @classmethod
    def scene(cls, name: str, mu: float = 10.0) -> Model:
        """Ready-made contact models (paper §IV, §VIII):
        "paper": Hertz + Mindlin + the smooth law (complex pairs);
        "harmonic": harmonic normal + constant k_t + the smooth law (complex
            pairs still appear, §VIII);
        "harmonic-abrupt": the same with the abrupt Coulomb cap (no complex
            pairs while every contact is below the cap, §VIII; a contact at
            the cap, where K is the saturated side's derivative, can give
            pairs: docs/physics.md §4). Hertz + Mindlin with the abrupt cap
            is not pair-free."""
        laws: dict[str, dict[str, Any]] = {
            "paper": dict(normal="hertz", tangential="smooth", tangential_stiffness="mindlin"),
            "harmonic": dict(normal="harmonic", tangential="smooth", tangential_stiffness="constant"),
            "harmonic-abrupt": dict(normal="harmonic", tangential="abrupt", tangential_stiffness="constant"),
        }
        choice("scene", name, sorted(laws))
        return cls(mu=mu, **laws[name])
