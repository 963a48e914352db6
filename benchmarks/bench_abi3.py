"""The cost of PyO3's limited API (abi3): the same calls from Python on the
abi3 wheel and on a wheel built for one CPython version, in one run.

    maturin build --release -o dist                            # the abi3 wheel (Cargo.toml: abi3-py311)
    # a version-specific wheel: drop "abi3-py311" from pyo3's features in Cargo.toml, then
    maturin build --release -o /tmp/full -i python
    python benchmarks/bench_abi3.py dist/granstab-*-abi3-*.whl /tmp/full/granstab-*-cp311-cp311-*.whl

Each wheel is unpacked into a temporary directory and timed in its own
subprocess; the two alternate `--rounds` times and each call's best time per
wheel counts (the machine is shared and noisy: read the ratios). Timed:
Packing.trial_forces(0) (a full force pass, its array back to Python;
forces() returns the stored forces),
stiffness_matrix() (K assembled and handed to scipy), at a small N where
the per-call cost of the binding weighs most and at a larger one.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import zipfile

TIMER = r"""
import json, sys, time
import numpy as np
import granstab as gs

out = {"core": gs._core.__file__}
for n in SIZES:
    p = gs.random_packing(n, phi=0.88, seed=1, model=gs.Model(mu=0.5))
    p.shear(1e-3)
    p.relax("fire", tol=1e-10)
    dq = np.zeros((n, 3))
    trial = lambda: p.trial_forces(dq)
    for name, call, repeats in (("trial_forces", trial, 2000 if n < 1000 else 200),
                                ("stiffness_matrix", p.stiffness_matrix, 200 if n < 1000 else 20)):
        best = float("inf")
        for _ in range(5):
            t = time.perf_counter()
            for _ in range(repeats):
                call()
            best = min(best, (time.perf_counter() - t) / repeats)
        out[f"{name} N={n}"] = best
print(json.dumps(out))
"""


def unpack(wheel: str, into: str) -> str:
    with zipfile.ZipFile(wheel) as z:
        z.extractall(into)
    return into


def time_wheel(path: str, sizes: list[int]) -> dict:
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    code = f"SIZES = {sizes!r}\n" + TIMER
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("abi3", help="the abi3 wheel")
    ap.add_argument("full", help="a wheel built for this CPython (no abi3)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 2000])
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        dirs = {k: unpack(w, os.path.join(tmp, k)) for k, w in (("abi3", args.abi3), ("full", args.full))}
        rounds: dict = {"abi3": {}, "full": {}}  # kind -> call -> the best time of each round
        for _ in range(args.rounds):
            for kind, d in dirs.items():
                got = time_wheel(d, args.sizes)
                print(f"# {kind}: {os.path.basename(got.pop('core'))}", file=sys.stderr)
                for k, v in got.items():
                    rounds[kind].setdefault(k, []).append(v)
    print(f"{'call':<26} {'abi3 (us)':>10} {'full (us)':>10} {'abi3/full':>9}   per-round range abi3 | full (us)")
    for k, a_all in rounds["abi3"].items():
        a, f_all = min(a_all), rounds["full"][k]
        f = min(f_all)
        spread = f"{min(a_all) * 1e6:.1f}-{max(a_all) * 1e6:.1f} | {min(f_all) * 1e6:.1f}-{max(f_all) * 1e6:.1f}"
        print(f"{k:<26} {a * 1e6:10.2f} {f * 1e6:10.2f} {a / f:9.3f}   {spread}")


if __name__ == "__main__":
    main()
