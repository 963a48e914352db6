"""What a trade-off measurement produces: for each knob its settings, the
cost of each and the errors it buys against the knob's reference setting,
and the JSON form the report, the plots and the README's table are made from."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

SCHEMA = 2


@dataclass
class Setting:
    """One setting of a knob. cost: CPU seconds (or `Knob.cost_unit`);
    errors: name -> error against the knob's reference setting (the
    reference's own are 0 by construction); values: what was measured there
    (gamma_c, pair counts, iterations ...), reported beside the errors."""

    label: str
    cost: float
    errors: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)


@dataclass
class Knob:
    """A knob a user can turn. reference: the label of the setting the errors
    are measured against (the tightest, or for a choice of method the one
    named in `why`); primary: the error the summary table shows."""

    key: str
    title: str
    reference: str
    why: str
    primary: str
    settings: list
    cost_unit: str = "CPU s"
    note: str = ""

    def setting(self, label: str) -> Setting:
        for s in self.settings:
            if s.label == label:
                return s
        raise KeyError(f"{self.key}: no setting {label!r} (have {[s.label for s in self.settings]})")

    def cost_ratio(self, s: Setting) -> float:
        """The setting's cost over the reference's (nan when the reference cost nothing measurable)."""
        ref = self.setting(self.reference).cost
        return s.cost / ref if ref > 0 else math.nan


@dataclass
class Report:
    """Every knob measured on one scene in one run, plus the path-dependence
    measurements (`paths`: "strain_step" and "relaxation", each a dict of
    numbers from granstab.tradeoffs.aqs_knobs.path_dependence)."""

    scene: dict
    knobs: list
    paths: dict
    plan: str
    seconds: float = 0.0
    schema: int = SCHEMA

    def knob(self, key: str) -> Knob:
        for k in self.knobs:
            if k.key == key:
                return k
        raise KeyError(f"no knob {key!r} (have {[k.key for k in self.knobs]})")

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True, default=_plain)

    @classmethod
    def from_json(cls, text: str) -> Report:
        d = json.loads(text)
        if d.get("schema") != SCHEMA:
            raise ValueError(f"schema: expected {SCHEMA}, got {d.get('schema')!r}")
        knobs = [Knob(**{**k, "settings": [Setting(**s) for s in k["settings"]]}) for k in d.pop("knobs")]
        return cls(knobs=knobs, **d)


def _plain(x):
    """numpy scalars and arrays as JSON numbers and lists."""
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"not JSON serializable: {type(x).__name__}")
