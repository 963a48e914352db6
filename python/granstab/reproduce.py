"""granstab reproduce: the paper's Figs. 1-12 and a Markdown report from one command.

The pipeline has two halves:

* computation (stages): AQS runs with bracketed events (granstab.aqs), a dense
  N = 10 scan with full eigenvectors (Fig. 2), a fine strain scan across one
  pair's life (Fig. 3), Newtonian and damped dynamics after a kick along the
  dominant pair (Figs. 5-11), and AQS with the three contact laws (Fig. 12).
  Every stage writes its results into the output directory (AQS run files,
  trajectory HDF5 files, scan HDF5 files);
* measurement and drawing: every number of the report and every PNG is made
  from those files only, so `--from-existing` redraws everything (and
  recomputes only what is missing).

Presets: "quick" (N = 10-32, minutes), "full" (the paper's N = 500, mu = 10
and 0.5, long dynamics), and "tiny" (the test suite's, N <= 24, seconds).
Seeds and every parameter are fixed by the preset: the same command gives the
same report numbers (timings aside).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from .model import Model
from .progress import Stages, format_seconds
from .spectrum import census

FULL_TIME_ESTIMATE = "about 2 hours on 2 cores"

HELP = f"""Regenerate the paper's Figs. 1-12 as PNG files plus DIR/report.md (what the
paper shows, what this run measured, the figure embedded). Intermediate data
(AQS run files aqs_*.h5, trajectories traj_*.h5, scans scan_*.h5,
dynamics.h5, laws.h5, spiral.extxyz for OVITO) are written into DIR, so that
--from-existing redraws the figures without recomputing. --quick: small
scenes (N = 10-64), 1-2 minutes (80 s measured on 2 cores shared with other
jobs). Default (full): the paper's N = 500 (mu = 10 and 0.5), 100 AQS steps
each, long Newtonian dynamics: {FULL_TIME_ESTIMATE} (the main scene's AQS run
alone, bracketing ~50 events per step, is about 1 h of it; a --quick run measures
again and writes the estimate into its report). Seeds are fixed: the same
command gives the same numbers. Every stage shows its progress and time left
(stage i/n, with the time left of all stages): a bar on a terminal, a line
every 30 s when the output goes to a file."""


# ============================================================== parameters
@dataclass(frozen=True)
class SceneSpec:
    """One AQS scene and its strain grid."""

    n: int
    phi: float
    seed: int
    mu: float
    dgamma: float
    gamma_max: float
    normal: str = "hertz"
    stiffness: str = "mindlin"
    tangential: str = "smooth"

    def model(self, **changes) -> Model:
        kw = dict(normal=self.normal, tangential=self.tangential, mu=self.mu, tangential_stiffness=self.stiffness)
        kw.update(changes)
        return Model(**kw)

    def label(self) -> str:
        law = (
            ""
            if (self.normal, self.stiffness, self.tangential) == ("hertz", "mindlin", "smooth")
            else f", {self.normal} + {self.stiffness} + {self.tangential}"
        )
        return f"N = {self.n}, phi = {self.phi}, mu = {self.mu:g}, seed = {self.seed}{law}"

    @property
    def steps(self) -> int:
        return int(round(self.gamma_max / self.dgamma))


@dataclass(frozen=True)
class Preset:
    name: str
    main: SceneSpec  # mu = 10: Figs. 3, 4, the dynamics of Figs. 5-11, law 1 of Fig. 12
    second: SceneSpec  # mu = 0.5: Figs. 1, 4
    fig2: SceneSpec  # N = 10, dense eigenvectors
    fig3_points: int = 120  # strain points across the pair's life (Fig. 3)
    kick_amplitude: float = 1e-8  # max |q'| of the kick
    record_every: float = 0.5
    t_long_factor: float = 100.0  # Newtonian run: t_long_factor / omega_i ...
    t_long_min: float = 2000.0  # ... clipped to [t_long_min, t_long_max]
    t_long_max: float = 2e5
    spectra: int = 120  # dense spectra along the Newtonian run (Fig. 8)
    damping_factors: tuple = (0.0, 0.25, 0.5, 0.75, 1.25)  # eta / eta_c (Fig. 11)
    eta_paper: float = 2.2e-2  # the paper's eta0, run as well
    spiral_periods: float = 6.0
    frames_per_period: int = 40
    max_ratio: float = 0.05  # kicked pair: omega_i / omega_r at most this (paper: 6e-5)
    bench_n: int = 0  # > 0: measure per-step costs at this N for the full-run estimate
    laws_follow_factor: float = 40.0
    kicks: int = 3  # kicked states followed for long times (Fig. 7 shows each)
    laws_scene: SceneSpec | None = None  # Fig. 12's scene (default: the main one)

    @property
    def laws(self) -> SceneSpec:
        """Fig. 12: the main scene (or laws_scene) with harmonic normal force and constant k_t."""
        return dataclasses.replace(self.laws_scene or self.main, normal="harmonic", stiffness="constant")

    def record_interval(self, omega_r: float) -> float:
        """Time between records: at most 1/12 of the period pi / omega_r of M's oscillation."""
        return float(min(self.record_every, math.pi / omega_r / 12.0))

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


PRESETS = {
    "tiny": Preset(
        name="tiny",
        main=SceneSpec(n=24, phi=0.86, seed=2, mu=10.0, dgamma=2e-4, gamma_max=6e-3),
        laws_scene=SceneSpec(n=24, phi=0.86, seed=1, mu=10.0, dgamma=2e-4, gamma_max=6e-3),
        second=SceneSpec(n=16, phi=0.86, seed=1, mu=0.5, dgamma=2e-4, gamma_max=6e-3),
        fig2=SceneSpec(n=10, phi=0.86, seed=2, mu=10.0, dgamma=4e-5, gamma_max=5e-3),
        fig3_points=40,
        t_long_factor=40.0,
        t_long_min=1000.0,
        t_long_max=4000.0,
        spectra=30,
        damping_factors=(0.0, 0.5, 1.25),
        spiral_periods=4.0,
        frames_per_period=24,
        laws_follow_factor=25.0,
    ),
    "quick": Preset(
        name="quick",
        main=SceneSpec(n=64, phi=0.86, seed=0, mu=10.0, dgamma=1e-4, gamma_max=1e-2),
        second=SceneSpec(n=64, phi=0.86, seed=0, mu=0.5, dgamma=1e-4, gamma_max=1e-2),
        fig2=SceneSpec(n=10, phi=0.86, seed=2, mu=10.0, dgamma=1e-5, gamma_max=5e-3),
        fig3_points=150,
        t_long_factor=100.0,
        t_long_min=5000.0,
        t_long_max=3e4,
        spectra=120,
        bench_n=500,
    ),
    "full": Preset(
        name="full",
        main=SceneSpec(n=500, phi=0.86, seed=0, mu=10.0, dgamma=1e-4, gamma_max=1e-2),
        second=SceneSpec(n=500, phi=0.86, seed=0, mu=0.5, dgamma=1e-4, gamma_max=1e-2),
        fig2=SceneSpec(n=10, phi=0.86, seed=2, mu=10.0, dgamma=1e-5, gamma_max=5e-3),
        fig3_points=150,
        t_long_factor=200.0,
        t_long_min=2e4,
        t_long_max=2e5,
        spectra=120,
    ),
}

TOL = 5e-14  # equilibrium tolerance of every relaxation (the paper's)
PHASE_RISE = 10.0  # second instability: smoothed M stays above this many times the plateau level
RELAX = "fire"

FILES = {
    "aqs_main": "aqs_main.h5",
    "aqs_second": "aqs_second.h5",
    "scan2": "scan_fig02_n10.h5",
    "scan3": "scan_fig03_pair.h5",
    "dynamics": "dynamics.h5",
    "newton": "traj_newton.h5",
    "laws": "laws.h5",
    "harmonic": "traj_harmonic.h5",
    "spiral_xyz": "spiral.extxyz",
    "bench": "bench.json",
    "manifest": "manifest.json",
    "report": "report.md",
}

FIGURES = {
    1: ("fig01_bifurcation.png", "Birth of a complex pair"),
    2: ("fig02_scalar_products_n10.png", "Scalar products of eigenvectors, N = 10"),
    3: ("fig03_complex_pair.png", "The two colliding modes across their life"),
    4: ("fig04_square_root.png", "Square-root collisions"),
    5: ("fig05_spiral.png", "Spiral trajectories of the kicked mode"),
    6: ("fig06_growth.png", "Exponential growth of M(t) and A(t)"),
    7: ("fig07_long_time.png", "Long-time M, P and sigma_xy"),
    8: ("fig08_spectrum.png", "Spectrum along the trajectory"),
    9: ("fig09_contacts.png", "Contact numbers"),
    10: ("fig10_pressures.png", "Pressure distributions"),
    11: ("fig11_damping.png", "Damping"),
    12: ("fig12_laws.png", "Contact laws"),
}


