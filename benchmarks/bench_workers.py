"""Wall time of an AQS step with its events bracketed in worker processes.

    python benchmarks/bench_workers.py [--n 500 --phi 0.86 --mu 10 --seed 0 --dgamma 1e-4 --gamma-max 0.001]
                                       [--workers 1 2]

Runs what `granstab aqs ... --bracket-workers W` runs for each W, one after
the other in this process (one BLAS thread everywhere), and prints the wall
seconds per step, the CPU seconds of this process and of its worker
processes, and the wall ratio to W = 1 and to one dense `scipy.linalg.eigvals`
of D at the run's last state (timed here, wall and CPU). With W > 1 the next
step's relaxation and census overlap the bracketing of the step before, so
the wall time per step falls towards max(census, bracketing / W) where the
cores are free; on a loaded machine the ratio says nothing (the load average
is printed). Every run must give the same events: checked.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time

import numpy as np
import scipy.linalg as sla
from threadpoolctl import threadpool_limits

import granstab as gs
from common import aqs_scene_options, parser
from granstab.aqs import AQSRun, Protocol, Scene
from granstab.storage import RunFile


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def one_run(args, workers: int, path: str) -> dict:
    scene = Scene(n=args.n, phi=args.phi, seed=args.seed, model=gs.Model(mu=args.mu))
    proto = Protocol(dgamma=args.dgamma, gamma_max=args.gamma_max, bracket_workers=workers)
    wall, cpu, kids = time.perf_counter(), time.process_time(), children_cpu()
    data = AQSRun(path, scene, proto, progress=False).run()
    return dict(
        workers=workers,
        data=data,
        wall=time.perf_counter() - wall,
        cpu=time.process_time() - cpu,
        children=children_cpu() - kids,
        steps=proto.steps,
    )


def main():
    ap = parser(__doc__)
    aqs_scene_options(ap, gamma_max=0.001)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    print(f"# load average before: {os.getloadavg()}, {os.cpu_count()} cores")
    with threadpool_limits(1), tempfile.TemporaryDirectory() as tmp:
        runs = [one_run(args, w, os.path.join(tmp, f"w{w}.h5")) for w in args.workers]
        _, state = RunFile(os.path.join(tmp, f"w{args.workers[0]}.h5")).checkpoint_state()
        last = gs.Packing.from_state(state, gs.Model(mu=args.mu))
        dense = gs.spectrum.StabilityProblem.of(last).A.toarray()
        wall, cpu = time.perf_counter(), time.process_time()
        sla.eigvals(dense, check_finite=False, overwrite_a=True)
        peer_wall, peer_cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"# load average after: {os.getloadavg()}")
    print(f"peer: scipy.linalg.eigvals of the last state's dense D: {peer_wall:.3f} s wall, {peer_cpu:.3f} s CPU")
    print("workers  steps  events  wall s/step  CPU s/step (run + workers)  wall / W=1  wall per step / eigvals")
    base = runs[0]["wall"]
    for r in runs:
        print(
            f"{r['workers']:7d} {r['steps']:6d} {len(r['data'].events['kind']):7d} {r['wall'] / r['steps']:12.3f}"
            f" {(r['cpu'] + r['children']) / r['steps']:12.3f} ({r['cpu'] / r['steps']:.3f} + {r['children'] / r['steps']:.3f})"
            f" {r['wall'] / base:10.2f} {r['wall'] / r['steps'] / peer_wall:22.2f}"
        )
    ref = runs[0]["data"]
    for r in runs[1:]:
        same = all(
            np.array_equal(np.asarray(ref.events[c]), np.asarray(r["data"].events[c]), equal_nan=True)
            for c in ("gamma_lo", "gamma_hi", "x_complex", "x_real", "probes")
        )
        print(f"workers {r['workers']}: events identical to workers {runs[0]['workers']}: {same}")


if __name__ == "__main__":
    main()
