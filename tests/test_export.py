"""`granstab export` and `granstab inspect --plot` on a run file of the
ensemble (the file a Dask worker writes, run here serially), and `follow`
writing a trajectory without changing the run."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import granstab as gs
from granstab import dynamics
from granstab.cli import main
from granstab.ensemble.runs import run_member
from granstab.ensemble.sweep import Sweep
from granstab.io import read_extxyz, read_gsd
from granstab.io.export import export_run
from granstab.overview import PANELS, draw_run
from granstab.storage import RunFile

SWEEP = """
seeds = [2]
[scene]
n = 16
phi = 0.86
mu = 10.0
[protocol]
dgamma = 1e-3
gamma_max = 8e-3
checkpoint_seconds = 0.001
"""


@pytest.fixture(scope="module")
def ensemble_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    (d / "sweep.toml").write_text(SWEEP)
    (member,) = Sweep.from_toml(d / "sweep.toml").members()
    path = d / f"{member.name}.h5"
    run_member(member, str(path))
    return path


def test_export_gsd_has_every_distinct_state_in_strain_order(ensemble_run, tmp_path):
    run = RunFile(ensemble_run)
    data = run.read()
    assert len(data.events["kind"]) >= 1, "the scene is chosen because a pair is born in it"
    n = export_run(ensemble_run, tmp_path / "run.gsd")
    frames = read_gsd(tmp_path / "run.gsd")
    assert len(frames) == n
    stored = [run.state(name) for name in data.states]
    distinct = [s for k, s in enumerate(stored) if not any(s == t for t in stored[:k])]
    assert len(frames) == len(distinct)
    gammas = [f.state.gamma for f in frames]
    assert gammas == sorted(gammas)
    rec, ev = data.records, data.events
    for f in frames:
        assert any(f.state == s for s in distinct)  # bit for bit
        assert f.log["gamma"] == f.state.gamma
        if f.log["event"] < 0:  # a step's state: its record
            row = int(np.flatnonzero(rec["step"] == f.step)[0])
            assert rec["gamma"][row] == f.state.gamma
            assert f.log["n_pairs"] == rec["n_pairs"][row] and f.log["sigma_xy"] == rec["sigma_xy"][row]
        else:  # an event's state, at its bracketed strain
            k = f.log["event"]
            assert ev["gamma_lo"][k] <= f.state.gamma <= ev["gamma_hi"][k]
            assert f.log["event_kind"] == ev["kind"][k] and np.isnan(f.log["n_pairs"])
    assert sum(f.log["event"] >= 0 for f in frames) == sum(n.startswith("event_") for n in data.states)


def test_export_extxyz_and_the_command(ensemble_run, tmp_path, capsys):
    out = tmp_path / "run.xyz"
    assert main(["export", str(ensemble_run), "--format", "extxyz", "--out", str(out)]) == 0
    assert "frames of" in capsys.readouterr().out
    frames = read_extxyz(out)
    gsd_frames = export_run(ensemble_run, tmp_path / "same.gsd")
    assert len(frames) == gsd_frames
    assert [float(f["info"]["gamma"]) for f in frames] == [f.state.gamma for f in read_gsd(tmp_path / "same.gsd")]
    assert main(["export", str(tmp_path / "missing.h5"), "--out", str(out)]) == 2
    assert "missing.h5: no such file" in capsys.readouterr().err


def test_inspect_plot_draws_the_records_and_marks_the_events(ensemble_run, tmp_path, capsys):
    png = tmp_path / "glance.png"
    assert main(["inspect", str(ensemble_run), "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000 and str(png) in capsys.readouterr().out
    data = RunFile(ensemble_run).read()
    fig = Figure()
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    draw_run(axes, data)
    events = len(data.events["kind"])
    for ax, (column, _) in zip(axes, PANELS):
        curve, *marks = ax.get_lines()
        assert np.array_equal(curve.get_ydata(), data.records[column])
        assert sorted(m.get_xdata()[0] for m in marks) == sorted(data.events["gamma_c"])
        assert len(marks) == events
    default = ensemble_run.with_suffix(".png")
    assert main(["inspect", str(ensemble_run), "--plot"]) == 0 and default.exists()


def test_follow_with_a_trajectory_is_the_same_run(jammed64, tmp_path):
    runs = []
    for trajectory in (None, tmp_path / "kick.gsd"):
        p = jammed64.copy()
        p.set_velocities(np.full((p.n, 2), 1e-5))
        runs.append((dynamics.follow(p, 20.0, record_every=2.0, trajectory=trajectory), p))
    (a, pa), (b, pb) = runs
    assert pa.state == pb.state
    for name in ("t", "msd", "asd", "pressure", "kinetic", "contacts"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    last = read_gsd(tmp_path / "kick.gsd")[-1]
    assert last.state == pb.state and last.log["t"] == b.t[-1]
    with pytest.raises(gs.InvalidInput, match="trajectory_every"):
        dynamics.follow(jammed64.copy(), 1.0, trajectory=tmp_path / "x.gsd", trajectory_every=0)
