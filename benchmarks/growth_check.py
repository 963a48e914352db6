"""Measured growth of kicked complex modes against Im sqrt(lambda), on states
saved by an AQS run (`granstab aqs`).

    python benchmarks/growth_check.py RUN.h5 [--state NAME] [--pairs 2]

For the `--pairs` pairs of D with the largest omega_i at that state: kick
along the pair (docs/physics.md §6) with the largest amplitude whose linear horizon
(granstab.dynamics.linear_horizon) exceeds `--efolds` e-foldings, follow
Newtonian dynamics over that time and fit omega_i, omega_r from M(t).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from granstab import dynamics, spectrum
from granstab.analysis import fit_growth
from granstab.model import Model
from granstab.packing import Packing
from granstab.storage import RunFile


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run")
    ap.add_argument("--state", default=None, help="state name (default: the last checkpoint)")
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--efolds", type=float, default=6.0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rf = RunFile(args.run)
    data = rf.read()
    name = args.state or data["checkpoint"]["state"]
    p0 = Packing.from_state(rf.state(name), Model.from_attrs(data["scene"]))
    s = spectrum.dense_spectrum(p0)
    pairs = s.pairs
    order = np.argsort(-s.growth_rates)[: args.pairs]
    k, m = p0.stiffness_matrix(), spectrum.mass_vector(p0)
    print(
        f"# {args.run} state {name}: N = {p0.n}, mu = {p0.model.mu}, gamma = {p0.gamma:.6g}, "
        f"{pairs.size} pairs, max|f| = {p0.max_force():.1e}"
    )
    rows = []
    for idx in order:
        lam = pairs[idx]
        u = spectrum.eigenvector(k, m, lam).right
        predicted = float(np.sqrt(complex(lam)).imag)
        want = args.efolds / predicted
        amp = 1e-8
        while amp > 1e-13:
            h = dynamics.linear_horizon(p0, lam, u, amp)
            if h.t >= want:
                break
            amp /= 3.0
        total = min(want, h.t)
        p = p0.copy()
        dynamics.kick(p, dynamics.kick_direction(p, lam, u), amp)
        period = np.pi / np.sqrt(complex(lam)).real
        t0 = time.perf_counter()
        tr = dynamics.follow(p, total, record_every=period / 16)
        wall = time.perf_counter() - t0
        fit = fit_growth(tr.t, tr.msd, power=2)
        err = fit.omega_i / predicted - 1.0
        row = {
            "lam": [lam.real, lam.imag],
            "predicted": predicted,
            "measured": fit.omega_i,
            "measured_err": fit.omega_i_err,
            "relative_error": err,
            "omega_r": fit.omega_r,
            "omega_r_predicted": float(np.sqrt(complex(lam)).real),
            "amplitude": amp,
            "time": total,
            "horizon": h.t,
            "wall_s": wall,
            "window": list(fit.window),
        }
        rows.append(row)
        print(
            f"  lambda = {lam.real:.6f} + {lam.imag:.3e} i: Im sqrt(lambda) = {predicted:.6e}, measured "
            f"{fit.omega_i:.6e} +- {fit.omega_i_err:.1e} ({100 * err:+.3f} %), omega_r {fit.omega_r:.6f} vs "
            f"{row['omega_r_predicted']:.6f}; kick {amp:.1e}, followed {total:.4g} time units "
            f"(linear horizon {h.t:.4g}) in {wall:.1f} s",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
