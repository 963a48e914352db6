"""Write tests/reference/results.npz: results of a small AQS run and of a
kicked Newtonian trajectory, made with an earlier build of granstab.

tests/test_reference.py recomputes them and asserts bit-identity, so a
refactor that changes no physics changes none of these numbers. Regenerate
(python tests/reference/make_reference.py) only for a change that alters
results on purpose, and say why in the commit message.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import tempfile

import numpy as np

HERE = pathlib.Path(__file__).parent
# A frictional scene in which complex pairs are born and bracketed within 80 steps (seed 4: 29 events, 322 probes).
AQS_ARGS = ["--n", "24", "--phi", "0.86", "--mu", "10", "--seed", "4", "--dgamma", "2e-4", "--gamma-max", "1.6e-2"]


def aqs_results(workdir: pathlib.Path) -> dict[str, np.ndarray]:
    """Every non-timing column of the run file, and the final state."""
    from granstab.schema import TABLES, TIMING_COLUMNS
    from granstab.storage import RunFile

    out = workdir / "run.h5"
    cmd = [sys.executable, "-m", "granstab.cli", "aqs", "--out", str(out), *AQS_ARGS, "--no-progress"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    run = RunFile(str(out))
    data = run.read()
    results = {}
    for group in TABLES:
        for column, values in data[group].items():
            if column not in TIMING_COLUMNS:
                results[f"aqs/{group}/{column}"] = np.asarray(values, dtype=values.dtype.str)  # without h5py's metadata
    final = run.state(data["checkpoint"]["state"]).as_arrays()
    for key in ("positions", "angles", "contact_i", "contact_j", "contact_tau"):
        results[f"aqs/final/{key}"] = np.asarray(final[key])
    return results


def trajectory_results() -> dict[str, np.ndarray]:
    """Newtonian dynamics after a kick along the dominant complex pair."""
    import granstab as gs
    from granstab import dynamics

    p = gs.random_packing(32, phi=0.88, seed=3, model=gs.Model(mu=10.0))
    for _ in range(30):
        p.shear(2e-4)
        p.relax("fire", tol=1e-13)
    dynamics.kick(p, dynamics.kick_direction(p, mode="pair-swapped"), 1e-8)  # the default before 0.2
    trj = dynamics.follow(p, 50.0, record_every=5.0)
    results = {f"dynamics/{name}": np.asarray(getattr(trj, name)) for name in ("t", "msd", "asd", "shear_stress")}
    results["dynamics/positions"] = p.positions
    results["dynamics/angles"] = p.angles
    k = p.stiffness_matrix()
    results["dynamics/K_data"], results["dynamics/K_indices"] = k.data, k.indices
    return results


def compute() -> dict[str, np.ndarray]:
    with tempfile.TemporaryDirectory() as tmp:
        return {**aqs_results(pathlib.Path(tmp)), **trajectory_results()}


if __name__ == "__main__":
    np.savez_compressed(HERE / "results.npz", **compute())
    print(f"wrote {HERE / 'results.npz'}")
