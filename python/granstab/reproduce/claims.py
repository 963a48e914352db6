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
}
NEGATION = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "within": "outside", "outside": "within"}


@dataclass(frozen=True)
class Claim:
    """`text` asserts `left relation right` (relative tolerance `tol` for
    "within"/"outside"); cites: the values of the names it compares and
    quotes (keys of the figure's numbers, or of `cites` alone)."""

    text: str
    left: str
    relation: str
    right: str
    cites: dict
    tol: float = 0.0

    def holds(self) -> bool:
        a, b = float(self.cites[self.left]), float(self.cites[self.right])
        if math.isnan(a) or math.isnan(b):
            return False
        return bool(RELATIONS[self.relation](a, b, self.tol))

    def as_dict(self) -> dict:
        return asdict(self)

    def __str__(self) -> str:
        return self.text


def compare(left: str, relation: str, right: str, when_true: str, when_false: str, tol: float = 0.0, **cites) -> Claim:
    """The claim `left relation right` over the named values `cites`:
    `when_true` if it holds, else `when_false` (which then asserts the
    negation). Both texts are format strings over the cites."""
    if relation not in RELATIONS:
        raise ValueError(f"relation: one of {tuple(RELATIONS)}, got {relation!r}")
    values = {k: float(v) for k, v in cites.items()}
    true = Claim(when_true.format(**values), left, relation, right, values, tol)
    if true.holds():
        return true
    false = Claim(when_false.format(**values), left, NEGATION[relation], right, values, tol)
    if not false.holds():  # a NaN on either side: say that it was not measured
        return Claim(f"({left} or {right} not measured)", left, "within", left, {left: 0.0}, 0.0)
    return false


def claims_of(lines) -> list[Claim]:
    """The claims among a figure's report lines."""
    return [x for x in lines if isinstance(x, Claim)]
