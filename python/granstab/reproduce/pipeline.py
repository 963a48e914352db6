"""The order of the stages, which of them a --from-existing run can skip,
and `reproduce`: compute (or reuse) the data, then the figures and the report."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass

from ..progress import Stages, format_seconds
from ..storage import open_file
from .presets import FILES, PRESETS, REPORT_STAGE, Preset, damping_file, stage_estimates
from .report import write_report
from .runs import single_threaded_blas
from .stages.aqs import aqs_finished, stage_aqs
from .stages.bench import stage_bench
from .stages.dynamics import stage_dynamics
from .stages.laws import stage_laws
from .stages.linearization import stage_linearization
from .stages.scans import stage_fig2, stage_fig3


@dataclass(frozen=True)
class Stage:
    """One compute stage: its key (of stage_estimates), its title, the files it writes and how to run it."""

    key: str
    title: str
    outputs: tuple
    run: Callable[[], None]


def _stages(preset: Preset, out: str, prog: Stages) -> list[Stage]:
    def j(k):
        return os.path.join(out, FILES[k])

    main = j("aqs_main")
    stages = [
        Stage(
            "aqs_main",
            f"AQS, main scene ({preset.main.label()}) [Figs. 3, 4, 12]",
            (main,),
            lambda: stage_aqs(preset.main, main, prog),
        ),
        Stage(
            "aqs_second",
            f"AQS, second scene ({preset.second.label()}) [Figs. 1, 4]",
            (j("aqs_second"),),
            lambda: stage_aqs(preset.second, j("aqs_second"), prog),
        ),
        Stage(
            "fig2",
            f"Fig. 2: N = {preset.fig2.n} scan with dense eigenvectors",
            (j("scan2"),),
            lambda: stage_fig2(preset.fig2, j("scan2"), prog),
        ),
        Stage(
            "fig3",
            "Fig. 3: strain scan across one pair's life",
            (j("scan3"),),
            lambda: stage_fig3(main, preset.fig3_points, j("scan3"), prog),
        ),
        Stage(
            "linearization",
            "the paper's linearization against the exact K over the main AQS run [Fig. 6]",
            (j("linearization"),),
            lambda: stage_linearization(main, j("linearization"), prog),
        ),
        Stage(
            "dynamics",
            "Figs. 5-11: kick, Newtonian and damped dynamics",
            (j("dynamics"), j("newton"), j("single")),
            lambda: stage_dynamics(main, preset, out, prog),
        ),
        Stage(
            "laws",
            "Fig. 12: harmonic model, smooth and abrupt laws",
            (j("laws"),),
            lambda: stage_laws(preset, prog, out),
        ),
    ]
    if preset.large is not None:
        large = preset.large
        stages.insert(
            2,
            Stage(
                "aqs_large",
                f"AQS, larger scene ({large.label()}) [Fig. 4]",
                (j("aqs_large"),),
                lambda: stage_aqs(large, j("aqs_large"), prog),
            ),
        )
    if preset.bench_n:
        stages.append(
            Stage(
                "bench",
                f"per-step costs at N = {preset.bench_n} (full-run estimate)",
                (j("bench"),),
                lambda: stage_bench(preset.bench_n, j("bench"), prog, PRESETS["full"].main),
            )
        )
    return stages


def _missing(stage: Stage, out: str) -> list[str]:
    """The files of a finished stage that are not in `out` (its secondary files included)."""
    missing = [p for p in stage.outputs if not os.path.exists(p)]
    if stage.key == "dynamics" and not missing:
        with open_file(stage.outputs[0]) as f:
            nd = int(f.attrs["n_damped"])
        missing = [damping_file(k) for k in range(nd) if not os.path.exists(os.path.join(out, damping_file(k)))]
    if stage.key == "laws" and not missing:
        with open_file(stage.outputs[0]) as f:
            if "kick_step" in f.attrs and not os.path.exists(os.path.join(out, FILES["harmonic"])):
                missing = [FILES["harmonic"]]
    return missing


def _needed(stage: Stage, out: str, prog: Stages) -> bool:
    """--from-existing: whether `stage` must run (an AQS run file that is not
    finished is resumed from its last checkpoint)."""
    if stage.key.startswith("aqs"):
        if aqs_finished(stage.outputs[0]):
            prog.say(f"{stage.key}: using the finished run file")
            return False
        return True
    if _missing(stage, out):
        return True
    prog.say(f"{stage.key}: using existing files")
    return False


def _check_manifest(preset: Preset, out: str) -> None:
    """--from-existing: refuse a directory made with other parameters."""
    man_path = os.path.join(out, FILES["manifest"])
    if not os.path.exists(man_path):
        return
    with open(man_path) as fh:
        old = json.load(fh)
    if old.get("preset") != json.loads(json.dumps(preset.as_dict())):
        raise ValueError(
            f"{out}: its files were made with the preset {old.get('preset', {}).get('name')!r} and "
            f"other parameters; use another --out or drop --from-existing"
        )


def compute(preset: Preset, out: str, prog: Stages, from_existing: bool = False) -> None:
    """Run every stage whose files are not there (all of them unless from_existing)."""
    os.makedirs(out, exist_ok=True)
    if from_existing:
        _check_manifest(preset, out)
    stages = _stages(preset, out, prog)
    if not from_existing:
        for stage in stages:
            for pth in stage.outputs:
                if os.path.exists(pth):
                    os.remove(pth)
    with open(os.path.join(out, FILES["manifest"]), "w") as fh:
        json.dump({"preset": preset.as_dict()}, fh, indent=1)
    todo = [s for s in stages if not from_existing or _needed(s, out, prog)]
    est = stage_estimates(preset)
    # the plan ends with the report stage, which reproduce() runs after these
    prog.plan([(s.title, est[s.key]) for s in todo] + [(REPORT_STAGE, est["report"])])
    for stage in todo:
        with prog.stage(stage.title):
            stage.run()


def reproduce(
    out: str, preset: str | Preset = "quick", from_existing: bool = False, stream=None, progress: bool = True
) -> dict:
    """Compute (or reuse) the data, draw every figure, write DIR/report.md.
    Returns the measured numbers (a dict per figure, as in summary.json).
    Every stage shows its progress and time left on `stream` (default stdout;
    a bar on a terminal, a line every 30 s otherwise); progress=False: no output."""
    preset = PRESETS[preset] if isinstance(preset, str) else preset
    prog = Stages(stream=stream, enabled=progress)
    prog.say(f"granstab reproduce: preset {preset.name!r}, output {out}")
    with single_threaded_blas():
        compute(preset, out, prog, from_existing)
        with prog.stage(REPORT_STAGE):
            results = write_report(preset, out, prog)
    prog.say(f"finished in {format_seconds(prog.elapsed())}: {os.path.join(out, FILES['report'])}")
    return results
