"""Event bracketing on the recorded events of a real AQS run: probes and
seconds per event, and the square-root exponents fitted from the probes, for

  previous   the scheme of earlier versions: dyadic bisection, each probe one
             sub-step from the bracket's lower end, the pair taken as the
             two eigenvalues nearest the shift (today's probe with a block
             of 2, 8 iterations to 1e-10), fits on all probes about the
             bracket's midpoint;
  bisect     bisection on the new probes (one sub-step from the state before
             the step), no fit probes;
  brent      the Brent-Dekker root-find on the same probes plus the fit
             probes (granstab.bracketing.bracket_events, the default);

all three in the same run on the same steps, plus `brent` with 2 worker
threads, and whether threads overlap the relaxation and SuperLU at all.
Compare CPU seconds between the one-thread methods (the load of other jobs
on a shared machine changes wall times by 2x from one step to the next);
the gain of worker threads shows in wall time only.

    python benchmarks/bench_bracketing.py                      # N = 500, mu = 10, a no-bracket run to 0.003, 2 steps
    python benchmarks/bench_bracketing.py --run my_run.h5 --steps 20 21 22
    python benchmarks/bench_bracketing.py --gamma-max 0.004 --max-steps 6 --workers 1 2

The run (bracketing off, a checkpoint state at every step) is cached in
benchmarks/results/. Each step is rebuilt from its checkpoint, replayed and
checked against the recorded stress; its events are found again by the
census before and after it. One BLAS thread throughout.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time

import numpy as np
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from common import parser
from granstab.aqs import AQSRun, Protocol, Scene, step_census
from granstab.bracketing import EVENT_BIRTH, EVENT_DEATH, bracket_events, probe_pair, summarize_event
from granstab.linalg import superlu
from granstab.model import Model
from granstab.newton import mass_diagonal
from granstab.packing import Packing
from granstab.square_root_law import fit_square_root
from granstab.storage import RunFile
from granstab.tracking import PairTracker

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
PRECISION = 1e-9


def recorded_run(args) -> str:
    path = args.run or os.path.join(RESULTS, f"bracketing_run_{args.n}_{args.mu:g}_{args.gamma_max:g}.h5")
    if not os.path.exists(path) or not RunFile(path).read()["checkpoint"].get("finished"):
        os.makedirs(RESULTS, exist_ok=True)
        t = time.perf_counter()
        scene = Scene(n=args.n, phi=0.86, seed=0, model=Model(mu=args.mu))
        proto = Protocol(dgamma=args.dgamma, gamma_max=args.gamma_max, bracket=False, checkpoint_seconds=1e-9)
        AQSRun(path, scene, proto, progress=False).run()
        print(f"# recorded {path} in {time.perf_counter() - t:.0f} s")
    return path


def step_events(rf, data, step: int, relax):
    """(before, after, events) of a recorded step, events as bracket_events takes them."""
    before = Packing.from_state(rf.state(f"checkpoint_{step - 1:08d}"), Model.from_attrs(data["scene"]))
    after = before.copy()
    after.shear(float(data["protocol"]["dgamma"]))
    relax(after)
    if after.shear_stress() != data["records"]["sigma_xy"][step]:
        raise RuntimeError(f"step {step}: the replayed state differs from the recorded one")
    proto = Protocol(dgamma=1e-4, gamma_max=1.0)
    c0, c1 = step_census(before, proto), step_census(after, proto)
    tr = PairTracker(float(data["protocol"]["min_overlap"]))
    tr.apply(tr.match(c0.pairs, c0.vectors), c0.pairs, c0.vectors, [0.0] * c0.pairs.size)
    m = tr.match(c1.pairs, c1.vectors)
    events = [(c1.pairs[i], c1.vectors[i], True) for i in m.born] + [(t.lam, t.vector, False) for t in m.died]
    return before, after, events


def previous_scheme(before, gamma_after, relax, lam, u, birth):
    """Dyadic bisection, each probe one sub-step from the bracket's lower
    end, the pair followed from the previous probe (earlier versions)."""
    states, ref = {}, {"lam": complex(lam), "u": u}

    def evaluate(left, gamma):
        q = states.get(gamma)
        if q is None:
            q = left.copy()
            q.shear(gamma - left.gamma)
            relax(q)
            states[gamma] = q
        pr, v = probe_pair(q, ref["lam"], ref["u"])
        ref["lam"], ref["u"] = pr.lam, v
        return pr, v, q

    lo, hi, probes, _ = previous_bisection(before.gamma, gamma_after, before, evaluate, birth, PRECISION)
    return lo, hi, probes


def previous_bisection(lo: float, hi: float, left, evaluate, birth: bool, precision: float):
    """Bisect (lo, hi] for the strain where a pair appears (birth) or
    disappears (death). evaluate(left, gamma) -> (Probe, vector, state) probes
    the system at gamma starting from the state `left` at the bracket's lower
    end. Returns (lo, hi, probes, state at hi). The path-dependent scheme of
    earlier versions, this benchmark's reference (granstab.rootfind.find_event
    is the one the package uses)."""
    probes, state_hi = [], None
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        pr, vec, state = evaluate(left, mid)
        probes.append(pr)
        if pr.complex_ == birth:  # the event is at or before mid
            hi, state_hi = mid, state
        else:
            lo, left = mid, state
    return lo, hi, probes, (state_hi if state_hi is not None else left)


def previous_fits(lo, hi, probes):
    """The fits of earlier versions: every probe, gamma_c the bracket's midpoint."""
    gc = 0.5 * (lo + hi)
    out = {}
    for side in (True, False):
        ps = [p for p in probes if p.complex_ == side]
        f = fit_square_root([p.gamma for p in ps], [p.delta for p in ps], gc, min_distance=2 * (hi - lo))
        out["complex" if side else "real"] = f.exponent if f else math.nan
    return out