def damping_file(k: int) -> str:
    return f"traj_damped_{k:02d}.h5"


# ============================================================== BLAS threads
def single_threaded_blas():
    """Context manager: numpy's and scipy's BLAS on one thread inside it
    (threadpoolctl; restored on exit). Dense spectra are then the same bits
    on every run, and a shared 2-core machine does not make BLAS threads spin
    against each other (37-62 s instead of 1.7 s per N = 500 spectrum)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


# ============================================================== small helpers
def _h5():
    import h5py

    return h5py


def _write_state(group, state: dict):
    for k, v in state.items():
        if np.ndim(v) == 0:
            group.attrs[k] = v
        else:
            group.create_dataset(k, data=np.asarray(v))


def _read_state(group) -> dict:
    out = {k: group[k][()] for k in group.keys()}
    for k, v in group.attrs.items():
        out[k] = v.item() if isinstance(v, np.generic) else v
    return out


def _orth(a: np.ndarray) -> np.ndarray:
    q, _ = np.linalg.qr(np.asarray(a, float))
    return q


def _subspace_score(qa: np.ndarray, qb: np.ndarray) -> float:
    """Mean squared cosine of the principal angles of two orthonormal bases (1: same plane)."""
    return float(np.sum((qa.T @ qb) ** 2) / max(qa.shape[1], qb.shape[1]))


def replay(run_path: str, step: int):
    """The packing of an AQS run at `step`, recomputed exactly as AQSRun did
    (each step from a packing rebuilt from the previous state). Returns
    (packing, identical) where identical says sigma_xy and P equal the
    records bit for bit."""
    from .aqs import Scene
    from .storage import RunFile, packing_from_state, packing_state

    rf = RunFile(run_path)
    d = rf.read()
    model = Scene.model_from_attrs(d["scene"])
    pr = d["protocol"]
    p = packing_from_state(rf.read_named_state("initial"), model)
    for _ in range(step):
        before = packing_from_state(packing_state(p), model)
        p = before.copy()
        p.shear(float(pr["dgamma"]))
        p.relax(pr["relax"], tol=float(pr["tol"]))
    rec = d["records"]
    same = bool(p.shear_stress() == rec["sigma_xy"][step] and p.pressure() == rec["pressure"][step])
    return p, same


# ============================================================== stage: AQS
#: threads bracketing the events of a step: the cores there are, up to 2
#: (the results are the same for any number; more contend for memory).
BRACKET_WORKERS = max(1, min(2, os.cpu_count() or 1))


def stage_aqs(spec: SceneSpec, path: str, prog: Stages):
    from .aqs import AQSRun, Protocol, Scene

    scene = Scene(n=spec.n, phi=spec.phi, seed=spec.seed, model=spec.model())
    proto = Protocol(
        dgamma=spec.dgamma,
        gamma_max=spec.gamma_max,
        relax=RELAX,
        tol=TOL,
        spectrum="dense",
        bracket=True,
        checkpoint_seconds=120.0,
        bracket_workers=BRACKET_WORKERS,
    )
    d = AQSRun(path, scene, proto, progress=prog).run()
    ev = d["events"]
    nb = int(np.sum(ev["kind"] == 0)) if ev else 0
    nd = int(np.sum(ev["kind"] == 1)) if ev else 0
    prog.say(
        f"  {os.path.basename(path)}: {spec.label()}, {spec.steps} steps, {nb} births, {nd} deaths, "
        f"largest omega_i {np.max(d['records']['max_omega_i']):.3e}"
    )


# ============================================================== stage: Fig. 2 (N = 10)
def stage_fig2(spec: SceneSpec, path: str, prog: Stages):
    """Dense eigenvectors of D at every strain of an N = 10 AQS scan; a mode
    of the first collision is followed by Hermitian overlap, and its scalar
    products with all other modes are stored."""
    from .prepare import random_packing
    from .spectrum import scalar_product

    p = random_packing(spec.n, phi=spec.phi, seed=spec.seed, model=spec.model())
    p.relax(RELAX, tol=TOL)
    nsteps = spec.steps
    dim = 3 * spec.n
    gam = np.zeros(nsteps + 1)
    lams = np.zeros((nsteps + 1, dim), complex)
    vecs = np.zeros((nsteps + 1, dim, dim), complex)
    thrs = np.zeros(nsteps + 1)
    with prog.bar(nsteps + 1, f"N = {spec.n} scan", unit="strain") as bar:
        for s in range(nsteps + 1):
            if s:
                p.shear(spec.dgamma)
                p.relax(RELAX, tol=TOL)
            c = census(p, method="dense", vectors="all")
            gam[s], lams[s], vecs[s], thrs[s] = p.gamma, c.eigenvalues, c.vectors, c.threshold
            bar.update(1, postfix=f"gamma={p.gamma:.5f}")
    ncx = np.array([np.count_nonzero(l.imag > t) for l, t in zip(lams, thrs)])
    up = np.flatnonzero(np.diff(ncx) > 0)
    if up.size == 0:
        raise ValueError(
            f"Fig. 2: no complex pair is born in the N = {spec.n} scan ({spec.label()}); "
            "choose another seed or a longer strain range"
        )
    sb = int(up[0] + 1)
    # the newborn pair at sb: the Im > 0 eigenvalue least like the pairs of sb - 1
    l_b, v_b = lams[sb], vecs[sb]
    thr = thrs[sb]
    old = [vecs[sb - 1][:, j] for j in np.flatnonzero(lams[sb - 1].imag > thrs[sb - 1])]
    cands = np.flatnonzero(l_b.imag > thr)
    score = [max([abs(np.vdot(o, v_b[:, j])) for o in old], default=0.0) for j in cands]
    jb = int(cands[int(np.argmin(score))])
    qb = _orth(np.column_stack([v_b[:, jb].real, v_b[:, jb].imag]))
    # the two real modes of sb - 1 that span the newborn pair's plane
    prev = lams[sb - 1]
    real = np.flatnonzero(np.abs(prev.imag) <= thrs[sb - 1])
    proj = np.array(
        [np.linalg.norm(qb.T @ vecs[sb - 1][:, j].real) / np.linalg.norm(vecs[sb - 1][:, j].real) for j in real]
    )
    two = real[np.argsort(-proj)[:2]]
    m0 = int(min(two, key=lambda j: prev[j].real))  # the lower branch is the fixed mode
    partner0 = int(max(two, key=lambda j: prev[j].real))

    # follow the fixed mode through the scan by Hermitian overlap
    def follow_mode(start):
        tr = np.zeros(nsteps + 1, int)
        tr[sb - 1] = start
        for s in range(sb, nsteps + 1):
            tr[s] = int(np.argmax(np.abs(vecs[s].conj().T @ vecs[s - 1][:, tr[s - 1]])))
        for s in range(sb - 2, -1, -1):
            tr[s] = int(np.argmax(np.abs(vecs[s].conj().T @ vecs[s + 1][:, tr[s + 1]])))
        return tr

    track = follow_mode(m0)
    partner = follow_mode(partner0)
    # on the complex side both follow the pair; the partner is the conjugate of the fixed mode there
    for s in range(nsteps + 1):
        if partner[s] == track[s]:
            lam_s = lams[s][track[s]]
            partner[s] = int(np.argmin(np.abs(lams[s] - np.conj(lam_s)) + (np.arange(dim) == track[s])))
    sp = np.full((nsteps + 1, dim), np.nan)
    for s in range(nsteps + 1):
        u = vecs[s][:, track[s]]
        for j in range(dim):
            if j != track[s]:
                sp[s, j] = scalar_product(u, vecs[s][:, j])
    cx = np.array([abs(lams[s][track[s]].imag) > thrs[s] for s in range(nsteps + 1)])
    after = np.flatnonzero(~cx[sb:])
    sd = int(sb + after[0]) if after.size else -1
    with _h5().File(path, "w") as f:
        f.attrs.update(
            dict(
                n=spec.n,
                phi=spec.phi,
                seed=spec.seed,
                mu=spec.mu,
                dgamma=spec.dgamma,
                birth_step=sb,
                death_step=sd,
                fixed_mode_rank=m0 + 1,
                partner_rank=partner0 + 1,
            )
        )
        f["gamma"], f["eigenvalues"], f["scalar_products"], f["track"], f["partner"] = gam, lams, sp, track, partner
        f["n_complex"], f["fixed_complex"] = ncx, cx
    prog.say(
        f"  N = {spec.n} scan: {nsteps + 1} strains, fixed mode m = {m0 + 1} (of {dim}), pair born at "
        f"gamma = {gam[sb]:.5f}" + (f", dies at {gam[sd]:.5f}" if sd >= 0 else ", alive at the end")
    )


# ============================================================== event helpers
def _events_table(d) -> list[dict]:
    ev = d["events"]
    if not ev:
        return []
    cols = list(ev.keys())
    return [
        {c: ev[c][k].item() if hasattr(ev[c][k], "item") else ev[c][k] for c in cols} for k in range(len(ev["kind"]))
    ]


def _good_exponent(x) -> bool:
    return bool(np.isfinite(x) and abs(x - 0.5) < 0.15)


def choose_pair_track(d) -> dict:
    """Fig. 3: a pair born and dead inside the run, both collisions square-root
    like (the fitted exponents within 0.15 of 1/2), living at least 6 grid
    steps, whose eigenvalue moves most smoothly from step to step (the largest
    step-to-step change of lambda relative to its largest Im lambda: jumps
    come from contacts opening or closing); else the longest-lived pair."""
    rows = _events_table(d)
    pairs = d["pairs"]
    births = {r["track"]: r for r in rows if r["kind"] == 0}
    deaths = {r["track"]: r for r in rows if r["kind"] == 1}
    cands = []
    for t, b in births.items():
        if t not in deaths:
            continue
        de = deaths[t]
        xs = [b["x_real"], b["x_complex"], de["x_real"], de["x_complex"]]
        clean = all(_good_exponent(x) for x in xs if np.isfinite(x)) and sum(np.isfinite(xs)) >= 3
        sel = pairs["track"] == t
        lam = pairs["re"][sel] + 1j * pairs["im"][sel]
        jump = float(np.max(np.abs(np.diff(lam))) / np.max(lam.imag)) if lam.size >= 2 else np.inf
        cands.append(
            dict(
                clean=clean,
                life=de["gamma_c"] - b["gamma_c"],
                steps=int(lam.size),
                jump=jump,
                track=int(t),
                birth=b,
                death=de,
            )
        )
    if not cands:
        raise ValueError("Fig. 3: no pair is both born and dead within the main AQS run; raise gamma_max")
    good = [c for c in cands if c["clean"] and c["steps"] >= 6]
    c = min(good, key=lambda c: (c["jump"], -c["life"])) if good else max(cands, key=lambda c: (c["clean"], c["life"]))
    return {"track": c["track"], "birth": c["birth"], "death": c["death"], "clean": bool(c["clean"]), "jump": c["jump"]}


# ============================================================== stage: Fig. 3
def stage_fig3(main_path: str, npoints: int, path: str, prog: Stages):
    """A fine AQS scan across one pair's life (gamma_c1 - margin .. gamma_c2 +
    margin) from the replayed run; at each strain the 8 eigenvalues of D
    nearest the pair's real part with right eigenvectors (ARPACK
    shift-invert). The two colliding modes are followed as the 2-D invariant
    subspace best overlapping the previous one (a complex pair, or two real
    modes), outward from the middle of the life."""
    from . import spectrum as spec
    from .storage import RunFile

    d = RunFile(main_path).read()
    pr = d["protocol"]
    dg = float(pr["dgamma"])
    ch = choose_pair_track(d)
    b, de = ch["birth"], ch["death"]
    g1, g2 = float(b["gamma_c"]), float(de["gamma_c"])
    margin = 0.3 * (g2 - g1)
    s0 = int(math.floor(max(g1 - margin, 0.0) / dg + 1e-9))
    s0 = min(s0, int(b["step"]) - 1)
    p, same = replay(main_path, s0)
    g_start, g_stop = p.gamma, g2 + margin
    h = (g_stop - g_start) / npoints
    pairs = d["pairs"]
    sel = pairs["track"] == ch["track"]
    tg = np.concatenate([[g1], pairs["gamma"][sel], [g2]])
    tre = np.concatenate([[b["lam_c"]], pairs["re"][sel], [de["lam_c"]]])
    tim = np.concatenate([[0.0], pairs["im"][sel], [0.0]])
    k = 8
    gam, vals, vecs, thrs = [], [], [], []
    with prog.bar(npoints + 1, "pair scan", unit="strain") as bar:
        for i in range(npoints + 1):
            if i:
                p.shear(h)
                p.relax(RELAX, tol=TOL)
            prob = spec.StabilityProblem.of(p)
            sigma = float(np.interp(p.gamma, tg, tre))
            res = spec.eigs_near(prob, None, sigma, k=min(k, 3 * p.n - 8))
            gam.append(p.gamma)
            vals.append(res.eigenvalues)
            vecs.append(res.vectors)
            thrs.append(prob.threshold())
            bar.update(1, postfix=f"gamma={p.gamma:.6f}")
    gam = np.array(gam)
    # start in the middle of the life: the complex eigenvalue nearest the tracked one
    imid = int(np.argmin(np.abs(gam - 0.5 * (g1 + g2))))
    lam_mid = complex(np.interp(gam[imid], tg, tre), np.interp(gam[imid], tg, tim))
    cx = np.flatnonzero(vals[imid].imag > thrs[imid])
    if cx.size == 0:
        raise ValueError("Fig. 3: the pair is not complex in the middle of its life on the scan's path")
    j = int(cx[np.argmin(np.abs(vals[imid][cx] - lam_mid))])
    n_pts = gam.size
    lam1 = np.zeros(n_pts, complex)
    lam2 = np.zeros(n_pts, complex)
    sp = np.zeros(n_pts)
    is_cx = np.zeros(n_pts, bool)
    score = np.zeros(n_pts)

    def options(i):
        lam, v, thr = vals[i], vecs[i], thrs[i]
        out = []
        for a in np.flatnonzero(lam.imag > thr):
            out.append(
                (
                    _orth(np.column_stack([v[:, a].real, v[:, a].imag])),
                    lam[a],
                    np.conj(lam[a]),
                    spec.scalar_product(v[:, a], np.conj(v[:, a])),
                    True,
                )
            )
        real = np.flatnonzero(np.abs(lam.imag) <= thr)
        for x in range(real.size):
            for y in range(x + 1, real.size):
                a, c = real[x], real[y]
                if lam[a] == 0 or lam[c] == 0:
                    continue
                la, lc = sorted([lam[a].real, lam[c].real])
                out.append(
                    (
                        _orth(np.column_stack([v[:, a].real, v[:, c].real])),
                        complex(la),
                        complex(lc),
                        spec.scalar_product(v[:, a].real, v[:, c].real),
                        False,
                    )
                )
        return out

    q_mid = _orth(np.column_stack([vecs[imid][:, j].real, vecs[imid][:, j].imag]))
    for direction in (range(imid, n_pts), range(imid, -1, -1)):
        q = q_mid
        for i in direction:
            opts = options(i)
            scores = [_subspace_score(q, o[0]) for o in opts]
            best = int(np.argmax(scores))
            qn, l1, l2, s_, c_ = opts[best]
            lam1[i], lam2[i], sp[i], is_cx[i], score[i] = l1, l2, s_, c_, scores[best]
            q = qn
    on = np.flatnonzero(is_cx)
    with _h5().File(path, "w") as f:
        f.attrs.update(
            dict(
                track=ch["track"],
                clean=ch["clean"],
                gamma_c1=g1,
                gamma_c2=g2,
                gamma_c1_err=0.5 * (b["gamma_hi"] - b["gamma_lo"]),
                gamma_c2_err=0.5 * (de["gamma_hi"] - de["gamma_lo"]),
                step_size=h,
                replay_identical=same,
                start_step=s0,
                scan_birth=float(gam[on[0]]) if on.size else np.nan,
                scan_death=float(gam[on[-1]]) if on.size else np.nan,
                n=int(d["scene"]["n"]),
                mu=float(d["scene"]["mu"]),
            )
        )
        f["gamma"], f["lam1"], f["lam2"], f["scalar_product"], f["complex"], f["match"] = (
            gam,
            lam1,
            lam2,
            sp,
            is_cx,
            score,
        )
        f["track_gamma"], f["track_re"], f["track_im"] = tg, tre, tim
    prog.say(
        f"  pair {ch['track']}: gamma_c1 = {g1:.6f}, gamma_c2 = {g2:.6f}; scan of {n_pts} strains (step {h:.2e}), "
        f"complex on the scan from {gam[on[0]]:.6f} to {gam[on[-1]]:.6f}"
        if on.size
        else "  no complex point"
    )


# ============================================================== stage: dynamics
def rank_kick_states(run_path: str, preset: Preset, prog: Stages | None = None) -> list[dict]:
    """Candidate states for the kick, from a replay of the AQS run: the steps
    whose dominant pair (largest omega_i) is a slow spiral (omega_i / omega_r
    <= preset.max_ratio; the paper's is 6e-5) and clearly dominant (the next
    pair's omega_i <= 0.8 of it), ranked by the number of e-folds omega_i t_h
    of its linear regime, t_h from dynamics.linear_horizon (the time at which
    a contact's overlap or slip margin has changed by 10 %, for the preset's
    kick amplitude). Up to `kicks` candidates with distinct omega_i (20 %
    apart) are returned, best first; if no step qualifies, the step with the
    largest omega_i."""
    from . import spectrum as spec
    from .aqs import Scene
    from .dynamics import linear_horizon
    from .storage import RunFile, packing_from_state, packing_state

    rf = RunFile(run_path)
    d = rf.read()
    pairs, rec, pr = d["pairs"], d["records"], d["protocol"]
    if not len(pairs.get("step", [])):
        raise ValueError("dynamics: the main AQS run has no complex pair at any step")
    model = Scene.model_from_attrs(d["scene"])
    p = packing_from_state(rf.read_named_state("initial"), model)
    found, best_any = [], None
    identical = True
    bar = (prog if prog is not None else Stages(enabled=False)).bar(
        len(rec["gamma"]), "replay for the kick states", whole=False
    )
    for step in range(len(rec["gamma"])):
        bar.update(1 if step else 0)  # the step before this one is done
        if step:
            before = packing_from_state(packing_state(p), model)
            p = before.copy()
            p.shear(float(pr["dgamma"]))
            p.relax(pr["relax"], tol=float(pr["tol"]))
        identical &= bool(p.shear_stress() == rec["sigma_xy"][step] and p.pressure() == rec["pressure"][step])
        m = pairs["step"] == step
        if not m.any():
            continue
        lam = pairs["re"][m] + 1j * pairs["im"][m]
        w = np.sqrt(lam)
        k = int(np.argmax(w.imag))
        rest = np.sort(w.imag)[::-1]
        second = float(rest[1]) if rest.size > 1 else 0.0
        om = w[k]
        entry = dict(
            step=step,
            lam_table=complex(lam[k]),
            omega_i=float(om.imag),
            ratio=float(om.imag / om.real),
            second=second / float(om.imag),
            n_pairs=int(m.sum()),
            state=packing_state(p),
            identical=identical,
        )
        if best_any is None or om.imag > best_any["omega_i"]:
            best_any = entry
        if entry["ratio"] > preset.max_ratio or entry["second"] > 0.8:
            continue
        ep = spec.eigenvector(p, None, lam[k])
        h = linear_horizon(p, ep.value, ep.right, preset.kick_amplitude)
        entry.update(efolds=float(h.t * om.imag), horizon=h)
        found.append(entry)
    bar.update(1)
    bar.close()
    # the linear regime must end well inside the longest run, with enough e-folds to fit
    fits = [e for e in found if e["efolds"] >= 4.0 and e["efolds"] / e["omega_i"] <= 0.25 * preset.t_long_max]
    if fits:
        found = sorted(fits, key=lambda e: (-e["efolds"], e["step"]))
    else:  # none ends in time: the shortest linear regimes
        found = sorted(found, key=lambda e: (e["efolds"] / e["omega_i"], e["step"]))
    chosen = []
    for e in found:
        if all(abs(math.log(e["omega_i"] / c["omega_i"])) > 0.2 for c in chosen):
            chosen.append(e)
        if len(chosen) == preset.kicks:
            break
    if not chosen:
        best_any.update(efolds=float("nan"))
        chosen = [best_any]
    why = (
        (
            f"{len(found)} steps with ω_i/ω_r <= {preset.max_ratio}, a clearly dominant pair and a linear regime "
            f"(linear_horizon) of at least 4 e-folds ending before t = {0.25 * preset.t_long_max:g}; ranked by its "
            f"e-folds, up to {preset.kicks} with distinct ω_i"
        )
        if found
        else "largest omega_i (no step met the ratio and dominance criteria)"
    )
    for c in chosen:
        c["why"] = why
    return chosen


class _Observer:
    """on_frame callback of the long Newtonian run: dense spectra of D at log-
    and linearly spaced times (Fig. 8), and contact statistics (z_i, P_i,
    P_ij) at `late` evenly spaced times over the last 30 % (Figs. 9, 10)."""

    def __init__(self, t_end: float, count: int, t_first: float, late: int = 20):
        from .dynamics import spectrum_dense

        half = max(count // 2, 2)
        lin = np.linspace(0.0, t_end, half)
        log = np.geomspace(max(t_first, 1e-3), t_end, count - half)
        self.times = np.unique(np.concatenate([lin, log]))
        self.k = 0
        self.t, self.values = [], []
        self.fn = spectrum_dense
        self.late_times = np.linspace(0.7 * t_end, t_end, late)
        self.j = 0
        self.late = {"t": [], "z": [], "pi": [], "pij": [], "pij_snapshot": []}

    def __call__(self, packing, t):
        from .analysis import contact_pressures

        if self.k < self.times.size and t >= self.times[self.k] - 1e-9:
            self.t.append(t)
            self.values.append(self.fn(packing))
            while self.k < self.times.size and self.times[self.k] <= t + 1e-9:
                self.k += 1
        if self.j < self.late_times.size and t >= self.late_times[self.j] - 1e-9:
            pij = contact_pressures(packing)
            self.late["pij_snapshot"].append(np.full(pij.size, len(self.late["t"])))
            self.late["t"].append(t)
            self.late["z"].append(packing.contact_numbers())
            self.late["pi"].append(packing.particle_pressure())
            self.late["pij"].append(pij)
            while self.j < self.late_times.size and self.late_times[self.j] <= t + 1e-9:
                self.j += 1

    def late_arrays(self) -> dict:
        L = self.late
        if not L["t"]:
            return {}
        return {
            "t": np.array(L["t"]),
            "z": np.array(L["z"]),
            "pi": np.array(L["pi"]),
            "pij": np.concatenate(L["pij"]),
            "pij_snapshot": np.concatenate(L["pij_snapshot"]),
        }


def phases(t, M):
    """analysis.growth_phases with the second instability counted when M stays
    above PHASE_RISE (10) times its plateau level (the default 100 is for
    large packings; a small one's second rise is one or two decades)."""
    from .analysis import growth_phases

    return growth_phases(t, M, rise=PHASE_RISE)


def _follow(prog: Stages, desc: str, packing, time: float, on_frame=None, **kw):
    """dynamics.follow with a bar of its time units in the current stage
    (on_frame, if given, is called as by follow)."""
    from .dynamics import follow

    with prog.bar(time, desc, unit="time unit", whole=False) as bar:
        now = [0.0]

        def frame(pk, t):
            if on_frame is not None:
                on_frame(pk, t)
            bar.update(t - now[0])
            now[0] = t

        return follow(packing, time, on_frame=frame, **kw)


def newton_file(k: int) -> str:
    """Long Newtonian runs: the primary one (Figs. 5-11) is traj_newton.h5."""
    return FILES["newton"] if k == 0 else f"traj_newton_alt{k}.h5"


def stage_dynamics(main_path: str, preset: Preset, out: str, prog: Stages):
    """Kicks along the dominant pair of up to `preset.kicks` states of the
    main run (rank_kick_states), a long Newtonian run of each (dense spectra
    and late contact statistics along it); the primary state is the first in
    rank whose run shows a second instability (else the first). From the
    primary state: the spiral frames (the same kick again, a few periods in
    the linear regime) and the damped runs."""
    from . import spectrum as spec
    from .analysis import damped_growth
    from .aqs import Scene
    from .dynamics import kick, kick_direction
    from .io import write_extxyz
    from .storage import RunFile, packing_from_state, packing_state

    model = Scene.model_from_attrs(RunFile(main_path).read()["scene"])
    cands = rank_kick_states(main_path, preset, prog)
    amp = preset.kick_amplitude
    runs = []
    for k, c in enumerate(cands):
        p0 = packing_from_state(c["state"], model)
        S = spec.dense_spectrum(p0)
        pairs = S.pairs()
        ep = spec.eigenvector(p0, None, pairs[int(np.argmax(S.growth_rates()))])
        lam, u = ep.value, ep.right
        omega = np.sqrt(lam)
        w = kick_direction(p0, lam, u)
        t_long = float(np.clip(preset.t_long_factor / omega.imag, preset.t_long_min, preset.t_long_max))
        q = p0.copy()
        kick(q, w, amp)
        obs = _Observer(t_long, preset.spectra, t_first=1.0 / omega.imag * 0.05)
        rec_dt = preset.record_interval(omega.real)
        tr = _follow(prog, f"kick {k + 1}/{len(cands)}: Newtonian run", q, t_long, record_every=rec_dt, on_frame=obs)
        tr.spectrum_t, tr.spectrum = np.asarray(obs.t, float), obs.values
        tr.meta.update(step=c["step"], efolds=c["efolds"], lam_re=lam.real, lam_im=lam.imag)
        tmp = os.path.join(out, f"traj_newton_candidate{k}.h5")
        tr.save(tmp)
        try:
            ph = phases(tr.t, tr.msd)
            t_end, t_second = ph.t_end, ph.t_second
        except ValueError:
            t_end, t_second = min(t_long, 10.0 / omega.imag), float("nan")
        prog.say(
            f"  kick {k + 1}/{len(cands)}: step {c['step']} (gamma = {p0.gamma:.5f}, {pairs.size} pairs, "
            f"{c['efolds']:.1f} e-folds of linear regime), lambda = {lam.real:.6f} + {lam.imag:.3e}i, "
            f"omega_i = {omega.imag:.4e}; {t_long:.0f} time units in {tr.meta['seconds']:.1f} s: growth ends "
            f"at t = {t_end:.0f}"
            + (f", second instability at t = {t_second:.0f}" if np.isfinite(t_second) else ", no second instability")
        )
        runs.append(
            dict(
                c=c,
                p0=p0,
                final=q,
                lam=lam,
                u=u,
                w=w,
                pairs=pairs,
                ep=ep,
                t_long=t_long,
                t_end=t_end,
                t_second=t_second,
                tmp=tmp,
                obs=obs,
                dt=tr.meta["dt"],
                rec_dt=rec_dt,
            )
        )
    primary = next((k for k, r in enumerate(runs) if np.isfinite(r["t_second"])), 0)
    order = [primary] + [k for k in range(len(runs)) if k != primary]
    for slot, k in enumerate(order):
        os.replace(runs[k]["tmp"], os.path.join(out, newton_file(slot)))
    r = runs[primary]
    p0, lam, u, w, t_end, t_long, rec_dt = r["p0"], r["lam"], r["u"], r["w"], r["t_end"], r["t_long"], r["rec_dt"]
    omega = np.sqrt(lam)
    prog.say(f"  primary state (Figs. 5, 6, 8-11): step {r['c']['step']}")
    # spiral frames: a few periods inside the linear regime, the same kick again
    period = 2 * np.pi / omega.real
    ts1 = max(t_end - 1.0 / omega.imag, 0.5 * t_end)
    ts0 = max(ts1 - preset.spiral_periods * period, 0.0)
    frames_t, frames_x, frames_a = [], [], []
    xyz = os.path.join(out, FILES["spiral_xyz"])
    if os.path.exists(xyz):
        os.remove(xyz)
    frame_dt = period / preset.frames_per_period
    xyz_every = max(1, int(math.ceil(preset.spiral_periods * preset.frames_per_period / 120)))

    def grab(pk, t):
        if t >= ts0 - 1e-9:
            if len(frames_t) % xyz_every == 0:
                write_extxyz(pk, xyz, append=True, time=f"{t:.6g}")
            frames_t.append(t)
            frames_x.append(pk.positions.copy())
            frames_a.append(pk.angles.copy())

    q2 = p0.copy()
    kick(q2, w, amp)
    _follow(prog, "spiral frames", q2, ts1, record_every=frame_dt, on_frame=grab, full_every=10**9)
    # damping
    eta_c = lam.imag / math.sqrt(lam.real)
    etas = sorted({float(f * eta_c) for f in preset.damping_factors} | {float(preset.eta_paper)})
    damped = []
    for k, eta in enumerate(etas):
        s_pred = damped_growth(lam, eta)[0]
        if s_pred > 0.05 * omega.imag:
            T = min(t_long, 0.95 * t_end * omega.imag / s_pred)
        else:
            T = min(max(t_end, 5.0 / omega.imag), t_long)
        q3 = p0.copy()
        kick(q3, w, amp)
        trd = _follow(
            prog,
            f"damped run {k + 1}/{len(etas)} (eta = {eta:.3g})",
            q3,
            T,
            eta=eta if eta > 0 else None,
            record_every=rec_dt,
            full_every=20,
        )
        trd.meta["eta_value"] = eta
        trd.meta["eta_over_eta_c"] = eta / eta_c
        trd.save(os.path.join(out, damping_file(k)))
        damped.append((eta, s_pred, T))
    prog.say(f"  damping: eta_c = {eta_c:.4g}, runs at eta = " + ", ".join(f"{e:.3g}" for e, _, _ in damped))
    c = r["c"]
    with _h5().File(os.path.join(out, FILES["dynamics"]), "w") as f:
        f.attrs.update(
            dict(
                step=c["step"],
                why=c["why"],
                gamma=p0.gamma,
                lam_re=lam.real,
                lam_im=lam.imag,
                n_pairs=int(r["pairs"].size),
                amplitude=amp,
                t_long=t_long,
                efolds=c["efolds"],
                eigen_residual=r["ep"].residual,
                t_end_estimate=t_end,
                spiral_t0=ts0,
                spiral_t1=ts1,
                eta_c=eta_c,
                n_damped=len(damped),
                dt=r["dt"],
                n_kicks=len(runs),
                replay_identical=bool(c["identical"]),
            )
        )
        f["pairs"] = r["pairs"]
        f["u"] = u
        f["kick"] = w
        _write_state(f.create_group("initial"), packing_state(p0))
        _write_state(f.create_group("final"), packing_state(r["final"]))
        g = f.create_group("spiral")
        g["t"], g["positions"], g["angles"] = np.array(frames_t), np.array(frames_x), np.array(frames_a)
        g = f.create_group("late")
        for k, v in r["obs"].late_arrays().items():
            g[k] = v
        f["damping"] = np.array(damped)
        f["kicks_step"] = np.array([runs[k]["c"]["step"] for k in order])
        f["kicks_lam"] = np.array([runs[k]["lam"] for k in order])
        f["kicks_efolds"] = np.array([runs[k]["c"]["efolds"] for k in order])


# ============================================================== stage: laws (Fig. 12)
def law_runs(preset: Preset) -> list:
    """(name, model) of the AQS scans of Fig. 12: the harmonic model with the
    smooth and the abrupt law, after the paper's law on the same scene when
    that scene is not the main AQS run's."""
    sc = preset.laws
    runs = [("harmonic_smooth", sc.model()), ("harmonic_abrupt", sc.model(tangential="abrupt"))]
    base = dataclasses.replace(sc, normal=preset.main.normal, stiffness=preset.main.stiffness)
    if base != preset.main:
        runs.insert(0, ("hertz_smooth", base.model()))
    return runs


def stage_laws(preset: Preset, prog: Stages, out: str):
    """AQS of the harmonic model with the smooth law and with the abrupt law
    (own paths), and the abrupt law on the smooth law's states (same
    positions and histories); a kick of the harmonic model's dominant pair."""
    from . import spectrum as spec
    from .dynamics import kick, kick_direction
    from .packing import Packing
    from .prepare import random_packing
    from .storage import packing_state

    sc = preset.laws
    runs = law_runs(preset)
    smooth, abrupt = dict(runs)["harmonic_smooth"], dict(runs)["harmonic_abrupt"]
    res = {}
    best = None
    bar = prog.bar(len(runs) * (sc.steps + 1), "scans of the contact laws", unit="strain", whole=False)
    for name, model in runs:
        p = random_packing(sc.n, phi=sc.phi, seed=sc.seed, model=model)
        p.relax(RELAX, tol=TOL)
        counts, on_same, im_rel, omax, gam = [], [], [], [], []
        for s in range(sc.steps + 1):
            if s:
                p.shear(sc.dgamma)
                p.relax(RELAX, tol=TOL)
            S = spec.dense_spectrum(p)
            pr = S.pairs()
            counts.append(pr.size)
            gr = S.growth_rates()
            omax.append(float(gr.max()) if gr.size else 0.0)
            gam.append(p.gamma)
            if name == "harmonic_smooth":
                qa = Packing(p.positions, p.radii, p.box, p.gamma, model=abrupt, angles=p.angles, contacts=p.contacts)
                Sa = spec.dense_spectrum(qa, max_force=0.0)
                on_same.append(Sa.pairs().size)
                im_rel.append(float(np.abs(Sa.eigenvalues.imag).max() / np.abs(Sa.eigenvalues).max()))
                if pr.size:
                    w = np.sqrt(pr)
                    kk = int(np.argmax(w.imag))
                    ok = w[kk].imag / w[kk].real <= preset.max_ratio
                    key = (ok, float(w[kk].imag))
                    if best is None or key > best[0]:
                        best = (key, s, packing_state(p))
            elif name == "harmonic_abrupt":
                im_rel.append(float(np.abs(S.eigenvalues.imag).max() / np.abs(S.eigenvalues).max()))
            bar.update(1, postfix=f"{name} gamma={p.gamma:.5f}")
        res[name] = dict(
            gamma=np.array(gam),
            counts=np.array(counts),
            max_omega_i=np.array(omax),
            im_rel=np.array(im_rel),
            on_same=np.array(on_same),
        )
        prog.say(f"  {name}: pairs at {np.count_nonzero(counts)} of {len(counts)} strains, max {max(counts)}")
    bar.close()
    with _h5().File(os.path.join(out, FILES["laws"]), "w") as f:
        f.attrs.update({k: v for k, v in dataclasses.asdict(sc).items()})
        for name, r in res.items():
            g = f.create_group(name)
            for k, v in r.items():
                g[k] = v
        if best is not None:
            from .storage import packing_from_state

            p = packing_from_state(best[2], smooth)
            S = spec.dense_spectrum(p)
            lam0 = S.pairs()[int(np.argmax(S.growth_rates()))]
            ep = spec.eigenvector(p, None, lam0)
            om = np.sqrt(ep.value)
            q = p.copy()
            kick(q, kick_direction(p, ep.value, ep.right), preset.kick_amplitude)
            T = float(np.clip(preset.laws_follow_factor / om.imag, 200.0, preset.t_long_max))
            tr = _follow(prog, "harmonic kick", q, T, record_every=preset.record_interval(om.real), full_every=10)
            tr.save(os.path.join(out, FILES["harmonic"]))
            f.attrs.update(dict(kick_step=best[1], kick_gamma=p.gamma, lam_re=ep.value.real, lam_im=ep.value.imag))
            prog.say(f"  harmonic kick at step {best[1]}: omega_i = {om.imag:.4e}, followed for {T:.0f}")


# ============================================================== stage: benchmark
def stage_bench(n: int, path: str, prog: Stages, spec_full: SceneSpec):
    """Per-step costs at the full run's N, for its time estimate: a prepared
    packing, two AQS steps (relaxation), one dense spectrum, one inverse-
    iteration eigenvector (the census does one per pair), one bracketing probe
    (bracketing._probe: a sparse LU and a few solves), one eigs_near, and 2 x 100 time
    units of dynamics (full and sparse contact records)."""
    from . import spectrum as spec
    from .bracketing import _probe
    from .dynamics import follow, kick, kick_direction
    from .newton import mass_diagonal
    from .prepare import random_packing

    out = {"n": n, "load_before": list(os.getloadavg())}
    bar = prog.bar(7, "measurements", unit="measurement")  # updated between the timed parts
    t = time.perf_counter()
    p = random_packing(n, phi=spec_full.phi, seed=spec_full.seed, model=spec_full.model())
    p.relax(RELAX, tol=TOL)
    out["prepare"] = time.perf_counter() - t
    bar.update(1, postfix="prepared")
    relax = []
    for _ in range(3):
        t = time.perf_counter()
        p.shear(spec_full.dgamma)
        p.relax(RELAX, tol=TOL)
        relax.append(time.perf_counter() - t)
    out["relax_step"] = float(np.mean(relax))
    bar.update(1, postfix="relaxation")
    t = time.perf_counter()
    S = spec.dense_spectrum(p)
    out["dense_spectrum"] = time.perf_counter() - t
    bar.update(1, postfix="dense spectrum")
    K, m = p.stiffness_matrix(), mass_diagonal(p)
    pairs = S.pairs()
    lam = complex(pairs[0]) if pairs.size else complex(S.eigenvalues.real[S.eigenvalues.size // 2])
    t = time.perf_counter()
    ep = spec.eigenvector(K, m, lam, left=False)
    out["eigenvector"] = time.perf_counter() - t
    bar.update(1, postfix="eigenvector")
    t = time.perf_counter()
    _probe(p, lam, ep.right)
    out["probe"] = time.perf_counter() - t
    bar.update(1, postfix="bracketing probe")
    t = time.perf_counter()
    spec.eigs_near(K, m, lam.real, k=8)
    out["eigs_near"] = time.perf_counter() - t
    bar.update(1, postfix="eigs_near")
    q = p.copy()
    kick(q, kick_direction(q, mode="random", seed=0), 1e-8)
    tr = follow(q, 100.0, record_every=0.5)
    out["follow_per_time"] = tr.meta["seconds"] / 100.0
    tr = follow(q, 100.0, record_every=0.5, full_every=20)
    out["follow_per_time_light"] = tr.meta["seconds"] / 100.0
    bar.update(1, postfix="dynamics")
    bar.close()
    out["pairs"] = int(pairs.size)
    out["load_after"] = list(os.getloadavg())
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
    prog.say(
        f"  N = {n}: relax step {out['relax_step']:.3f} s, dense spectrum {out['dense_spectrum']:.2f} s, "
        f"eigenvector {out['eigenvector']:.3f} s, probe {out['probe']:.3f} s, "
        f"follow {out['follow_per_time'] * 1e3:.2f} ms per time unit (load average {out['load_before'][0]:.1f})"
    )


#: relaxed probes per bracketed event at N = 500 (root-find ~6.4 + fit ~3.5,
#: benchmarks/bench_bracketing.py)
PROBES_PER_EVENT = 10


def estimate_full(bench: dict, quick_pairs_per_step: float, quick_events_per_step: float, quick_n: int) -> dict:
    """Seconds of the full preset from the per-step costs measured at its N
    (stage_bench), with the numbers of pairs and events per AQS step scaled
    from the quick run by N:
      AQS (2 runs): steps x (relax + dense spectrum + pairs x eigenvector
        + events x (PROBES_PER_EVENT x (probe + relax) + 2 probes)) [the
        root-find's and the fit's probes each relax one sub-step from the
        state before the step; the two step ends need no relaxation];
      Fig. 12: steps x (2 relaxations + 3 dense spectra);
      Fig. 3: points x (relax + eigs_near);
      dynamics: kicks x (t_long_max x follow + spectra x dense spectrum) +
        1.5 x t_long_max x follow with sparse records (spiral, damped and
        harmonic runs)."""
    full = PRESETS["full"]
    steps = full.main.steps
    scale = full.main.n / max(quick_n, 1)
    pairs, events = quick_pairs_per_step * scale, quick_events_per_step * scale
    relax, dense = bench["relax_step"], bench["dense_spectrum"]
    step = relax + dense + pairs * bench["eigenvector"]
    bracket = events * (PROBES_PER_EVENT * (bench["probe"] + relax) + 2 * bench["probe"])
    aqs = 2 * steps * (step + bracket)
    laws = steps * (2 * relax + 3 * dense)
    fig3 = full.fig3_points * (relax + bench["eigs_near"])
    dyn = (
        full.kicks * (full.t_long_max * bench["follow_per_time"] + full.spectra * dense)
        + 1.5 * full.t_long_max * bench["follow_per_time_light"]
    )
    total = aqs + laws + fig3 + dyn + 60.0
    return dict(
        aqs=aqs,
        laws=laws,
        fig3=fig3,
        dynamics=dyn,
        total=total,
        pairs_per_step=pairs,
        events_per_step=events,
        bracket_per_step=bracket,
        step=step,
    )


# ============================================================== plan of the stages
# Seconds of each kind of work on a 2-core machine with one BLAS thread, power
# laws through the tiny, quick and full runs. They only weigh the stages for
# the overall time left; each stage's own time left is measured by its bar.
def _aqs_step_s(n):  # relaxation, census and bracketing of one AQS step
    return 0.38 * (n / 64) ** 2.2


def _relax_s(n):
    return 0.05 * (n / 500) ** 1.5


def _dense_s(dim):
    return 2e-3 + 1.5 * (dim / 1500) ** 2.2


def _eigs_near_s(n):
    return 0.01 + 0.1 * (n / 500) ** 1.2


def _follow_s(n):  # per time unit
    return 1.5e-4 + 1.2e-6 * n


def stage_estimates(preset: Preset) -> dict:
    """Estimated seconds of each stage (the keys of _outputs, and "report")."""
    m, f2, lw, nb = preset.main, preset.fig2, preset.laws, preset.bench_n
    laws = len(law_runs(preset))
    kick = preset.t_long_max * _follow_s(m.n) + preset.spectra * _dense_s(3 * m.n)
    return {
        "aqs_main": m.steps * _aqs_step_s(m.n),
        "aqs_second": preset.second.steps * _aqs_step_s(preset.second.n),
        "fig2": (f2.steps + 1) * (_relax_s(f2.n) + _dense_s(3 * f2.n)),
        "fig3": m.steps / 2 * _relax_s(m.n) + (preset.fig3_points + 1) * (_relax_s(m.n) + _eigs_near_s(m.n)),
        # replay, kicked runs at their longest, and a quarter more for the spiral and damped runs
        "dynamics": m.steps * _relax_s(m.n) + 1.25 * preset.kicks * kick,
        "laws": (lw.steps + 1) * (laws * _relax_s(lw.n) + (laws + 1) * _dense_s(3 * lw.n)),
        "bench": 1.0 + 20 * _relax_s(nb) + _dense_s(3 * nb) + 200 * _follow_s(nb) if nb else 0.0,
        "report": 10.0 + 0.1 * m.n,
    }


# ============================================================== orchestration
def _outputs(preset: Preset, out: str) -> dict:
    j = lambda k: os.path.join(out, FILES[k])
    return {
        "aqs_main": [j("aqs_main")],
        "aqs_second": [j("aqs_second")],
        "fig2": [j("scan2")],
        "fig3": [j("scan3")],
        "dynamics": [j("dynamics"), j("newton")],
        "laws": [j("laws")],
        "bench": [j("bench")] if preset.bench_n else [],
    }


def _aqs_finished(path: str) -> bool:
    from .storage import RunFile

    try:
        ck = RunFile(path).read()["checkpoint"]
    except (OSError, ValueError, KeyError):
        return False
    return bool(ck and ck.get("finished"))


def compute(preset: Preset, out: str, prog: Stages, from_existing: bool = False):
    os.makedirs(out, exist_ok=True)
    man_path = os.path.join(out, FILES["manifest"])
    if from_existing and os.path.exists(man_path):
        with open(man_path) as fh:
            old = json.load(fh)
        if old.get("preset") != json.loads(json.dumps(preset.as_dict())):
            raise ValueError(
                f"{out}: its files were made with the preset {old.get('preset', {}).get('name')!r} and "
                f"other parameters; use another --out or drop --from-existing"
            )
    outs = _outputs(preset, out)
    if not from_existing:
        for paths in outs.values():
            for pth in paths:
                if os.path.exists(pth):
                    os.remove(pth)
    with open(man_path, "w") as fh:
        json.dump({"preset": preset.as_dict()}, fh, indent=1)

    def need(name):
        if not from_existing:
            return True
        if name.startswith("aqs"):
            if _aqs_finished(outs[name][0]):
                prog.say(f"{name}: using the finished run file")
                return False
            return True  # missing, or resumed from its last checkpoint
        missing = [p for p in outs[name] if not os.path.exists(p)]
        if name == "dynamics" and not missing:
            with _h5().File(outs[name][0], "r") as f:
                nd = int(f.attrs["n_damped"])
            missing = [k for k in range(nd) if not os.path.exists(os.path.join(out, damping_file(k)))]
        if name == "laws" and not missing:
            with _h5().File(outs[name][0], "r") as f:
                if "kick_step" in f.attrs and not os.path.exists(os.path.join(out, FILES["harmonic"])):
                    missing = [FILES["harmonic"]]
        if not missing:
            prog.say(f"{name}: using existing files")
        return bool(missing)

    j = outs
    todo = [
        (
            "aqs_main",
            f"AQS, main scene ({preset.main.label()}) [Figs. 3, 4, 12]",
            lambda: stage_aqs(preset.main, j["aqs_main"][0], prog),
        ),
        (
            "aqs_second",
            f"AQS, second scene ({preset.second.label()}) [Figs. 1, 4]",
            lambda: stage_aqs(preset.second, j["aqs_second"][0], prog),
        ),
        (
            "fig2",
            f"Fig. 2: N = {preset.fig2.n} scan with dense eigenvectors",
            lambda: stage_fig2(preset.fig2, j["fig2"][0], prog),
        ),
        (
            "fig3",
            "Fig. 3: strain scan across one pair's life",
            lambda: stage_fig3(j["aqs_main"][0], preset.fig3_points, j["fig3"][0], prog),
        ),
        (
            "dynamics",
            "Figs. 5-11: kick, Newtonian and damped dynamics",
            lambda: stage_dynamics(j["aqs_main"][0], preset, out, prog),
        ),
        ("laws", "Fig. 12: harmonic model, smooth and abrupt laws", lambda: stage_laws(preset, prog, out)),
        (
            "bench",
            f"per-step costs at N = {preset.bench_n} (full-run estimate)",
            lambda: stage_bench(preset.bench_n, j["bench"][0], prog, PRESETS["full"].main),
        ),
    ]
    todo = [t for t in todo if (t[0] != "bench" or preset.bench_n) and need(t[0])]
    est = stage_estimates(preset)
    # the plan ends with the report stage, which reproduce() runs after these
    prog.plan([(title, est[key]) for key, title, _ in todo] + [(REPORT_STAGE, est["report"])])
    for _, title, run in todo:
        with prog.stage(title):
            run()


REPORT_STAGE = "figures and report"


def reproduce(
    out: str, preset: str | Preset = "quick", from_existing: bool = False, stream=None, progress: bool = True
) -> dict:
    """Compute (or reuse) the data, draw every figure, write DIR/report.md.
    Returns the measured numbers (a dict per figure). Every stage shows its
    progress and time left on `stream` (default stdout; a bar on a terminal,
    a line every 30 s otherwise); progress=False: no output."""
    preset = PRESETS[preset] if isinstance(preset, str) else preset
    prog = Stages(stream=stream, enabled=progress)
    prog.say(f"granstab reproduce: preset {preset.name!r}, output {out}")
    with single_threaded_blas():
        compute(preset, out, prog, from_existing)
        with prog.stage(REPORT_STAGE):
            results = write_report(preset, out, prog)
    prog.say(f"finished in {format_seconds(prog.elapsed())}: {os.path.join(out, FILES['report'])}")
    return results


# ============================================================== report
def _scene_rows(preset: Preset) -> list[str]:
    rows = ["| role | scene | strain grid |", "|---|---|---|"]
    for role, sc in (
        ("main AQS run (Figs. 3, 4, 5-11, 12)", preset.main),
        ("second AQS run (Figs. 1, 4)", preset.second),
        ("dense N = 10 scan (Fig. 2)", preset.fig2),
        ("contact laws (Fig. 12)", preset.laws),
    ):
        rows.append(f"| {role} | {sc.label()} | dγ = {sc.dgamma:g} to {sc.gamma_max:g} ({sc.steps} steps) |")
    return rows


def write_report(preset: Preset, out: str, prog: Stages) -> dict:
    from . import figures

    results = []
    failed = []
    bar = prog.bar(len(figures.ALL), "figures", unit="figure")
    for fn in figures.ALL:
        number = int(fn.__name__[3:])
        bar.set_postfix_str(f"Fig. {number}: {FIGURES[number][1]}")
        try:
            results.append(fn(out, preset))
        except Exception as exc:
            import traceback

            prog.say(f"Fig. {number} FAILED: {type(exc).__name__}: {exc}\n{traceback.format_exc().rstrip()}")
            failed.append(number)
            results.append(
                figures.FigureResult(
                    number,
                    FIGURES[number][1],
                    os.path.join(out, FIGURES[number][0]),
                    "(see the paper)",
                    [f"FAILED: {type(exc).__name__}: {exc}"],
                )
            )
        bar.update(1)
    bar.close()
    L = [
        f"# granstab reproduce: preset `{preset.name}`",
        "",
        "Chattoraj, Gendelman, Pica Ciamarra, Procaccia, *Noise Amplification in Frictional Systems: "
        "Oscillatory Instabilities*, Figs. 1-12, regenerated by `granstab reproduce"
        + (" --quick" if preset.name == "quick" else "")
        + "`. Every number below is measured from the files "
        "in this directory (AQS runs `aqs_*.h5`, trajectories `traj_*.h5`, scans `scan_*.h5`, `dynamics.h5`, "
        "`laws.h5`); `--from-existing` redraws from them. Seeds are fixed: the same command gives the same numbers "
        "(the timings at the end aside). Conventions: docs/physics.md of granstab (λ eigenvalues of D = M⁻¹K, "
        "ω = √λ, growth rate ω_i = Im √λ).",
        "",
        "## Scenes",
        "",
    ]
    L += _scene_rows(preset)
    L += [
        "",
        f"All relaxations: {RELAX.upper()} to max|f| < {TOL:g}; spectra: dense LAPACK of the reduced D "
        "(threshold for a complex pair from rounding and the residual force, granstab.spectrum); events bracketed "
        "by bisection to 1e-9 in strain.",
        "",
    ]
    try:
        k6 = next(r for r in results if r.number == 6).numbers
        k7 = next(r for r in results if r.number == 7).numbers
        k3 = next(r for r in results if r.number == 3).numbers
        k1 = next(r for r in results if r.number == 1).numbers
        k4 = next(r for r in results if r.number == 4).numbers
        L += [
            "## Key numbers",
            "",
            "| quantity | value |",
            "|---|---|",
            f"| γ_c1 of the Fig. 1 birth | {k1['gamma_c1']:.9f} ± {k1['gamma_c1_err']:.0e} |",
            f"| γ_c1, γ_c2 of the Fig. 3 pair | {k3['gamma_c1']:.9f}, {k3['gamma_c2']:.9f} |",
            f"| square-root exponent, median over all fitted events (real / complex side) | "
            f"{k4['all_real_median']:.3f} / {k4['all_complex_median']:.3f} |",
            f"| kicked pair: Im √λ | {k6['omega_i']:.6e} |",
            f"| growth rate fitted to M(t) | {k6['fit_M']:.6e} ± {k6['fit_M_err']:.1e} ({100 * k6['rel_M']:+.3f} %) |",
            f"| growth rate fitted to A(t) | {k6['fit_A']:.6e} ± {k6['fit_A_err']:.1e} ({100 * k6['rel_A']:+.3f} %) |",
            f"| end of the exponential growth t_end, M(t_end) | {k7['t_end']:.0f}, {k7['M_end']:.3e} |",
            f"| plateau level of M after the growth (paper: ~1e-7) | {k7['M_plateau']:.3e} |",
            f"| second instability onset (primary state) | {k7['t_second']:.0f} |"
            if np.isfinite(k7["t_second"])
            else "| second instability onset (primary state) | none within the run |",
            f"| σ_xy before → end | {k7['sxy0']:.4e} → {k7['sxy_end']:.4e} |",
            "",
        ]
    except (KeyError, TypeError, ValueError):
        L += ["## Key numbers", "", "(unavailable: a figure failed; see its section)", ""]
    for r in results:
        L += [f"## Figure {r.number}: {r.title}", "", f"**Paper.** {r.paper}", "", "**This run.**", ""]
        for line in r.measured:
            L.append(line if (line.startswith("|") or line == "") else f"- {line}")
        L += ["", f"![Figure {r.number}]({os.path.basename(r.png)})", ""]
    L += ["## What does not match the paper, and why", ""]
    diffs = [d for r in results for d in r.differences]
    if preset.name != "full":
        diffs.insert(
            0,
            f"Scene sizes: this is the `{preset.name}` preset (N = {preset.main.n} and {preset.second.n} "
            f"for the AQS runs instead of 500); small packings have fewer, faster pairs "
            f"(ω_i ~ 1e-3 to 1e-2 instead of the paper's 2.3e-5), so growth, plateau and second instability "
            "come within 1e4 time units.",
        )
    diffs.append(
        "Relaxation: FIRE 2.0 instead of the paper's overdamped dynamics (both reach max|f| < 5e-14 but "
        "follow different paths, so frictional histories, and hence exact strains, differ)."
    )
    L += [f"- {d}" for d in diffs]
    L += ["", "## Timings (these vary with the machine and its load)", ""]
    for name, sec in prog.seconds.items():
        L.append(f"- {name}: {sec:.1f} s")
    L.append(f"- wall time so far (all stages, before writing this report): {prog.elapsed():.1f} s")
    L += ["", "## The full run", ""]
    bench_path = os.path.join(out, FILES["bench"])
    if os.path.exists(bench_path):
        with open(bench_path) as fh:
            b = json.load(fh)
        from .storage import RunFile

        dm = RunFile(os.path.join(out, FILES["aqs_main"])).read()
        nev = len(dm["events"].get("kind", [])) if dm["events"] else 0
        rec = dm["records"]
        est = estimate_full(b, float(np.mean(rec["n_pairs"])), nev / preset.main.steps, preset.main.n)
        fp = PRESETS["full"]
        L += [
            f"`granstab reproduce` (no --quick) runs N = {fp.main.n} (μ = {fp.main.mu:g} and {fp.second.mu:g}), "
            f"{fp.main.steps} AQS steps each with dense spectra and bracketing, the three contact laws on "
            f"{fp.laws.steps} steps, Newtonian runs up to {fp.t_long_max:g} time units. Measured here at "
            f"N = {b['n']} (load average {b['load_before'][0]:.1f} on {os.cpu_count()} cores): relaxation per AQS "
            f"step {b['relax_step']:.3f} s, dense spectrum {b['dense_spectrum']:.2f} s, inverse-iteration "
            f"eigenvector {b['eigenvector']:.3f} s, bracketing probe {b['probe']:.3f} s, eigs_near "
            f"{b['eigs_near']:.3f} s, dynamics {1e3 * b['follow_per_time']:.2f} ms per time unit "
            f"({1e3 * b['follow_per_time_light']:.2f} ms with sparse contact records).",
            "",
            f"Scaling the quick run's {np.mean(rec['n_pairs']):.1f} pairs and {nev / preset.main.steps:.2f} events "
            f"per step by N gives ~{est['pairs_per_step']:.0f} pairs and ~{est['events_per_step']:.0f} events per "
            f"step at N = {fp.main.n}: {est['step']:.1f} s per AQS step plus {est['bracket_per_step']:.1f} s of "
            f"bracketing. Estimate: AQS runs {est['aqs'] / 60:.0f} min, contact laws {est['laws'] / 60:.0f} min, "
            f"Fig. 3 scan {est['fig3'] / 60:.1f} min, dynamics (upper bound) {est['dynamics'] / 60:.0f} min: "
            f"**about {est['total'] / 3600:.1f} h** in total (the help text says {FULL_TIME_ESTIMATE}). The "
            "bracketing of the many events of an N = 500 run and the dense spectra dominate; the pipeline runs "
            "BLAS on one thread (see single_threaded_blas), without which a shared machine makes each dense "
            "spectrum 20-40 times slower.",
            "",
        ]
    elif preset.name == "full":
        L += [f"This is the full run: {prog.elapsed() / 3600:.2f} h.", ""]
    else:
        L += [
            f"Not measured by the `{preset.name}` preset (the --quick run measures per-step costs at N = 500 and "
            f"writes the estimate here); expected {FULL_TIME_ESTIMATE}.",
            "",
        ]
    with open(os.path.join(out, FILES["report"]), "w") as fh:
        fh.write("\n".join(L))
    summary = {r.number: r.numbers for r in results}
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=1, default=float)
    if failed:
        raise RuntimeError(f"figures {failed} failed (the report was written without them); see the messages above")
    return summary


# ============================================================== command line
def configure_parser(parser):
    parser.description = HELP
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"small scenes (N = 10-64), 1-2 minutes, instead of the full run (N = 500, {FULL_TIME_ESTIMATE})",
    )
    parser.add_argument("--out", default="granstab-reproduce", help="output directory (default ./granstab-reproduce)")
    parser.add_argument(
        "--from-existing",
        action="store_true",
        help="reuse the run files already in --out (compute only what is missing), then redraw",
    )
    return parser


def run_command(args) -> int:
    try:
        reproduce(args.out, "quick" if args.quick else "full", from_existing=args.from_existing)
    except RuntimeError as exc:
        print(f"granstab reproduce: {exc}", file=sys.stderr)
        return 1
    return 0
