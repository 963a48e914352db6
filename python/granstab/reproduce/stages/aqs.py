"""The AQS stage: one run file per scene (granstab.aqs.AQSRun), with dense
spectra and bracketed events."""

from __future__ import annotations

import os

import numpy as np

from ...aqs import AQSRun, Protocol, Scene
from ...bracketing import EVENT_BIRTH, EVENT_DEATH
from ...progress import Stages
from ...storage import RunFile
from ..presets import AQS_RELAX, TOL, SceneSpec


def stage_aqs(spec: SceneSpec, path: str, prog: Stages) -> None:
    """AQS of `spec` into the run file `path` (resumed from its last checkpoint if there is one)."""
    scene = Scene(n=spec.n, phi=spec.phi, seed=spec.seed, model=spec.model())
    proto = Protocol(
        dgamma=spec.dgamma,
        gamma_max=spec.gamma_max,
        relax=AQS_RELAX,
        tol=TOL,
        spectrum="dense",
        bracket=True,
        checkpoint_seconds=120.0,
    )
    d = AQSRun(path, scene, proto, progress=prog).run()
    ev = d["events"]
    nb = int(np.sum(ev["kind"] == EVENT_BIRTH)) if ev else 0
    nd = int(np.sum(ev["kind"] == EVENT_DEATH)) if ev else 0
    prog.say(
        f"  {os.path.basename(path)}: {spec.label()}, {spec.steps} steps, {nb} births, {nd} deaths, "
        f"largest omega_i {np.max(d['records']['max_omega_i']):.3e}"
    )


def aqs_finished(path: str) -> bool:
    """Whether the run file at `path` holds a finished run."""
    try:
        ck = RunFile(path).read()["checkpoint"]
    except (OSError, ValueError, KeyError):
        return False
    return bool(ck and ck.get("finished"))