def bench_step(before, after, events, relax, workers):
    """{method: (wall s, cpu s, [(lo, hi, probes, exponents)])} for one step."""
    rows = {}
    t, c = time.perf_counter(), time.process_time()
    prev = [previous_scheme(before, after.gamma, relax, lam, u, b) for lam, u, b in events]
    rows["previous"] = (
        time.perf_counter() - t,
        time.process_time() - c,
        [(lo, hi, pr, previous_fits(lo, hi, pr)) for lo, hi, pr in prev],
    )
    for name, method, fit, w in [("bisect", "bisect", 0, 1)] + [(f"brent/{w}", "brent", 3, w) for w in workers]:
        t, c = time.perf_counter(), time.process_time()
        res = bracket_events(
            before, after.gamma, PRECISION, relax, events, after=after, workers=w, method=method, fit_probes=fit
        )
        sec, cpu = time.perf_counter() - t, time.process_time() - c
        out = []
        for (lo, hi, pr, _), (_, _, b) in zip(res, events):
            row = summarize_event(EVENT_BIRTH if b else EVENT_DEATH, 0, 0, lo, hi, pr, (before.gamma, after.gamma))
            out.append((lo, hi, pr, {"complex": row.x_complex, "real": row.x_real}))
        rows[name] = (sec, cpu, out)
    return rows


