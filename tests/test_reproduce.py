"""`granstab reproduce` end to end on the internal "tiny" preset (N <= 24,
short dynamics): every figure and the report are written, each figure's
section quotes measured numbers, the measured growth agrees with Im sqrt(lambda),
the numbers do not depend on the run (seeds fixed), --from-existing redraws
without recomputing, each figure is measured from the files alone into a
frozen record and drawn from that record only, and the report names no path
of the machine."""

import dataclasses
import io
import json
import os
import re
import time

import h5py
import pytest

from granstab.cli import main
from granstab.reproduce import FIGURES, FILES, PRESETS, reproduce
from granstab.reproduce.figures import MODULES
from granstab.storage import SCHEMA_VERSION

# The kicked pair's growth rate fitted to M(t) (Fig. 6) must agree with
# omega_i = Im sqrt(lambda) of the dominant pair to this relative tolerance.
# (Measured: a few 1e-4; the fit's systematic error is set by the transient and
# the end of the linear regime, both outside its window.)
GROWTH_TOLERANCE = 0.02
# A(t) (rotations) and the damped runs (Fig. 11) against s^2 + eta s + lambda = 0.
GROWTH_TOLERANCE_A = 0.03


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "tiny"
    log = io.StringIO()
    t = time.process_time()  # CPU seconds: the machine may be shared
    numbers = reproduce(str(out), "tiny", stream=log)
    return out, numbers, time.process_time() - t, log.getvalue()


def sections(report: str) -> dict:
    """Figure number -> the text of its '## Figure k' section."""
    parts = re.split(r"^## Figure (\d+):", report, flags=re.M)
    out = {}
    for k in range(1, len(parts) - 1, 2):
        body = parts[k + 1].split("\n## ")[0]
        out[int(parts[k])] = body
    return out


def measured_part(section: str) -> str:
    return section.split("**This run.**", 1)[1].split("![Figure", 1)[0]


def test_every_figure_and_the_report_exist(tiny):
    out, _, seconds, _ = tiny
    for _number, (png, _) in FIGURES.items():
        path = out / png
        assert path.exists(), png
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, f"{png}: not a (non-trivial) PNG"
    report = out / FILES["report"]
    assert report.exists() and report.stat().st_size > 2000
    for key in ("aqs_main", "aqs_second", "scan2", "scan3", "dynamics", "newton", "single", "laws", "spiral_xyz"):
        assert (out / FILES[key]).stat().st_size > 0, key
    assert seconds < 90, f"the tiny preset should take seconds, took {seconds:.0f} CPU s"


def test_report_quotes_measured_numbers_for_every_figure(tiny):
    out, numbers, _, _ = tiny
    text = (out / FILES["report"]).read_text()
    secs = sections(text)
    assert sorted(secs) == list(range(1, 13))
    number = re.compile(r"\d\.\d+|\d+e[-+]?\d+")
    for k, body in secs.items():
        assert "**Paper.**" in body, k
        meas = measured_part(body)
        assert len(number.findall(meas)) >= 3, f"Figure {k}: no measured numbers in\n{meas}"
        assert f"![Figure {k}]({FIGURES[k][0]})" in body
    assert set(numbers) == set(range(1, 13))
    assert "## What does not match the paper" in text


