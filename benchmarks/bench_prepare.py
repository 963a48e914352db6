"""Cost of a preparation, `granstab.random_packing(N, phi=0.86, seed=0)`, its
starts (start="compressed", the default: random positions at DILUTE_PHI,
relaxed, compressed to phi; "uniform": random positions at phi) and
finishers (finish="auto", the default: "late-newton" from NEWTON_MIN_N disks on,
else "relax"; "relax": FIRE all the way to 5e-14; "newton" and
"late-newton": FIRE to NEWTON_SWITCH_TOL or LATE_SWITCH_TOL, then Newton on
the energy) side by side, in one run:

    python benchmarks/bench_prepare.py                          # N = 1e3 .. 2e4, all four
    python benchmarks/bench_prepare.py --starts compressed --methods auto --seeds 0 1 2   # the default
    python benchmarks/bench_prepare.py --sizes 100000 --starts compressed --methods relax
    python benchmarks/bench_prepare.py --sizes 2000 5000 --seeds 0 1 2
    python benchmarks/bench_prepare.py --sizes 2000 20000 --switch 1e-5 1e-6 1e-7
    python benchmarks/bench_prepare.py --sizes 2000 20000 --threads 1 2

Each case runs what random_packing runs (prepare.initial_packing + prepare.jam)
and reports CPU seconds (time.process_time: other jobs of a shared machine
do not count; with --threads 2 the wall clock is what a second thread buys,
and both are printed), per particle, FIRE iterations, Newton steps and
factorizations, the final max|f|, the energy per particle (the methods may
end in different minima of the same landscape: the energy says whether they
do) and the check of the result (prepare.jam's, granstab.jamming.check_minimum: the
backbone's K positive definite, every backbone disk with >= 3 backbone
contacts, the rattlers free of force). The rows are also written to benchmarks/results/
(git-ignored) as JSON. Machines here are shared: read the ratios of one run.
"""

from __future__ import annotations

import json
import os
import time

import granstab as gs
from common import parser
from granstab import prepare

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
PHI, TOL = 0.86, 5e-14


def case(n: int, seed: int, start: str, finish: str, switch: float, threads: int) -> dict:
    prepare.NEWTON_SWITCHES = {**prepare.NEWTON_SWITCHES, "newton": switch}
    cpu, wall = time.process_time(), time.perf_counter()
    p = prepare.initial_packing(n, PHI, seed, (0.5, 0.7), gs.Model(), threads=threads, start=start)
    rep = prepare.jam(p, tol=TOL, finish=finish)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    return dict(
        n=n,
        seed=seed,
        start=start,
        finish=finish,
        switch=prepare.NEWTON_SWITCHES.get(prepare.finish_method(n, "fire", finish)),
        threads=threads,
        cpu_s=cpu,
        wall_s=wall,
        ms_per_particle=1e3 * cpu / n,
        fire_iterations=rep.relax_iterations,
        newton_steps=rep.newton_steps,
        factorizations=rep.factorizations,
        hand_overs=len(rep.newton),
        max_force=rep.max_force,
        energy_per_particle=p.potential_energy() / n,
        minimum=rep.minimum == "",
    )


def main() -> None:
    ap = parser(__doc__, sizes=[1000, 2000, 5000, 20000])
    ap.add_argument("--starts", nargs="+", default=list(gs.packing.START_METHODS), choices=gs.packing.START_METHODS)
    ap.add_argument("--methods", nargs="+", default=list(gs.packing.FINISH_METHODS), choices=gs.packing.FINISH_METHODS)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--switch", type=float, nargs="+", default=[prepare.NEWTON_SWITCH_TOL])
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    args = ap.parse_args()
    print(f"# load average at start: {os.getloadavg()}", flush=True)
    header = (
        f"{'N':>7} {'seed':>4} {'start':>10} {'finish':>11} {'switch':>7} {'thr':>3} {'cpu s':>8} {'wall s':>8} "
        f"{'ms/part':>8} {'FIRE it':>8} {'Newton':>6} {'fact':>4} {'hand':>4} {'max|f|':>8} {'E/N':>14} {'min':>3}"
    )
    print(header, flush=True)
    rows = []
    cases = [
        (n, seed, start, finish, switch, threads)
        for n in args.sizes
        for seed in args.seeds
        for start in args.starts
        for finish in args.methods
        for switch in (args.switch if finish == "newton" else [prepare.NEWTON_SWITCH_TOL])
        for threads in args.threads
    ]
    for c in cases:
        r = case(*c)
        rows.append(r)
        sw = f"{r['switch']:.0e}" if r["switch"] else "-"
        print(
            f"{r['n']:>7} {r['seed']:>4} {r['start']:>10} {r['finish']:>11} {sw:>7} {r['threads']:>3} "
            f"{r['cpu_s']:>8.2f} {r['wall_s']:>8.2f} {r['ms_per_particle']:>8.3f} {r['fire_iterations']:>8} "
            f"{r['newton_steps']:>6} {r['factorizations']:>4} {r['hand_overs']:>4} {r['max_force']:>8.1e} "
            f"{r['energy_per_particle']:>14.10e} {'yes' if r['minimum'] else 'NO':>3}",
            flush=True,
        )
    print(f"# load average at end: {os.getloadavg()}")
    os.makedirs(RESULTS, exist_ok=True)
    path = os.path.join(RESULTS, f"prepare_{int(time.time())}.json")
    with open(path, "w") as fh:
        json.dump(rows, fh, indent=1)
    print(f"# rows written to {os.path.relpath(path)}")


if __name__ == "__main__":
    main()