def thread_overlap(p, repeat: int = 4) -> dict:
    """Seconds of `repeat` relaxations (and SuperLU factorizations) in one
    thread against the same work split over two threads."""
    k = p.stiffness_matrix().tocsr()
    live = np.flatnonzero(np.diff(k.indptr) > 0)
    k = (k[live][:, live] - 0.05 * sp.diags(mass_diagonal(p)[live])).tocsc()

    def relax_work(n):
        for _ in range(n):
            q = p.copy()
            q.shear(5e-5)
            q.relax("fire", tol=5e-14)

    def lu_work(n):
        for _ in range(n):
            superlu(k)

    out = {}
    for name, work in (("relax", relax_work), ("superlu", lu_work)):
        t = time.perf_counter()
        work(repeat)
        one = time.perf_counter() - t
        th = [threading.Thread(target=work, args=(repeat // 2,)) for _ in range(2)]
        t = time.perf_counter()
        for x in th:
            x.start()
        for x in th:
            x.join()
        out[name] = (one, time.perf_counter() - t)
    return out


def exponent_stats(x) -> str:
    x = np.asarray([v for v in x if math.isfinite(v)])
    if not x.size:
        return "no fits"
    return f"median {np.median(x):.3f}, {np.mean(np.abs(x - 0.5) < 0.1):4.0%} within 0.1 of 1/2 ({x.size} fits)"


def report(all_rows, n_events):
    """Per method: probes by role, wall and CPU seconds per event (CPU time
    is what the load of other jobs on a shared machine does not change; the
    gain of worker threads shows in wall time only)."""
    print(f"\n# {n_events} events; per event: probes by role, wall s, CPU s (CPU ratio to previous)")
    base = sum(c for _, c, _ in all_rows["previous"]) / n_events
    summary = {}
    for name, steps in all_rows.items():
        wall, cpu = (sum(r[k] for r in steps) / n_events for k in (0, 1))
        evs = [e for _, _, out in steps for e in out]
        roles = {}
        for _, _, probes, _ in evs:
            for p in probes:
                roles[p.role] = roles.get(p.role, 0) + 1
        counts = ", ".join(f"{r} {c / n_events:.1f}" for r, c in sorted(roles.items()))
        print(
            f"  {name:9s} probes {sum(roles.values()) / n_events:5.1f} ({counts})  wall {wall:6.3f} s  "
            f"CPU {cpu:6.3f} s ({cpu / base:.2f} x previous)"
        )
        summary[name] = {
            "wall_per_event": wall,
            "cpu_per_event": cpu,
            "probes_per_event": {r: c / n_events for r, c in roles.items()},
        }
        for side in ("complex", "real"):
            st = exponent_stats([fits[side] for _, _, _, fits in evs])
            print(f"            x_{side:7s} {st}")
            summary[name][f"x_{side}"] = st
    gb = np.array([0.5 * (lo + hi) for _, _, out in all_rows["bisect"] for lo, hi, _, _ in out])
    for name in [k for k in all_rows if k.startswith("brent")] + ["previous"]:
        g = np.array([0.5 * (lo + hi) for _, _, out in all_rows[name] for lo, hi, _, _ in out])
        d = np.abs(g - gb)
        print(
            f"  gamma_c {name} vs bisect: {np.mean(d <= PRECISION):.1%} within {PRECISION:g}, median |diff| "
            f"{np.median(d):.1e}, max {d.max():.1e}"
        )
        summary[name]["gamma_c_within_precision_of_bisect"] = float(np.mean(d <= PRECISION))
    return summary


def main():
    ap = parser(__doc__)
    ap.add_argument("--run", help="a recorded AQS run (bracketing off, a checkpoint at every step)")
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--mu", type=float, default=10.0)
    ap.add_argument("--dgamma", type=float, default=1e-4)
    ap.add_argument("--gamma-max", type=float, default=3e-3)
    ap.add_argument("--steps", type=int, nargs="*", help="steps to bracket (default: the last --max-steps with events)")
    ap.add_argument("--max-steps", type=int, default=2)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    threadpool_limits(1)
    path = recorded_run(args)
    rf = RunFile(path)
    data = rf.read()
    steps = args.steps
    if not steps:
        ev_steps = sorted(set(int(s) for s in data["events"]["step"])) if data["events"] else []
        steps = ev_steps[-args.max_steps :]
    relax = lambda q: q.relax("fire", tol=5e-14)
    all_rows, n_events = {}, 0
    for step in steps:
        before, after, events = step_events(rf, data, step, relax)
        if not events:
            continue
        t = time.perf_counter()
        rows = bench_step(before, after, events, relax, args.workers)
        n_events += len(events)
        for k, v in rows.items():
            all_rows.setdefault(k, []).append(v)
        print(
            f"  step {step} (gamma {after.gamma:.4f}): {len(events)} events, "
            + ", ".join(f"{k} {v[0]:.1f} s ({v[1]:.1f} CPU)" for k, v in rows.items())
            + f" [{time.perf_counter() - t:.0f} s]",
            flush=True,
        )
    summary = report(all_rows, n_events)
    ov = thread_overlap(after)
    print(
        "\n# two threads against one (same work): "
        + ", ".join(f"{k} {one:.2f} s -> {two:.2f} s ({one / two:.2f}x)" for k, (one, two) in ov.items())
    )
    summary["threads"] = ov
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "bench_bracketing.json"), "w") as f:
        json.dump(
            {"run": os.path.basename(path), "steps": steps, "events": n_events, "summary": summary},
            f,
            indent=1,
            default=str,
        )


if __name__ == "__main__":
    main()
