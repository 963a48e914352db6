"""Progress of a sweep: runs done / running / queued / failed, AQS steps and
strain reached, events found and the time left, as a granstab.progress bar
on the terminal and in DIR/progress.json (rewritten whole at each update).

Steps are counted from the run files' checkpoints before the sweep starts,
from the steps the running tasks report as they go (Dask events,
granstab.ensemble.runs) and from the finished tasks' reports; the time left
is the bar's: the steps still to do at the mean time per step since the
sweep started."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

from ..progress import Progress
from ..storage import RunFile

PROGRESS = "progress.json"


def checkpoint_of(path) -> dict | None:
    """The last checkpoint of a run file (None: no file, or no checkpoint
    yet). Raises OSError or ValueError for a file that cannot be read."""
    if not os.path.exists(path):
        return None
    return RunFile(path).read()["checkpoint"]


def _steps(member) -> int:
    """AQS steps of a whole run (as AQSRun counts them)."""
    return member.protocol.steps


class SweepProgress:
    """states: name -> (member, state, checkpoint or {'error': ...}) as
    granstab.ensemble.runs.classify gives them; paths: name -> run file."""

    def __init__(self, out, states: dict, paths: dict, enabled: bool = True, clock=time.monotonic):
        self.path = Path(out) / PROGRESS
        self.runs = {}
        for name, (m, state, info) in states.items():
            ck = info if state in ("done", "todo") and info else {}
            self.runs[name] = {
                "state": "queued" if state == "todo" else state,
                "path": paths[name],
                "steps": _steps(m),
                "step": _steps(m) if state == "done" else int(ck.get("step", 0)),
                "gamma": float(ck.get("gamma", 0.0)),
                "events": int(ck.get("events", 0)),
                "error": info.get("error") if state in ("corrupt", "failed") else None,
            }
        total = sum(r["steps"] for r in self.runs.values())
        self.bar = Progress(total, "ensemble", unit="step", enabled=enabled, initial=self._done(), clock=clock)
        self._write()

    def _done(self) -> int:
        return sum(r["step"] for r in self.runs.values())

    def _advance(self, name: str, step: int, **fields):
        r = self.runs[name]
        gain = max(0, step - r["step"])
        r.update(step=max(step, r["step"]), **fields)
        self.bar.update(gain, postfix=self._postfix())

    def finished(self, name: str, report: dict):
        """A task's report (granstab.ensemble.runs.run_member)."""
        r = self.runs[name]
        self._advance(
            name,
            r["steps"],
            state="done",
            events=report["events"],
            gamma=report["gamma"],
            resumed_from=report["resumed_from"],
            seconds=report["seconds"],
        )
        self._write()

    def failed(self, name: str, error: str):
        self.runs[name].update(state="failed", error=error)
        self.bar.set_postfix_str(self._postfix())
        self._write()

    def poll(self, running: list[str], reported: dict):
        """Mark `running` as running, at the step and strain each last
        reported (reported: name -> {'step', 'gamma'})."""
        for name in running:
            r = self.runs[name]
            if r["state"] not in ("queued", "running"):
                continue
            r["state"] = "running"
            if name in reported:
                self._advance(name, int(reported[name]["step"]), gamma=float(reported[name]["gamma"]))
        self.bar.set_postfix_str(self._postfix(), refresh=False)
        self._write()

    def counts(self) -> dict:
        out = {s: 0 for s in ("done", "running", "queued", "failed", "corrupt")}
        for r in self.runs.values():
            out[r["state"]] += 1
        return out

    def _postfix(self) -> str:
        c = self.counts()
        events = sum(r["events"] for r in self.runs.values())
        bad = c["failed"] + c["corrupt"]
        strains = [r["gamma"] for r in self.runs.values() if r["state"] == "running"]
        at = f" (strain {min(strains):.4g}..{max(strains):.4g})" if strains else ""
        return (
            f"runs {c['done']}/{len(self.runs)} done, {c['running']} running{at}, {c['queued']} queued, "
            f"{bad} failed; {events} events"
        )

    def _write(self):
        c = self.counts()
        obj = {
            "runs": len(self.runs),
            **c,
            "steps_done": self._done(),
            "steps_total": self.bar.total,
            "events": sum(r["events"] for r in self.runs.values()),
            "seconds_elapsed": self.bar.elapsed(),
            "seconds_left": left if math.isfinite(left := self.bar.remaining()) else None,
            "members": {k: {f: v for f, v in r.items() if f != "path"} for k, r in self.runs.items()},
        }
        tmp = self.path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(obj, indent=1, sort_keys=True))
        os.replace(tmp, self.path)

    def close(self):
        self.bar.close()
        self._write()