def test_measured_growth_agrees_with_im_sqrt_lambda(tiny):
    out, numbers, _, _ = tiny
    text = (out / FILES["report"]).read_text()
    m = re.search(
        r"growth rate from M\(t\): omega_i = ([-0-9.e+]+) ± ([0-9.e+-]+); Im sqrt\(lambda\) = ([0-9.e+-]+)", text
    )
    assert m, "the report must state the fitted growth rate and Im sqrt(lambda)"
    fit, err, theory = (float(x) for x in m.groups())
    assert theory > 0 and err < 0.01 * theory
    assert abs(fit / theory - 1) < GROWTH_TOLERANCE, (fit, theory)
    a = re.search(r"growth rate from A\(t\): omega_i = ([-0-9.e+]+)", text)
    assert a and abs(float(a.group(1)) / theory - 1) < GROWTH_TOLERANCE_A
    # the same numbers as returned
    assert numbers[6]["fit_M"] == pytest.approx(fit, rel=1e-5)
    # damping: every run with a clear rate follows its prediction (the pencil's root with the paper's
    # translation-only damping, s^2 + eta s + lambda = 0 with rotations damped too)
    rows = numbers[11]["rows"]
    assert any(rotations for _, rotations, *_ in rows) and not all(rotations for _, rotations, *_ in rows)
    # (growing runs only: beyond the threshold the translation-only damping mixes in other decaying
    # modes whose beats fit_growth does not explain to its tolerance, so it flags those runs)
    for eta, _, _, predicted, measured, *_ in rows:
        if predicted > 0.05 * theory:
            assert measured == pytest.approx(predicted, rel=GROWTH_TOLERANCE_A), eta


def test_square_root_law_and_pair_scalar_product(tiny):
    _, numbers, _, _ = tiny
    assert numbers[4]["all_real_median"] == pytest.approx(0.5, abs=0.05)
    assert numbers[4]["all_complex_median"] == pytest.approx(0.5, abs=0.05)
    assert numbers[3]["sp_complex_min"] == pytest.approx(1.0, abs=1e-9)
    assert numbers[3]["sp_before"] < 1.0 and numbers[3]["gamma_c1"] < numbers[3]["gamma_c2"]
    assert numbers[2]["sp_inside_min"] == pytest.approx(1.0, abs=1e-9)
    assert numbers[2]["sp_before"] > numbers[2]["others_max"]
    # the abrupt law shows no pair on the states where the smooth law has them
    assert numbers[12]["same_steps"] == 0 and numbers[12]["harmonic_steps"] > 0


def test_every_stage_shows_its_progress(tiny):
    """Each stage is announced as stage i/n with its estimate, closes with a
    done line, and (the benchmark aside, which the tiny preset skips) shows
    at least one bar's final line: done/total at 100 %."""
    _, _, _, log = tiny
    starts = re.findall(
        r"^\[ *[0-9.]+ s\] stage (\d+)/(\d+): (.+) \.\.\. \(estimated .+; all stages ~.+ left\)$", log, re.M
    )
    n = int(starts[0][1])
    assert [int(i) for i, _, _ in starts] == list(range(1, n + 1)) and n == 8, starts
    for i, _, title in starts:
        assert re.search(rf"^\[ *[0-9.]+ s\] stage {i}/{n} done in .+: {re.escape(title)}$", log, re.M), title
        assert re.search(rf"^\[ *[0-9.]+ s\] stage {i}/{n} .+: [a-z ]+ [0-9.]+/[0-9.]+ \(100 %\) in ", log, re.M), (
            f"stage {i} ({title}): no progress line"
        )
    # the AQS stages count their steps
    assert re.search(rf"stage 1/{n} AQS: step 30/30 \(100 %\)", log)
    assert "stage 8/8 figures: figure 12/12 (100 %)" in log


def strip_timings(text: str) -> str:
    return text.split("## Timings")[0]


def test_same_command_same_numbers_and_from_existing(tiny, tmp_path):
    out, numbers, _, _ = tiny
    first = (out / FILES["report"]).read_text()
    # redraw from the files: nothing recomputed (the log says which stages ran), the same report
    log = io.StringIO()
    again = reproduce(str(out), "tiny", from_existing=True, stream=log)
    assert "aqs_main: using the finished run file" in log.getvalue()
    assert "stage 1/1: figures and report" in log.getvalue()
    assert strip_timings((out / FILES["report"]).read_text()) == strip_timings(first)
    assert again[6]["fit_M"] == numbers[6]["fit_M"]
    # a fresh run elsewhere: the same numbers (seeds fixed)
    other = tmp_path / "again"
    quiet = io.StringIO()
    reproduce(str(other), "tiny", stream=quiet, progress=False)
    assert quiet.getvalue() == ""
    assert strip_timings((other / FILES["report"]).read_text()) == strip_timings(first)


