"""Sentences of the report that state a fact about the run: a Claim is a
comparison between numbers the run measured (each named by its key in the
figure's summary numbers), and the sentence written is the one the numbers
make true. The report renders claims as text; summary.json keeps them with
the values they cite, so a test can check every claim against its data."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

RELATIONS = {
    "<": lambda a, b, tol: a < b,
    "<=": lambda a, b, tol: a <= b,
    ">": lambda a, b, tol: a > b,
    ">=": lambda a, b, tol: a >= b,
    "within": lambda a, b, tol: abs(a - b) <= tol * max(abs(b), 1e-300),
    "outside": lambda a, b, tol: not abs(a - b) <= tol * max(abs(b), 1e-300),
    "near": lambda a, b, tol: abs(a - b) <= tol,
    "far": lambda a, b, tol: not abs(a - b) <= tol,
}
NEGATION = {
    "<": ">=",
    "<=": ">",
    ">": "<=",
    ">=": "<",
    "within": "outside",
    "outside": "within",
    "near": "far",
    "far": "near",
}
UNMEASURED = "unmeasured"  # the claim that one side was not measured (NaN): "still alive", "none within the run"


@dataclass(frozen=True)
class Claim:
    """`text` asserts `left relation right` (relative tolerance `tol` for
    "within"/"outside", absolute for "near"/"far"; "unmeasured": a side is
    NaN); cites: the values of the names it compares and
    quotes (keys of the figure's numbers, or of `cites` alone)."""

    text: str
    left: str
    relation: str
    right: str
    cites: dict
    tol: float = 0.0

    def holds(self) -> bool:
        a, b = float(self.cites[self.left]), float(self.cites[self.right])
        if self.relation == UNMEASURED:
            return math.isnan(a) or math.isnan(b)
        if math.isnan(a) or math.isnan(b):
            return False
        return bool(RELATIONS[self.relation](a, b, self.tol))

    def as_dict(self) -> dict:
        return asdict(self)

    def __str__(self) -> str:
        return self.text


def compare(
    left: str,
    relation: str,
    right: str,
    when_true: str,
    when_false: str,
    tol: float = 0.0,
    when_missing: str | None = None,
    **cites,
) -> Claim:
    """The claim `left relation right` over the named values `cites`:
    `when_true` if it holds, else `when_false` (which then asserts the
    negation), and `when_missing` (asserting that a side is NaN) if either
    side was not measured. The texts are format strings over the cites."""
    if relation not in RELATIONS:
        raise ValueError(f"relation: one of {tuple(RELATIONS)}, got {relation!r}")
    values = {k: float(v) for k, v in cites.items()}
    if math.isnan(values[left]) or math.isnan(values[right]):
        text = f"({left} or {right} not measured)" if when_missing is None else when_missing.format(**values)
        return Claim(text, left, UNMEASURED, right, values, tol)
    true = Claim(when_true.format(**values), left, relation, right, values, tol)
    return true if true.holds() else Claim(when_false.format(**values), left, NEGATION[relation], right, values, tol)


def claims_of(lines) -> list[Claim]:
    """The claims among a figure's report lines."""
    return [x for x in lines if isinstance(x, Claim)]
