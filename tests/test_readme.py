"""The README's example must keep running as written, and its CLI command too."""

import pathlib
import re

import pytest

import granstab.cli
from granstab.budget import DENSE_LIMIT
from granstab.packing import PAPER_TOL

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "README has a python example"
    for code in blocks:
        exec(compile(code, str(README), "exec"), {})


def test_cli_main_job_runs_on_a_small_scene(capsys):
    assert granstab.cli.main(["run", "--n", "32", "--steps", "2", "--tol", "1e-12"]) == 0
    out = capsys.readouterr().out
    assert "sigma_xy" in out and len(out.strip().splitlines()) == 2 + 1 + 3
    assert f"FIRE to max|f| < {PAPER_TOL:g}" in out  # what random_packing's default does


def test_readme_quotes_the_limits_the_code_applies():
    """The preparation's tolerance and the dense limit, as the code has them."""
    text = " ".join(README.read_text().split())
    assert f"frictionless FIRE to max|f| < {PAPER_TOL:g}" in text
    assert f"`--spectrum dense` up to 3N = {DENSE_LIMIT} degrees of freedom" in text


def test_cli_reports_bad_input_without_a_traceback(capsys):
    with pytest.raises(SystemExit) as exit_:
        granstab.cli.main(["run", "--n", "32", "--mu", "-1"])
    assert exit_.value.code == 2
    assert "--mu: must be a number >= 0" in capsys.readouterr().err


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (README.parent / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci in README.read_text()
    assert ".ci/lint" in ci and "pytest" in ci and "cargo test" in ci


def test_cli_old_option_names_still_work_with_a_warning(capsys):
    """--stiffness (the name before the slots got one name everywhere) sets
    --tangential-stiffness for one more version, and says so."""
    assert granstab.cli.main(["run", "--n", "16", "--steps", "0", "--tol", "1e-10", "--stiffness", "constant"]) == 0
    out, err = capsys.readouterr()
    assert "tangential_stiffness='constant'" in out
    assert "--stiffness is deprecated: use --tangential-stiffness" in err