def test_from_existing_refuses_another_preset(tiny):
    out, _, _, _ = tiny
    with pytest.raises(ValueError, match="preset"), open(os.devnull, "w") as devnull:
        reproduce(str(out), "quick", from_existing=True, stream=devnull)


def test_command_line_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--quick" in text and "--from-existing" in text and "--out" in text and "hour" in text
    assert PRESETS["quick"].main.n <= 64 and PRESETS["full"].main.n == 500


def test_the_full_preset_runs_the_papers_scenes():
    """The full preset's stages: the paper's N = 500 runs, and N = 1000 for
    Fig. 4 as a stage of its own (the smaller presets have none)."""
    from granstab.progress import Stages
    from granstab.reproduce.pipeline import _stages

    full = PRESETS["full"]
    assert full.large is not None and full.large.n == 1000 and full.large.steps >= 10
    keys = [s.key for s in _stages(full, "out", Stages(enabled=False))]
    assert keys[:3] == ["aqs_main", "aqs_second", "aqs_large"]
    assert "aqs_large" not in [s.key for s in _stages(PRESETS["quick"], "out", Stages(enabled=False))]


def test_report_names_no_path_of_the_machine(tiny):
    """The report and summary.json say where things are relative to their
    directory: neither the output directory nor any of its parents appears."""
    out, _, _, _ = tiny
    parents = [str(out)] + [str(p) for p in out.parents if len(str(p)) > 1]
    for name in (FILES["report"], FILES["summary"]):
        text = (out / name).read_text()
        for path in parents:
            assert path not in text, f"{name} names the machine path {path}"


def test_each_figure_is_measured_from_the_files_into_a_frozen_record(tiny, tmp_path):
    """measure() reads only the stage files: run again on them it gives the
    numbers the pipeline wrote into summary.json; its record is frozen; and
    draw() of that record alone redraws the pipeline's PNG byte for byte."""
    out, _, _, _ = tiny
    summary = json.loads((out / FILES["summary"]).read_text())
    preset = PRESETS["tiny"]
    for number, (png, _) in FIGURES.items():
        module = MODULES[number]
        m = module.measure(str(out), preset)
        assert dataclasses.is_dataclass(m), number
        field = dataclasses.fields(m)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(m, field, None)
        numbers = module.numbers(m) if hasattr(module, "numbers") else dataclasses.asdict(m.numbers)
        # compared as JSON text: NaN (a pair still alive, no second instability) is not equal to itself
        written = {k: v for k, v in summary[str(number)].items() if k != "claims"}
        assert json.dumps(numbers, default=float) == json.dumps(written), number
        drawn = module.draw(m, str(tmp_path))
        assert os.path.basename(drawn) == png
        assert (tmp_path / png).read_bytes() == (out / png).read_bytes(), (
            f"Fig. {number}: draw is not a function of the record"
        )


def test_replays_of_the_aqs_run_are_bit_identical(tiny):
    """The Fig. 3 scan and the kicked states start from replays of the main
    AQS run (stepping.step from the stored initial state): the replayed
    sigma_xy and P equal the records bit for bit."""
    out, _, _, _ = tiny
    for key in ("scan3", "dynamics"):
        with h5py.File(out / FILES[key], "r") as f:
            assert bool(f.attrs["replay_identical"]), key


def test_every_stage_file_is_stamped_with_the_schema(tiny):
    """reproduce's own HDF5 files are written through storage.open_file: each
    carries the schema version that storage's readers check."""
    out, _, _, _ = tiny
    names = [FILES[k] for k in ("scan2", "scan3", "dynamics", "laws", "linearization")]
    for name in names:
        with h5py.File(out / name, "r") as f:
            assert f.attrs.get("schema") == SCHEMA_VERSION, name


