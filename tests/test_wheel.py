"""The one wheel (`maturin build --release -o dist`, as the README's test
command builds it) is tagged for the stable ABI of every CPython >= 3.11,
and installed into a fresh environment it runs: a packing, its forces, K,
the census, a GSD round trip and the command line."""

import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
WHEELS = sorted((ROOT / "dist").glob("granstab-*.whl"))

SMOKE = """
import os, sys, tempfile
import numpy as np
import granstab as gs
from granstab.io import read_gsd, write_gsd

assert os.path.realpath(gs.__file__).startswith(os.path.realpath(sys.prefix)), gs.__file__
assert gs._core.__file__.endswith(".abi3.so"), gs._core.__file__
p = gs.random_packing(32, phi=0.88, seed=1, model=gs.Model(mu=10.0))
p.shear(1e-3)
r = p.relax("fire", tol=1e-12)
assert r.converged and p.max_force() < 1e-12
K = p.stiffness_matrix()
assert K.shape == (96, 96) and np.isfinite(K.data).all()
c = gs.census(p)
assert c.complete and c.eigenvalues.size > 0
path = os.path.join(tempfile.mkdtemp(), "smoke.gsd")
write_gsd(p, path)
assert read_gsd(path)[0].state == p.state
print("smoke ok", gs.__version__)
"""


def _wheel() -> pathlib.Path:
    if not WHEELS:
        if os.environ.get("CI"):
            pytest.fail("CI builds the wheel into dist/ before the tests (README's test command)")
        pytest.skip("no wheel in dist/ (maturin build --release -o dist)")
    assert len(WHEELS) == 1, f"one wheel expected in dist/, found {[w.name for w in WHEELS]}"
    return WHEELS[0]


def test_the_wheel_is_abi3_for_every_python_from_311():
    wheel = _wheel()
    _, version, python, abi, platform = wheel.stem.split("-")
    assert (python, abi) == ("cp311", "abi3") and platform.startswith("manylinux")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        meta = z.read(f"granstab-{version}.dist-info/WHEEL").decode()
    assert "granstab/_core.abi3.so" in names and "granstab/io/gsd.py" in names
    assert f"Tag: cp311-abi3-{platform}" in meta


def test_the_wheel_installs_into_a_fresh_environment_and_runs(tmp_path):
    wheel = _wheel()
    env_dir = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True, timeout=300)
    python = env_dir / "bin" / "python"
    constraints = {"PIP_CONSTRAINT": str(ROOT / "constraints.txt")}
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")} | constraints
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", str(wheel)], env=env, capture_output=True, text=True, timeout=900
    )
    assert install.returncode == 0, install.stderr
    smoke = subprocess.run(
        [str(python), "-c", SMOKE], env=env, capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert smoke.returncode == 0 and "smoke ok" in smoke.stdout, smoke.stderr
    cli = subprocess.run(
        [str(env_dir / "bin" / "granstab"), "run", "--n", "32", "--steps", "2", "--tol", "1e-12"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert cli.returncode == 0 and "sigma_xy" in cli.stdout, cli.stderr
