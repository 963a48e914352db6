"""`granstab tradeoffs --quick` as CI's smoke test: it runs, its report has
every knob, its numbers are finite and consistent, the errors shrink where
physics says they must; and README's settings table is the renderer's."""

import argparse
import json
import math
import pathlib
import re
import time

import pytest

from granstab import cli
from granstab.aqs import Protocol
from granstab.tradeoffs import Knob, Report, Setting, command, settings_table
from granstab.tradeoffs.aqs_knobs import match_events
from granstab.tradeoffs.measure import _check_scene

ROOT = pathlib.Path(__file__).resolve().parents[1]
STORED = ROOT / "python" / "granstab" / "tradeoffs" / "measured.json"
KNOBS = {"dgamma", "relax_method", "bracket_precision", "tol", "census", "dt", "amplitude"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("tradeoffs")
    args = command.configure_parser(argparse.ArgumentParser()).parse_args(
        ["--quick", "--out", str(out), "--no-progress"]
    )
    t = time.process_time()
    assert command.run_command(args) == 0
    seconds = time.process_time() - t  # CPU time: wall time on the shared machine depends on its load
    return out, Report.from_json((out / "report.json").read_text()), seconds


def test_the_command_is_registered():
    assert cli.COMMANDS["tradeoffs"][0] == "granstab.tradeoffs.command"


def test_quick_writes_the_report_and_plots_in_under_two_cpu_minutes(quick):
    out, report, seconds = quick
    assert seconds < 120
    for name in ("report.md", "report.json", "tradeoffs.png", "path_dependence.png"):
        assert (out / name).stat().st_size > 0
    text = (out / "report.md").read_text()
    assert {k.key for k in report.knobs} == KNOBS
    for knob in report.knobs:
        assert f"## {knob.title}" in text
    assert "## Path dependence of γ_c" in text and settings_table(report) in text


def test_numbers_are_finite_and_the_reference_has_no_error(quick):
    for report in (quick[1], Report.from_json(STORED.read_text())):
        _check_numbers(report)


def _check_numbers(report: Report):
    for knob in report.knobs:
        assert len(knob.settings) >= 3
        ref = knob.setting(knob.reference)
        assert knob.cost_ratio(ref) == 1.0
        assert all(e == 0 for e in ref.errors.values()), knob.key
        for s in knob.settings:
            assert math.isfinite(s.cost) and s.cost >= 0 and knob.cost_ratio(s) >= 0
            assert all(math.isfinite(e) and e >= 0 for e in s.errors.values()), (knob.key, s)


def _errors(knob: Knob, name: str) -> list:
    """The errors from the loosest setting to the reference (the tightest)."""
    return [s.errors[name] for s in knob.settings]


def test_errors_shrink_where_physics_says_they_must(quick):
    _, report, _ = quick
    # tolerance: the FIRE runs are prefixes of one path, the stress error bounded by ~ tol
    tol = report.knob("tol")
    err = _errors(tol, "sigma_xy_rel")
    assert err[0] > err[1] > err[2] > err[3] > 0
    # Verlet: the error of the measured rate and the frictionless energy error go as dt^2
    dt = report.knob("dt")
    rate = _errors(dt, "omega_i_rel")
    assert all(a > 2.5 * b for a, b in zip(rate[:-2], rate[1:-1])), rate
    energy = [s.values["energy_error_mu0"] for s in dt.settings]
    assert all(a > 2.5 * b > 0 for a, b in zip(energy[:-1], energy[1:])), energy
    # kick amplitude: the nonlinear error falls with the kick (at least three times per
    # decade: the fit's window already leaves out where M departs from the linear form)
    amp = _errors(report.knob("amplitude"), "omega_i_rel")
    assert all(a > 3 * b for a, b in zip(amp[:-2], amp[1:-1])), amp
    # bracketing: gamma_c within the two brackets of the setting and of the finest
    for s in report.knob("bracket_precision").settings:
        assert s.errors["gamma_c"] <= s.values["bound"] * (1 + 1e-9)
        assert s.values["bracket_width"] <= float(s.label)


def test_runs_agree_where_they_must(quick):
    _, report, _ = quick
    # Newton finishes damped dynamics from 1e-9 on its path: the same equilibria
    newton = report.knob("relax_method").setting("newton")
    assert newton.errors["sigma_xy_rel"] < 1e-9 and newton.errors["pairs_at_gamma"] == 0
    # the dense census is exact; slicing of the whole spectrum misses nothing
    census = report.knob("census")
    assert census.setting("slicing").errors["pairs_missed"] == 0
    # the precision knob re-brackets the run's own step: the replay is the run's, bit for bit
    assert "replayed bit for bit: True" in report.knob("bracket_precision").note
    # the dgamma = 1e-4 run is the default relaxation's (tangent) setting of the method knob, not a second run
    default, step = report.knob("relax_method").setting(Protocol().relax), report.knob("dgamma").setting("1e-04")
    assert default.values == step.values and default.cost == step.cost


def test_path_dependence_is_measured_in_numbers(quick):
    out, report, _ = quick
    steps, relax = report.paths["strain_step"], report.paths["relaxation"]
    assert steps["reference"] == "1e-04" and set(steps["against"]) == {"1e-03", "1e-05"}
    assert relax["reference"] == "damped" and set(relax["against"]) == {"tangent", "fire", "newton"}
    for path in (steps, relax):
        for row in path["against"].values():
            assert row["matched"] >= 1 and len(row["delta"]) == row["matched"]
            assert row["max"] == max(row["delta"]) and row["median"] <= row["max"]
            assert row["max_in_steps"] == pytest.approx(row["max"] / row["finer_step"])
    # Newton finishes damped dynamics on its path: its events are the damped run's to far below the precision
    assert relax["against"]["newton"]["max"] < 1e-2 * relax["precision"]
    text = (out / "report.md").read_text()
    r = steps["against"]["1e-05"]
    assert f"{r['worst_gamma']:.9f}" in text and "by up to a scan step" not in text


def test_bad_scene_size_is_refused_by_the_parser(capsys):
    parser = command.configure_parser(argparse.ArgumentParser())
    with pytest.raises(SystemExit):
        parser.parse_args(["--n", "4"])
    assert "--n: must be an integer >= 8, got 4" in capsys.readouterr().err


@pytest.mark.parametrize("kinds, pairs_at_end", [([], [0, 0]), ([1], [1, 1]), ([0], [1, 0])])
def test_a_scene_without_a_birth_or_a_final_pair_is_refused(kinds, pairs_at_end):
    data = {"events": {"kind": kinds, "gamma_c": [1e-3] * len(kinds), "lam_c": [0.1] * len(kinds)}}
    data["events"]["step"] = [1] * len(kinds)
    data["records"] = {"n_pairs": pairs_at_end}
    with pytest.raises(ValueError, match="n = 64, seed = 5: the AQS run has no birth"):
        _check_scene(data, 64, 5)


def test_events_match_by_kind_and_mutual_nearest_lambda():
    a = {"events": {"kind": [0, 0, 1], "lam_c": [0.5, 0.1, 0.5]}}
    b = {"events": {"kind": [0, 1, 0], "lam_c": [0.10001, 0.50002, 0.7]}}
    # the birth at 0.5 has no birth of b within 1e-3 (0.7 is too far): unmatched
    assert match_events(a, b) == [(1, 0), (2, 1)]


def test_report_json_round_trip():
    knob = Knob("k", "a knob", "b", "the tightest", "e", [Setting("a", 2.0, {"e": 0.5}), Setting("b", 4.0, {"e": 0})])
    r = Report({"n": 8}, [knob], {"strain_step": {"against": {}}}, "quick", 1.0)
    back = Report.from_json(r.to_json())
    assert back == r and back.knob("k").cost_ratio(back.knob("k").settings[0]) == 0.5
    with pytest.raises(ValueError, match="schema"):
        Report.from_json(json.dumps({"schema": 0}))


def test_readme_table_is_the_rendered_stored_report():
    readme = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- tradeoffs table: begin -->\n(.*?)\n<!-- tradeoffs table: end -->", readme, re.S)
    assert m, "README.md has the generated tradeoffs table between its markers"
    assert m.group(1) == settings_table(Report.from_json(STORED.read_text()))