def test_scenes_are_gsd_trajectories_and_the_run_exports(tiny, tmp_path):
    """The spiral and long-time scenes beside their other files, as GSD, and
    the main AQS run exported (granstab export) frame by frame."""
    from granstab.io import read_extxyz, read_gsd
    from granstab.io.export import export_run
    from granstab.storage import RunFile

    out = tiny[0]
    spiral = read_gsd(out / "spiral.gsd")
    xyz = read_extxyz(out / FILES["spiral_xyz"])
    assert len(spiral) == len(xyz) >= 2
    for g, x in zip(spiral, xyz):
        assert float(x["info"]["time"]) == pytest.approx(g.log["t"], rel=1e-5)
    long_time = read_gsd(out / "traj_newton.gsd")
    assert len(long_time) >= 10 and long_time[0].log["t"] == 0.0
    run = out / FILES["aqs_main"]
    n = export_run(run, tmp_path / "main.gsd")
    assert n == len(read_gsd(tmp_path / "main.gsd")) >= len(RunFile(run).read().states) - 1


def test_every_claim_of_the_report_holds_on_the_data_it_cites(tiny):
    """Each sentence the report states as a comparison (reproduce.claims) is
    in summary.json with the values it cites: every cited value that is one
    of its figure's measured numbers equals it, the comparison holds on
    them, and the sentence is in report.md. A claim the data contradict
    fails here."""
    from granstab.reproduce.claims import Claim

    out, _, _, _ = tiny
    summary = json.loads((out / FILES["summary"]).read_text())
    report = (out / FILES["report"]).read_text()
    checked = 0
    for key, numbers in summary.items():
        for c in numbers["claims"]:
            claim = Claim(**c)
            for name, value in claim.cites.items():
                if name in numbers and isinstance(numbers[name], (int, float)):
                    assert value == pytest.approx(numbers[name], rel=1e-12, nan_ok=True), (key, name)
            assert claim.holds(), (key, claim.text)
            assert claim.text in report, (key, claim.text)
            checked += 1
    assert checked >= 5
    # the claims of the run that a referee flagged as fixed text are claims now
    for figure in (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12):
        assert summary[str(figure)]["claims"], f"Fig. {figure}: no sentence checked against its data"
    assert any("scan steps" in c["text"] for c in summary["3"]["claims"])
    assert any("rounding" in c["text"] for c in summary["12"]["claims"])
    assert "bisection" not in report


def test_a_contradicted_claim_is_written_as_its_negation():
    from granstab.reproduce.claims import compare

    c = compare("a", "<", "b", "a below b", "a at or above b", a=2.0, b=1.0)
    assert c.text == "a at or above b" and c.relation == ">=" and c.holds()
    assert compare("a", "<", "b", "{a:g} below {b:g}", "no", a=1.0, b=2.0).text == "1 below 2"
    near = compare("x", "near", "half", "near", "far", tol=0.1, x=0.65, half=0.5)
    assert near.text == "far" and near.relation == "far" and near.holds()
    # a side not measured: the when_missing sentence, which asserts exactly that
    gone = compare("t", ">", "t0", "dies at {t:g}", "no", when_missing="alive at the end", t=float("nan"), t0=1.0)
    assert gone.text == "alive at the end" and gone.holds()
    assert not dataclasses.replace(gone, cites={"t": 2.0, "t0": 1.0}).holds()


