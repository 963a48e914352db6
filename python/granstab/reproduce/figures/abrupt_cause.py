"""Fig. 12's numbers and sentences on why the abrupt law's states have
complex pairs (the CapCause rows of laws.h5, stages.abrupt): which of the
two non-symmetric terms of K, taken away, removes them."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..claims import compare
from ..presets import ELASTIC_SIDE

#: the sliding contacts' antisymmetric part of K equals 2 mu kn per contact to this relative accuracy
CLOSED_FORM_TOL = 1e-6

#: (prefix of the numbers, the counts of the run's pairs, the group holding its cause, what the states are)
RUNS = (
    ("abrupt", "harmonic_abrupt", "counts", "its own AQS"),
    ("same", "harmonic_smooth", "on_same", "the smooth law's states"),
)


def _run_numbers(prefix: str, counts: np.ndarray, cause: dict) -> dict:
    on = np.asarray(counts) > 0
    sliding = np.asarray(cause["sliding"])
    pred, asym = np.asarray(cause["asym_predicted"]), np.asarray(cause["asym_sliding"])
    closed = on & np.isfinite(pred) & (pred > 0)
    nums = {
        "unflagged": int(np.count_nonzero(on & (sliding == 0))),
        "sliding_no_pairs": int(np.count_nonzero(~on & (sliding > 0))),
        "sliding_min": int(sliding[on].min()) if on.any() else 0,
        "sliding_max": int(sliding[on].max()) if on.any() else 0,
        "elastic_steps": int(np.count_nonzero(on & (np.asarray(cause["pairs_elastic"]) > 0))),
        "paper_steps": int(np.count_nonzero(on & (np.asarray(cause["pairs_paper"]) > 0))),
        "neither_steps": int(np.count_nonzero(on & (np.asarray(cause["pairs_neither"]) > 0))),
        "asym_sliding": float(asym[on].max()) if on.any() else float("nan"),
        "asym_turning": float(np.asarray(cause["asym_turning"])[on].max()) if on.any() else float("nan"),
        "asym_error": float(np.max(np.abs(asym[closed] / pred[closed] - 1.0))) if closed.any() else float("nan"),
    }
    return {f"{prefix}_{k}": v for k, v in nums.items()}


def cause_numbers(laws: dict) -> dict:
    """The summary's numbers of the cause, for each abrupt-law run (RUNS) whose file has them."""
    nums: dict = {}
    for prefix, group, counts, _ in RUNS:
        if "cause" in laws.get(group, {}):
            nums.update(_run_numbers(prefix, laws[group][counts], laws[group]["cause"]))
    return nums


def _run_lines(nums: dict, prefix: str, states: str) -> list:
    """The sentences on one run; "P_" in a template or a name stands for the run's prefix."""
    if not nums.get(f"{prefix}_steps"):
        return []
    cites = {k: v for k, v in nums.items() if k.startswith(prefix + "_")}
    cites.update(zero=0, closed_form_tol=CLOSED_FORM_TOL)

    def claim(left, relation, right, when_true, when_false, when_missing=None):
        def named(text):
            return text.replace("P_", prefix + "_")

        missing = None if when_missing is None else named(when_missing)
        return compare(named(left), relation, named(right), named(when_true), named(when_false), 0.0, missing, **cites)

    head = f"Cause of the abrupt law's pairs on {states}, measured at the {{P_steps:.0f}} strains with pairs: "
    side = f"With those contacts moved to the elastic side of the cap (s = 1 - {ELASTIC_SIDE:.0e}), "
    untouched = "Without the turning of the tangent (the paper's linearization) pairs remain at "
    return [
        claim(
            "P_unflagged",
            "<=",
            "zero",
            head + "each has a contact flagged sliding (at the Coulomb cap, s = 1, where the abrupt law's force has "
            "no derivative; {P_sliding_min:.0f} to {P_sliding_max:.0f} such contacts).",
            head + "{P_unflagged:.0f} of them have no contact flagged sliding.",
        ),
        claim(
            "P_elastic_steps",
            "<=",
            "zero",
            side + "no pair is left at any of them.",
            side + "pairs are left at {P_elastic_steps:.0f} of them.",
        ),
        claim(
            "P_paper_steps",
            ">=",
            "P_steps",
            untouched + "all {P_steps:.0f}: the turning is not their cause.",
            untouched + "{P_paper_steps:.0f} of the {P_steps:.0f}.",
        ),
        claim(
            "P_asym_sliding",
            ">",
            "P_asym_turning",
            "The sliding contacts' antisymmetric part of K, max ||(K - Kᵀ)/2||_F = {P_asym_sliding:.4g}, exceeds "
            "the turning's ({P_asym_turning:.3g}).",
            "The sliding contacts' antisymmetric part of K, max ||(K - Kᵀ)/2||_F = {P_asym_sliding:.4g}, does not "
            "exceed the turning's ({P_asym_turning:.3g}).",
        ),
        claim(
            "P_asym_error",
            "<=",
            "closed_form_tol",
            "It is 2 μ k_n per sliding contact (ft_δ = -sign(τ) μ k_n with ft_τ = 0 on the saturated side), to "
            "{P_asym_error:.1e}.",
            "It differs from 2 μ k_n per sliding contact by {P_asym_error:.1e} (relative).",
            when_missing="(No closed form for it here: sliding contacts share a disk.)",
        ),
        f"Strains with a contact flagged sliding but no pair: {nums[prefix + '_sliding_no_pairs']}.",
    ]


def cause_lines(nums: dict) -> list:
    """The report's sentences on the cause, for each run with pairs."""
    return [line for prefix, _, _, states in RUNS for line in _run_lines(nums, prefix, states)]


def cause_differences(nums: dict) -> list:
    """What does not match the paper: the abrupt law's pairs and their measured cause."""
    total = {
        f"total_{k}": sum(int(nums.get(f"{p}_{k}", 0)) for p, *_ in RUNS)
        for k in ("steps", "unflagged", "elastic_steps", "paper_steps")
    }
    if not total["total_steps"]:
        return []
    c: dict[str, Any] = {**total, "zero": 0, **{f"{p}_steps": int(nums.get(f"{p}_steps", 0)) for p, *_ in RUNS}}
    head = (
        "Fig. 12: the abrupt law has complex pairs at {abrupt_steps:.0f} strains of its own AQS and "
        "{same_steps:.0f} of the smooth law's states, where the paper has none. "
    )
    return [
        compare(
            "total_elastic_steps",
            "<=",
            "zero",
            head + "Measured cause: contacts at the Coulomb cap, where the paper notes that the abrupt law has no "
            "derivative and granstab's K takes the saturated side's (an antisymmetric part of 2 μ k_n per contact). "
            "With those contacts on the elastic side no pair is left, while without the turning of the tangent "
            "pairs remain at {total_paper_steps:.0f} of the {total_steps:.0f} strains.",
            head + "With the contacts at the cap moved to the elastic side, pairs are still left at "
            "{total_elastic_steps:.0f} of the {total_steps:.0f} strains: contacts at the cap are not the whole cause.",
            **c,
        ),
        compare(
            "total_unflagged",
            "<=",
            "zero",
            "The paper's statement holds at every strain with no contact at the cap.",
            "At {total_unflagged:.0f} strains with no contact at the cap there are pairs all the same.",
            **c,
        ),
    ]
