"""Warm starts of lowest_by_slicing: the shifts of a previous state's
slicing (e.g. the last AQS step's), placed again from its radii."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InvalidInput
from .slices import ALPHA

#: overlap of neighbouring trusted intervals, in units of the radius, of a plan made from a previous slicing.
PLAN_OVERLAP = 0.1

#: one planned slice: (sigma, radius, eigenvalues to ask or None for the default)
Planned = tuple[float, float, int | None]


def _replan(plan: list[Planned], alpha: float = ALPHA) -> list[Planned]:
    """Shifts for a new state from a previous slicing's (sigma, radius, nev):
    the radius as a function of sigma (interpolated) places each shift so that
    its trusted interval (alpha of its radius) overlaps the last one by
    PLAN_OVERLAP radii, without the previous run's fill-in shifts. A plan
    without radii is kept as is."""
    sig = np.array([p[0] for p in plan])
    rad = np.array([p[1] for p in plan])
    if np.any(rad <= 0) or sig.size < 2:
        return plan
    nev = [p[2] for p in plan]
    out = [plan[0]]
    top = sig[0] + alpha * rad[0]
    while top < sig[-1] + alpha * rad[-1]:
        x = top + (alpha - PLAN_OVERLAP) * float(np.interp(top, sig, rad))
        for _ in range(3):  # x - (alpha - PLAN_OVERLAP) r(x) = top
            x = top + (alpha - PLAN_OVERLAP) * float(np.interp(x, sig, rad))
        r = float(np.interp(x, sig, rad))
        out.append((x, r, nev[int(np.argmin(np.abs(sig - x)))]))
        top = x + alpha * r
    return out


def _plan_of(plan: dict[str, Any] | Sequence[float] | None) -> list[Planned]:
    """(sigma, radius, nev) of each slice of a previous slicing, ascending:
    from its info dict (shifts, radii, per_shift) or a sequence of shifts
    (radius unknown: 0; nev: the default)."""
    if plan is None:
        return []
    try:
        if isinstance(plan, dict):
            shifts, radii = np.asarray(plan["shifts"], float), np.asarray(plan["radii"], float)
            nev = np.asarray(plan.get("per_shift", np.zeros(shifts.size)), int)
        else:
            shifts = np.asarray(plan, float).ravel()
            radii, nev = np.zeros_like(shifts), np.zeros(shifts.size, int)
        ok = shifts.size > 0 and np.all(np.isfinite(shifts)) and shifts.shape == radii.shape == nev.shape
    except (TypeError, ValueError, KeyError):
        ok = False
    if not ok:
        raise InvalidInput(f"plan: expected a slicing's info (shifts, radii) or finite shifts, got {plan!r}")
    o = np.argsort(shifts)
    return [(float(a), float(r), int(m) or None) for a, r, m in zip(shifts[o], radii[o], nev[o])]
