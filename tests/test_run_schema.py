"""The run file's schema (granstab.schema): the tables hold exactly the
schema's columns, an event's row can be recomputed from its stored probes,
the sliding flag of every contact survives a file, and files of schema
versions 1 and 2 are still read."""

import h5py
import numpy as np
import pytest

import granstab as gs
from granstab import schema
from granstab.aqs import AQSRun, Protocol, Scene
from granstab.bracketing import summarize_event
from granstab.storage import RunFile

SCENE = Scene(n=24, phi=0.86, seed=6, model=gs.Model(mu=10.0))  # 6 events, 68 probes by gamma = 4e-3
PROTO = Protocol(dgamma=2e-4, gamma_max=4e-3)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("schema") / "run.h5"
    AQSRun(path, SCENE, PROTO, progress=False).run()
    return path


def test_tables_hold_the_schema_s_columns(run_file):
    d = RunFile(run_file).read()
    assert d.schema == schema.SCHEMA_VERSION == 3
    columns = {
        "records": schema.RECORD_COLUMNS,
        "pairs": schema.PAIR_COLUMNS,
        "events": schema.EVENT_COLUMNS,
        "probes": schema.PROBE_COLUMNS,
    }
    assert set(columns) == set(schema.TABLES)
    for table, names in columns.items():
        assert set(d[table]) == set(names), table
    assert len(d.events["kind"]) >= 1 and len(d.probes["gap2"]) >= 3  # the run brackets events
    assert set(np.char.decode(d.probes["role"])) <= {"end", "root", "fit"}


def test_every_event_row_is_recomputed_from_its_stored_probes(run_file):
    d = RunFile(run_file).read()
    ev = d.events
    for k, index in enumerate(ev["index"]):
        probes = schema.event_probes(d.probes, int(index))
        assert len(probes) == ev["probes"][k] and all(np.isfinite(pr.gap2) for pr in probes)
        row = summarize_event(
            int(ev["kind"][k]),
            int(ev["track"][k]),
            int(ev["step"][k]),
            float(ev["gamma_lo"][k]),
            float(ev["gamma_hi"][k]),
            probes,
            (float(ev["gamma_step_lo"][k]), float(ev["gamma_step_hi"][k])),
            precision=float(d.protocol["bracket_precision"]),
        ).row()
        for column, value in row.items():
            assert np.array_equal(value, ev[column][k], equal_nan=True), (k, column)


def pair_below_threshold():
    """Two overlapping disks whose contact is elastic 2 ulps below its
    Coulomb threshold: the 4-ulp rule of a bare (i, j, tau) calls it sliding."""
    p = gs.Packing([[0.0, 0.0], [1.1, 0.2]], [0.5, 0.7], 6.0, model=gs.Model(mu=0.5))
    tstar = p.contact_table().tstar[0]
    tau = tstar * (1 - 2 * np.finfo(float).eps)
    return p, tau


def test_the_sliding_flag_survives_a_run_file(tmp_path):
    p0, tau = pair_below_threshold()
    elastic = gs.Packing(
        p0.wrapped_positions(),
        p0.radii,
        p0.box_side,
        model=p0.model,
        contacts=([0], [1], [tau]),
        contact_sliding=[False],
    )
    bare = gs.Packing(p0.wrapped_positions(), p0.radii, p0.box_side, model=p0.model, contacts=([0], [1], [tau]))
    assert not elastic.contact_sliding[0] and bare.contact_sliding[0]
    assert not np.array_equal(elastic.forces(), bare.forces())  # the flag changes the force
    f = RunFile(tmp_path / "run.h5")
    f.create({"n": 2}, {}, p0.radii, p0.masses, "test")
    f.commit({}, {"s": (elastic.state, {})})
    back = gs.Packing.from_state(f.state("s"), elastic.model)
    assert not back.contact_sliding[0]
    assert np.array_equal(back.forces(), elastic.forces())
    assert back.state == elastic.state


def downgrade(path, version: int):
    """The file as schema `version` wrote it: no digests, no sliding flags,
    no gap2/role probe columns (version 1 also: no images, no schema attribute)."""
    with h5py.File(path, "a") as f:
        names = []
        f.visititems(lambda name, obj: names.append(name))
        for name in names:
            if name in f and name.rsplit("/", 1)[-1] in ("contact_sliding", "gap2", "role"):
                del f[name]
        for obj in [f] + [f[n] for n in names if n in f]:
            if schema.STATE_DIGEST in obj.attrs:
                del obj.attrs[schema.STATE_DIGEST]
        if version == 1:
            del f.attrs["schema"]
        else:
            f.attrs["schema"] = version


def test_schema_2_files_are_read_and_resume_to_the_same_run(run_file, tmp_path):
    old = tmp_path / "v2.h5"
    old.write_bytes(run_file.read_bytes())
    downgrade(old, 2)
    d = RunFile(old).read()
    assert d.schema == 2 and d.digests_checked == 0
    state = RunFile(old).state(d.checkpoint["state"])
    assert state.contact_sliding is None
    new = RunFile(run_file).state(d.checkpoint["state"])
    p_old, p_new = (gs.Packing.from_state(s, SCENE.model) for s in (state, new))
    assert np.array_equal(p_old.forces(), p_new.forces())
    probes = schema.event_probes(d.probes, 0)
    assert probes and all(pr.role == "root" and np.isnan(pr.gap2) for pr in probes)


def test_every_writer_and_reader_takes_the_names_from_the_schema():
    """The timing columns and the tables' paths are listed in one module."""
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    literals = ('"t_shear", ' + '"t_relax"', '"events/' + 'probes"')  # split: this file is searched too
    spelled = [
        str(p.relative_to(root))
        for p in [*(root / "python").rglob("*.py"), *(root / "tests").rglob("*.py")]
        if any(text in p.read_text() for text in literals)
    ]
    assert spelled == ["python/granstab/schema.py"], spelled
