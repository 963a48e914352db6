"""The cost of an AQS step against one dense eigenvalue solve of its D.

    python benchmarks/bench_step.py [--n 500 --phi 0.86 --mu 10 --seed 0 --dgamma 1e-4 --gamma-max 0.003]
                                    [--relax tangent fire] [--peer-every 5] [--late-from 0.003]
                                    [--start-from RUN.h5]

Runs what `granstab aqs --n N --mu MU --phi PHI --seed SEED --dgamma DG
--gamma-max G --bracket-workers 1` runs (granstab.aqs.AQSRun with the default Protocol but for
the relaxation, which is swept), one BLAS thread, and splits the CPU seconds
of every step into relaxation (shear + relax), census and bracketing. The
peer is `scipy.linalg.eigvals` of the dense D of the same state, timed in the
same run every `--peer-every` steps (CPU seconds; wall times on this shared
machine move by 2-10x with the other jobs). Then, for the runs side by side:
pairs per step, events, probes per event, the exponent statistics, and the
agreement of gamma_c with the first run's (same kind, nearest gamma_c).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections import defaultdict

import numpy as np
import scipy.linalg as sla
from threadpoolctl import threadpool_limits

import granstab as gs
import granstab.aqs.run as aqs_module
from common import aqs_scene_options, parser
from granstab.aqs import AQSRun, Protocol, Scene
from granstab.storage import RunFile


class PhaseClock:
    """CPU seconds of the phases of each step, by wrapping the functions AQSRun calls."""

    def __init__(self, peer_every: int):
        self.seconds: dict[int, dict] = defaultdict(lambda: defaultdict(float))
        self.peer: dict[int, float] = {}
        self.step = 0
        self.peer_every = peer_every
        self._orig = {name: getattr(aqs_module, name) for name in ("step", "step_census", "submit_events")}

    def _timed(self, phase, fn):
        def wrapper(*args, **kw):
            t = time.process_time()
            try:
                return fn(*args, **kw)
            finally:
                self.seconds[self.step][phase] += time.process_time() - t

        return wrapper

    def __enter__(self):
        orig_step, orig_census = self._orig["step"], self._orig["step_census"]

        def step(*args, **kw):
            self.step += 1
            return self._timed("relax", orig_step)(*args, **kw)

        def census(p, *args, **kw):
            out = self._timed("census", orig_census)(p, *args, **kw)
            if self.step % self.peer_every == 0 and self.step not in self.peer:
                dense = gs.spectrum.StabilityProblem.of(p).A.toarray()
                t = time.process_time()
                sla.eigvals(dense, check_finite=False, overwrite_a=True)
                self.peer[self.step] = time.process_time() - t
            return out

        aqs_module.step, aqs_module.step_census = step, census
        aqs_module.submit_events = self._timed("bracket", self._orig["submit_events"])
        return self

    def __exit__(self, *exc):
        for name, fn in self._orig.items():
            setattr(aqs_module, name, fn)


def run(args, relax: str, out_dir: str) -> dict:
    scene = Scene(n=args.n, phi=args.phi, seed=args.seed, model=gs.Model(mu=args.mu))
    # one process (its CPU seconds are the measure; bench_workers.py measures worker processes)
    proto = Protocol(dgamma=args.dgamma, gamma_max=args.gamma_max, relax=relax, bracket_workers=1)
    path = os.path.join(out_dir, f"{relax}.h5")
    if os.path.exists(path):
        os.remove(path)
    start = None
    if args.start_from:  # the last checkpoint of a run file (e.g. `granstab aqs ... --no-bracket` to a late strain)
        start = gs.Packing.from_state(RunFile(args.start_from).checkpoint_state()[1], scene.model)
    with PhaseClock(args.peer_every) as clock:
        t = time.process_time()
        data = AQSRun(path, scene, proto, progress=False, packing=start).run()
        total = time.process_time() - t
    steps = sorted(s for s in clock.seconds if s >= 1)
    split = {ph: np.array([clock.seconds[s][ph] for s in steps]) for ph in ("relax", "census", "bracket")}
    return dict(relax=relax, data=data, split=split, steps=steps, peer=clock.peer, total=total)


def exponents(events) -> str:
    out = []
    for side in ("complex", "real"):
        x = np.asarray(events[f"x_{side}"], float)
        x = x[np.isfinite(x)]
        out.append(
            f"{side} median {np.median(x):.4f}, {100 * np.mean(np.abs(x - 0.5) < 0.1):.1f} % within 0.1 (n = {x.size})"
            if x.size
            else f"{side}: none"
        )
    return "; ".join(out)


def agreement(ref_events, events, precision: float) -> str:
    """Share of events whose gamma_c lies within `precision` of an event of the same kind in the reference run."""
    near = []
    for kind, g in zip(events["kind"], events["gamma_c"]):
        same = np.asarray(ref_events["gamma_c"])[np.asarray(ref_events["kind"]) == kind]
        near.append(np.min(np.abs(same - g)) if same.size else np.inf)
    near = np.asarray(near)
    return f"{100 * np.mean(near <= precision):.1f} % within {precision:g}, median |difference| {np.median(near):.1e}"


def main():
    ap = parser(__doc__)
    aqs_scene_options(ap, gamma_max=0.003)
    ap.add_argument("--relax", nargs="+", default=["tangent", "fire"])
    ap.add_argument("--peer-every", type=int, default=5)
    ap.add_argument("--out-dir", help="keep the run files here (default: a temporary directory)")
    ap.add_argument("--late-from", type=float, default=0.0, help="also the split of the steps past this strain")
    ap.add_argument(
        "--start-from", help="start from the last checkpoint state of this run file (gamma-max is counted from it)"
    )
    args = ap.parse_args()
    print(f"# load average before: {os.getloadavg()}")
    with threadpool_limits(1), tempfile.TemporaryDirectory() as tmp:
        out = args.out_dir or tmp
        os.makedirs(out, exist_ok=True)
        runs = [run(args, relax, out) for relax in args.relax]
    print(f"# load average after: {os.getloadavg()}")
    print(
        f"\nN = {args.n}, phi = {args.phi}, mu = {args.mu}, seed = {args.seed}, dgamma = {args.dgamma}, gamma_max = {args.gamma_max}"
    )
    windows = [("all steps", 0.0)] + (
        [(f"steps ending above gamma = {args.late_from:g}", args.late_from)] if args.late_from else []
    )
    for title, g0 in windows:
        first = int(round(g0 / args.dgamma)) + 1  # step s ends at gamma = s dgamma
        split_table(runs, first, title)
    print()
    compare(runs)


def split_table(runs, first: int, title: str) -> None:
    """Mean CPU seconds per step of steps >= first, against the peer measured on those steps."""
    peers = [v for r in runs for s_, v in r["peer"].items() if s_ >= first]
    if not peers:
        print(f"{title}: no peer measurement")
        return
    peer = float(np.mean(peers))
    print(f"\n{title}: peer scipy.linalg.eigvals of the dense D, mean of {len(peers)} states: {peer:.3f} CPU s")
    print(
        "relax     steps  relax s  census s  bracket s  step s  step / eigvals  census / eigvals  events  probes/event  total CPU s"
    )
    for r in runs:
        keep = np.array([s_ >= first for s_ in r["steps"]])
        sp_ = {k: v[keep] for k, v in r["split"].items()}
        step_s = sum(v.mean() for v in sp_.values())
        ev = r["data"]["events"]
        late = np.asarray(ev["step"]) >= first
        probes = np.asarray(ev["probes"])[late]
        print(
            f"{r['relax']:8s} {int(keep.sum()):6d} {sp_['relax'].mean():8.3f} {sp_['census'].mean():9.3f} {sp_['bracket'].mean():10.3f}"
            f" {step_s:7.3f} {step_s / peer:15.2f} {sp_['census'].mean() / peer:17.2f} {int(late.sum()):7d}"
            f" {probes.mean() if probes.size else 0:13.2f} {r['total']:12.1f}"
        )


def compare(runs) -> None:
    ref = runs[-1]
    for r in runs:
        ev = r["data"]["events"]
        print(f"{r['relax']}: {exponents(ev)}")
        if r is not ref:
            same = np.array_equal(r["data"]["records"]["n_pairs"], ref["data"]["records"]["n_pairs"])
            print(
                f"  against {ref['relax']}: pairs per step identical: {same}; gamma_c: {agreement(ref['data']['events'], ev, 1e-9)}"
            )


if __name__ == "__main__":
    main()