def test_fig12_follows_one_pair_from_its_birth_to_its_death():
    """follow_pair on synthetic spectra: two real eigenvalues 1 ± sqrt(c)
    approach (c falls), are a pair 1 ± i sqrt(-c) while c < 0, and part
    again; a spectator eigenvalue stays real. The birth and the death are
    resolved on substeps of their steps, where the two real eigenvalues are
    seen to meet and to part."""
    import numpy as np

    from granstab.reproduce.figures.pair_life import follow_pair

    def spectra_of(c):
        return np.array([[1 + np.sqrt(x + 0j), 1 - np.sqrt(x + 0j), 3.0] for x in c])

    def c_of(g):  # negative for 5.5e-4 < gamma < 13.5e-4: complex at steps 6..13
        return np.abs(g / 1e-4 - 9.5) - 4.0

    gamma = np.arange(20) * 1e-4
    spectra = spectra_of(1e-4 * c_of(gamma))
    sub = np.linspace(0, 1e-4, 11)
    resolved = {
        name: dict(gamma=g0 + sub, spectra=spectra_of(1e-4 * c_of(g0 + sub)), thresholds=np.full(11, 1e-9), step=k)
        for name, k, g0 in (("birth", 5, gamma[5]), ("death", 13, gamma[13]))
    }
    pair = follow_pair(gamma, spectra, np.full(20, 1e-9), 9, complex(spectra[9][0]), resolved=resolved)
    assert pair.birth == pytest.approx(gamma[6]) and pair.death == pytest.approx(gamma[14])
    inside = pair.im > 0
    assert np.allclose(pair.re[inside], 1.0) and np.all(np.isnan(pair.lo[inside]))
    assert np.allclose(
        pair.hi[~inside] - pair.lo[~inside],
        2 * np.sqrt(1e-4 * c_of(pair.gamma[~inside])),
    )
    birth, death = pair.collisions["birth"], pair.collisions["death"]
    # the collisions at gamma = 5.5e-4 and 13.5e-4 fall between the substeps next to them
    assert birth.gamma_real == pytest.approx(5.5e-4) and birth.gamma_complex == pytest.approx(5.6e-4)
    assert death.gamma_complex == pytest.approx(13.4e-4) and death.gamma_real == pytest.approx(13.5e-4)
    assert birth.gap_near == pytest.approx(0.0, abs=1e-12) and birth.gap_far == pytest.approx(2 * np.sqrt(5e-5))
    assert death.gap_near < death.gap_far
    # a resolved step that is not the one of the collision is not used
    shifted = {"birth": {**resolved["birth"], "step": 4}}
    assert follow_pair(gamma, spectra, np.full(20, 1e-9), 9, complex(spectra[9][0]), resolved=shifted).collisions == {}


def test_fig3_takes_the_pairs_own_window_of_the_scan():
    """The subspace followed on Fig. 3's scan can pass through other pairs'
    complex windows; the pair's own is the run of complex points holding the
    middle of its bracketed life."""
    import numpy as np

    from granstab.reproduce.stages.scans import _complex_windows, _own_window

    cx = np.array([1, 1, 0, 0, 1, 1, 1, 1, 0, 1, 0], bool)
    gamma = np.arange(cx.size) * 1.0
    windows = _complex_windows(cx)
    assert windows.tolist() == [[0, 1], [4, 7], [9, 9]]
    assert _own_window(windows, gamma, 5.2).tolist() == [4, 7]
    assert _own_window(windows, gamma, 2.9) is None  # the middle is real: no window of its own
    assert _complex_windows(np.zeros(4, bool)).shape == (0, 2)


def test_a_pair_continues_by_the_rule_of_its_sequence():
    """Between two AQS strains a newborn pair's Im grows as a square root
    (quick preset, Fig. 12: 2.97283 + 0.00190i, then 2.97417 + 0.00531i one
    strain on): the strain-scan rule continues it, the Newtonian one (half
    the Im) does not. Along a Newtonian run a move of more than half the Im
    is a jump at a contact change (quick, Fig. 8: 0.103353 + 0.002935i, then
    0.103364 + 0.004642i): not continued there."""
    import numpy as np

    from granstab.reproduce.pairs import continuing

    newborn = np.array([2.974169 + 0.0053086j, 2.9334 + 0.02j])
    assert continuing(newborn, 2.9728299 + 0.0019009j, square_root=True) == 0
    assert continuing(newborn, 2.9728299 + 0.0019009j) is None
    jumped = np.array([0.103364 + 0.004642j])
    assert continuing(jumped, 0.103353 + 0.002935j) is None
    assert continuing(jumped, 0.103353 + 0.0029350j, square_root=False) is None
    assert continuing(np.array([0.1034 + 0.00295j]), 0.103353 + 0.002935j) == 0
    assert continuing(np.zeros(0, complex), 1.0 + 0.1j) is None
