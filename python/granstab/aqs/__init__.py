"""Athermal quasi-static shear with eigen-tracking of complex pairs (paper §V).

Each step: affine shear by dgamma, relaxation to max|f| < tol, records
(strain, stresses, z, sliding contacts, residual, timings), a census of the
complex pairs of D (granstab.census), their tracking by eigenvector
overlap, and, when the set of pairs changes within the step, bracketing of
each event (granstab.bracketing): a root-find on the pair's signed squared
gap over probes that are each one AQS sub-step from the saved state before
the step, until gamma_c is known to `bracket_precision`, plus probes at
fixed distances on both sides for the square-root law. Bracketing is a
side computation: the main run stays on its uniform grid of strains.

Modules along the data flow: protocol (Scene, Protocol: what is computed),
census (the complex pairs of one state, StepCensus), rows (the run file's
columns of a step and of an event), run (the loop and its resume, AQSRun).
"""

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .census import StepCensus, step_census, take_census
    from .protocol import SPECTRUM_METHODS, Protocol, Scene
    from .run import AQSRun

_LAZY = {
    "StepCensus": "granstab.aqs.census",
    "step_census": "granstab.aqs.census",
    "take_census": "granstab.aqs.census",
    "SPECTRUM_METHODS": "granstab.aqs.protocol",
    "Protocol": "granstab.aqs.protocol",
    "Scene": "granstab.aqs.protocol",
    "AQSRun": "granstab.aqs.run",
}
"""Names loaded on first use: the protocol (what the command line's options
need) without the loop's spectra and bracketing."""


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'granstab.aqs' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


__all__ = ["SPECTRUM_METHODS", "AQSRun", "Protocol", "Scene", "StepCensus", "step_census", "take_census"]
