"""docs/tutorial.py, the notebook in jupytext's percent format, runs as a
script in a fresh directory, writes its figures and files, and stays within
2 CPU minutes."""

import pathlib
import resource
import subprocess
import sys

TUTORIAL = pathlib.Path(__file__).resolve().parents[1] / "docs" / "tutorial.py"
CPU_SECONDS = 120.0


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def test_the_tutorial_is_a_percent_format_notebook():
    text = TUTORIAL.read_text()
    assert "format_name: percent" in text.split("# ---", 2)[1]
    cells = text.count("\n# %%")
    markdown = text.count("\n# %% [markdown]")
    assert cells >= 10 and 0 < markdown < cells


def test_the_tutorial_runs_and_draws_its_figures(tmp_path):
    before = children_cpu()
    r = subprocess.run([sys.executable, str(TUTORIAL)], cwd=tmp_path, capture_output=True, text=True, timeout=900)
    cpu = children_cpu() - before
    assert r.returncode == 0, r.stderr
    for name in ("tutorial_run.png", "tutorial_growth.png"):
        assert (tmp_path / name).stat().st_size > 10_000, name
    for name in ("tutorial_run.h5", "tutorial_run.gsd", "tutorial_kick.gsd"):
        assert (tmp_path / name).exists(), name
    assert "measured omega_i" in r.stdout
    assert cpu < CPU_SECONDS, f"the tutorial took {cpu:.0f} CPU seconds"
