"""The scene's physics: which force laws, which constants (docs/physics.md §1, §3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

NORMAL_LAWS = ("hertz", "harmonic")
TANGENTIAL_LAWS = ("smooth", "abrupt", "none")
TANGENTIAL_STIFFNESS = ("mindlin", "constant")


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name}: expected a number, got {type(value).__name__}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be positive and finite, got {value}")
    return value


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
        for name, value, allowed in (
            ("normal", self.normal, NORMAL_LAWS),
            ("tangential", self.tangential, TANGENTIAL_LAWS),
            ("tangential_stiffness", self.tangential_stiffness, TANGENTIAL_STIFFNESS),
        ):
            if not isinstance(value, str):
                raise TypeError(f"{name}: expected one of {allowed}, got {value!r}")
            if value not in allowed:
                raise ValueError(f"{name}: unknown law {value!r}; expected one of {allowed}")
        if isinstance(self.mu, bool) or not isinstance(self.mu, (int, float)):
            raise TypeError(f"mu: expected a number, got {type(self.mu).__name__}")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise ValueError(f"mu: friction coefficient must be finite and >= 0, got {self.mu}")
        kn = _positive("kn", self.kn)
        kt = 2.0 * kn / 7.0 if self.kt is None else _positive("kt", self.kt)
        _positive("I0", self.I0)
        if not isinstance(self.truncate_history, bool):
            raise TypeError("truncate_history: expected True or False")
        object.__setattr__(self, "_kt", kt)

    @property
    def tangential_stiffness_constant(self) -> float:
        """k_t actually used (2 kn / 7 unless given)."""
        return self._kt

    @property
    def frictional(self) -> bool:
        return self.tangential != "none" and self.mu > 0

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
            pairs, §VIII). Hertz + Mindlin with the abrupt cap is not pair-free."""
        laws = {
            "paper": dict(normal="hertz", tangential="smooth", tangential_stiffness="mindlin"),
            "harmonic": dict(normal="harmonic", tangential="smooth", tangential_stiffness="constant"),
            "harmonic-abrupt": dict(normal="harmonic", tangential="abrupt", tangential_stiffness="constant"),
        }
        if name not in laws:
            raise ValueError(f"scene: unknown {name!r}; expected one of {sorted(laws)}")
        return cls(mu=mu, **laws[name])
