"""Speed against accuracy: the knobs are measured by `granstab tradeoffs`
(granstab.tradeoffs, docs/tradeoffs.md); this prints its settings table for
a scene, then the one trade that has no accuracy side, the Verlet skin
(cost per step of moving dynamics and contact-list rebuilds; results do not
depend on it).

    python benchmarks/bench_tradeoffs.py [--n 64] [--quick] [--out DIR]
"""

from __future__ import annotations

import dataclasses
import tempfile
import time

import numpy as np
from threadpoolctl import threadpool_limits

import granstab as gs
from common import parser
from granstab.tradeoffs import FULL, QUICK, measure, settings_table


def skins(base: gs.Packing) -> str:
    rng = np.random.default_rng(1)
    v = 2e-2 * rng.standard_normal((base.n, 2))
    default = base.skin
    lines = [
        "Verlet skin, Newtonian dynamics with moving particles (2000 steps)",
        f"{'skin':>6} {'ns/particle-step':>17} {'rebuilds':>9} {f'max |dx| vs skin {default:g}':>21}",
    ]
    ref = None
    for skin in (default, 0.05, 0.1, 0.4):
        p = gs.Packing(
            base.positions, base.radii, base.box_side, base.gamma, base.model, contacts=base.contacts, skin=skin
        )
        p.set_velocities(v)
        b0 = p._core.rebuilds
        t = time.perf_counter()
        p.run(2000)
        t = time.perf_counter() - t
        ref = p.positions if ref is None else ref
        lines.append(
            f"{skin:>6.2f} {1e9 * t / 2000 / p.n:>17.1f} {p._core.rebuilds - b0:>9d} "
            f"{np.abs(p.positions - ref).max():>21.1e}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = parser(__doc__)
    ap.add_argument("--n", type=int, default=None, help="disks (default: the plan's)")
    ap.add_argument("--quick", action="store_true", help="the quick plan")
    ap.add_argument("--out", default=None, help="where the report's run files go (default: a temporary directory)")
    args = ap.parse_args(argv)
    plan = QUICK if args.quick else FULL
    plan = plan if args.n is None else dataclasses.replace(plan, n=args.n)
    with threadpool_limits(limits=1, user_api="blas"), tempfile.TemporaryDirectory() as tmp:
        report = measure(plan, args.out or tmp)
    print(settings_table(report) + "\n")
    base = gs.random_packing(plan.n, phi=0.88, seed=2)
    print(skins(base))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
