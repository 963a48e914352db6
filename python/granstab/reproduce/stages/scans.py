"""Strain scans with eigenvectors: the dense N = 10 scan of Fig. 2 and the
fine scan across one pair's life of Fig. 3. Each writes one HDF5 file of
the modes it follows."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...prepare import random_packing
from ...progress import Stages
from ...spectrum import StabilityProblem, census, eigs_near, scalar_product
from ...spectrum.matching import mode_overlaps, nearest_mode, nearest_plane
from ...storage import RunData, open_file
from ..presets import SceneSpec
from ..runs import orthonormal, read_run, relax_to_tol, replay, strain_step
from .tracks import PairChoice, choose_pair_track


# ============================================================== Fig. 2 (N = 10)
@dataclass(frozen=True)
class DenseScan:
    """Every eigenvalue and right eigenvector of D at each strain of a scan."""

    gamma: np.ndarray  # (S,)
    eigenvalues: np.ndarray  # (S, 3N)
    vectors: np.ndarray  # (S, 3N, 3N), columns
    thresholds: np.ndarray  # (S,) the complex-pair threshold of each spectrum

    def complex_counts(self) -> np.ndarray:
        return np.array([np.count_nonzero(lam.imag > t) for lam, t in zip(self.eigenvalues, self.thresholds)])


def _dense_scan(spec: SceneSpec, prog: Stages) -> DenseScan:
    p = random_packing(spec.n, phi=spec.phi, seed=spec.seed, model=spec.model())
    relax_to_tol(p)
    nsteps = spec.steps
    dim = 3 * spec.n
    gam = np.zeros(nsteps + 1)
    lams = np.zeros((nsteps + 1, dim), complex)
    vecs = np.zeros((nsteps + 1, dim, dim), complex)
    thrs = np.zeros(nsteps + 1)
    with prog.bar(nsteps + 1, f"N = {spec.n} scan", unit="strain") as bar:
        for s in range(nsteps + 1):
            if s:
                p = strain_step(p, spec.dgamma)
            c = census(p, method="dense", vectors="all")
            gam[s], lams[s], vecs[s], thrs[s] = p.gamma, c.eigenvalues, c.vectors, c.threshold
            bar.update(1, postfix=f"gamma={p.gamma:.5f}")
    return DenseScan(gam, lams, vecs, thrs)


def _first_birth(scan: DenseScan, spec: SceneSpec) -> int:
    """The first strain index with more complex pairs than the one before."""
    up = np.flatnonzero(np.diff(scan.complex_counts()) > 0)
    if up.size == 0:
        raise ValueError(
            f"Fig. 2: no complex pair is born in the N = {spec.n} scan ({spec.label()}); "
            "choose another seed or a longer strain range"
        )
    return int(up[0] + 1)


def _colliding_modes(scan: DenseScan, sb: int) -> tuple[int, int]:
    """(fixed mode, partner): the two real modes one step before the birth at
    `sb` that span the newborn pair's plane, the lower branch first."""
    # the newborn pair at sb: the Im > 0 eigenvalue least like the pairs of sb - 1
    l_b, v_b, thr = scan.eigenvalues[sb], scan.vectors[sb], scan.thresholds[sb]
    prev, v_prev, thr_prev = scan.eigenvalues[sb - 1], scan.vectors[sb - 1], scan.thresholds[sb - 1]
    old = v_prev[:, prev.imag > thr_prev]
    cands = np.flatnonzero(l_b.imag > thr)
    score = [float(mode_overlaps(old, v_b[:, j]).max(initial=0.0)) for j in cands]
    jb = int(cands[int(np.argmin(score))])
    qb = orthonormal(np.column_stack([v_b[:, jb].real, v_b[:, jb].imag]))
    real = np.flatnonzero(np.abs(prev.imag) <= thr_prev)
    proj = np.array([np.linalg.norm(qb.T @ v_prev[:, j].real) / np.linalg.norm(v_prev[:, j].real) for j in real])
    two = real[np.argsort(-proj)[:2]]
    fixed = int(min(two, key=lambda j: prev[j].real))  # the lower branch is the fixed mode
    partner = int(max(two, key=lambda j: prev[j].real))
    return fixed, partner


def _follow_mode(vecs: np.ndarray, start: int, sb: int) -> np.ndarray:
    """The index of one mode at every strain, from `start` at sb - 1, by Hermitian overlap."""
    last = vecs.shape[0] - 1
    tr = np.zeros(last + 1, int)
    tr[sb - 1] = start
    for s in range(sb, last + 1):
        tr[s] = nearest_mode(vecs[s], vecs[s - 1][:, tr[s - 1]])
    for s in range(sb - 2, -1, -1):
        tr[s] = nearest_mode(vecs[s], vecs[s + 1][:, tr[s + 1]])
    return tr


def _scalar_products(scan: DenseScan, track: np.ndarray) -> np.ndarray:
    """(S, 3N): the followed mode's scalar product with every other mode (nan on itself)."""
    count, dim = scan.eigenvalues.shape
    sp = np.full((count, dim), np.nan)
    for s in range(count):
        u = scan.vectors[s][:, track[s]]
        for j in range(dim):
            if j != track[s]:
                sp[s, j] = scalar_product(u, scan.vectors[s][:, j])
    return sp


def stage_fig2(spec: SceneSpec, path: str, prog: Stages) -> None:
    """Dense eigenvectors of D at every strain of an N = 10 AQS scan; a mode
    of the first collision is followed by Hermitian overlap, and its scalar
    products with all other modes are stored."""
    scan = _dense_scan(spec, prog)
    lams, thrs, dim, count = scan.eigenvalues, scan.thresholds, 3 * spec.n, scan.gamma.size
    sb = _first_birth(scan, spec)
    m0, partner0 = _colliding_modes(scan, sb)
    track = _follow_mode(scan.vectors, m0, sb)
    partner = _follow_mode(scan.vectors, partner0, sb)
    # on the complex side both follow the pair; the partner is the conjugate of the fixed mode there
    for s in range(count):
        if partner[s] == track[s]:
            lam_s = lams[s][track[s]]
            partner[s] = int(np.argmin(np.abs(lams[s] - np.conj(lam_s)) + (np.arange(dim) == track[s])))
    sp = _scalar_products(scan, track)
    cx = np.array([abs(lams[s][track[s]].imag) > thrs[s] for s in range(count)])
    after = np.flatnonzero(~cx[sb:])
    sd = int(sb + after[0]) if after.size else -1
    with open_file(path, "w") as f:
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
        f["gamma"], f["eigenvalues"], f["scalar_products"] = scan.gamma, lams, sp
        f["track"], f["partner"] = track, partner
        f["n_complex"], f["fixed_complex"] = scan.complex_counts(), cx
    gam = scan.gamma
    prog.say(
        f"  N = {spec.n} scan: {count} strains, fixed mode m = {m0 + 1} (of {dim}), pair born at "
        f"gamma = {gam[sb]:.5f}" + (f", dies at {gam[sd]:.5f}" if sd >= 0 else ", alive at the end")
    )


# ============================================================== Fig. 3
@dataclass(frozen=True)
class NearScan:
    """The eigenvalues of D nearest the pair (with right eigenvectors) along a fine strain scan."""

    gamma: np.ndarray
    values: list  # per strain: (k,) complex
    vectors: list  # per strain: (3N, k)
    thresholds: list
    step_size: float
    start_step: int
    replay_identical: bool


@dataclass(frozen=True)
class PairPath:
    """The two colliding modes followed along a NearScan."""

    lam1: np.ndarray
    lam2: np.ndarray
    scalar_product: np.ndarray
    is_complex: np.ndarray
    match: np.ndarray  # subspace score of each choice against the previous one


def _pair_curve(run: RunData, pair: PairChoice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gamma, Re lambda, Im lambda) of the pair on the AQS grid, with its two collisions at Im = 0."""
    b, de = pair.birth, pair.death
    pairs = run["pairs"]
    sel = pairs["track"] == pair.track
    tg = np.concatenate([[float(b["gamma_c"])], pairs["gamma"][sel], [float(de["gamma_c"])]])
    tre = np.concatenate([[b["lam_c"]], pairs["re"][sel], [de["lam_c"]]])
    tim = np.concatenate([[0.0], pairs["im"][sel], [0.0]])
    return tg, tre, tim


def _near_scan(main_path: str, run: RunData, pair: PairChoice, npoints: int, prog: Stages) -> NearScan:
    dg = float(run["protocol"]["dgamma"])
    g1, g2 = float(pair.birth["gamma_c"]), float(pair.death["gamma_c"])
    margin = 0.3 * (g2 - g1)
    s0 = int(math.floor(max(g1 - margin, 0.0) / dg + 1e-9))
    s0 = min(s0, int(pair.birth["step"]) - 1)
    p, same = replay(main_path, s0)
    h = (g2 + margin - p.gamma) / npoints
    tg, tre, _ = _pair_curve(run, pair)
    k = 8
    gam, vals, vecs, thrs = [], [], [], []
    with prog.bar(npoints + 1, "pair scan", unit="strain") as bar:
        for i in range(npoints + 1):
            if i:
                p = strain_step(p, h)
            prob = StabilityProblem.of(p)
            sigma = float(np.interp(p.gamma, tg, tre))
            res = eigs_near(prob, None, sigma, k=min(k, prob.near_limit()))
            gam.append(p.gamma)
            vals.append(res.eigenvalues)
            vecs.append(res.vectors)
            thrs.append(prob.threshold())
            bar.update(1, postfix=f"gamma={p.gamma:.6f}")
    return NearScan(np.array(gam), vals, vecs, thrs, h, s0, same)


@dataclass(frozen=True)
class PlaneOption:
    """A candidate for the pair at one strain: a complex eigenvector's plane or two real modes' plane."""

    basis: np.ndarray  # orthonormal (3N, 2)
    lam1: complex
    lam2: complex
    scalar_product: float
    is_complex: bool


def _plane_options(lam: np.ndarray, v: np.ndarray, thr: float) -> list[PlaneOption]:
    """Every candidate for the pair at one strain: each complex eigenvector's
    plane, and each two real modes' plane."""
    out = []
    for a in np.flatnonzero(lam.imag > thr):
        basis = orthonormal(np.column_stack([v[:, a].real, v[:, a].imag]))
        out.append(PlaneOption(basis, lam[a], np.conj(lam[a]), scalar_product(v[:, a], np.conj(v[:, a])), True))
    real = np.flatnonzero(np.abs(lam.imag) <= thr)
    for x in range(real.size):
        for y in range(x + 1, real.size):
            a, c = real[x], real[y]
            if lam[a] == 0 or lam[c] == 0:
                continue
            la, lc = sorted([lam[a].real, lam[c].real])
            basis = orthonormal(np.column_stack([v[:, a].real, v[:, c].real]))
            out.append(PlaneOption(basis, complex(la), complex(lc), scalar_product(v[:, a].real, v[:, c].real), False))
    return out


def _follow_pair(scan: NearScan, run: RunData, pair: PairChoice) -> PairPath:
    """The pair as the 2-D invariant subspace best overlapping the previous
    one, outward from the middle of its life."""
    gam, vals, vecs, thrs = scan.gamma, scan.values, scan.vectors, scan.thresholds
    g1, g2 = float(pair.birth["gamma_c"]), float(pair.death["gamma_c"])
    tg, tre, tim = _pair_curve(run, pair)
    # start in the middle of the life: the complex eigenvalue nearest the tracked one
    imid = int(np.argmin(np.abs(gam - 0.5 * (g1 + g2))))
    lam_mid = complex(np.interp(gam[imid], tg, tre), np.interp(gam[imid], tg, tim))
    cx = np.flatnonzero(vals[imid].imag > thrs[imid])
    if cx.size == 0:
        raise ValueError("Fig. 3: the pair is not complex in the middle of its life on the scan's path")
    j = int(cx[np.argmin(np.abs(vals[imid][cx] - lam_mid))])
    n_pts = gam.size
    lam1, lam2 = np.zeros(n_pts, complex), np.zeros(n_pts, complex)
    sp, is_cx, score = np.zeros(n_pts), np.zeros(n_pts, bool), np.zeros(n_pts)
    q_mid = orthonormal(np.column_stack([vecs[imid][:, j].real, vecs[imid][:, j].imag]))
    for direction in (range(imid, n_pts), range(imid, -1, -1)):
        q = q_mid
        for i in direction:
            opts = _plane_options(vals[i], vecs[i], thrs[i])
            k, score[i] = nearest_plane(q, [o.basis for o in opts])
            best = opts[k]
            lam1[i], lam2[i], sp[i], is_cx[i] = best.lam1, best.lam2, best.scalar_product, best.is_complex
            q = best.basis
    return PairPath(lam1, lam2, sp, is_cx, score)


def _complex_windows(is_complex: np.ndarray) -> np.ndarray:
    """(k, 2) first and last index of each run of consecutive complex points."""
    on = np.flatnonzero(is_complex)
    if not on.size:
        return np.zeros((0, 2), int)
    runs = np.split(on, np.flatnonzero(np.diff(on) > 1) + 1)
    return np.array([[r[0], r[-1]] for r in runs])


def _own_window(windows: np.ndarray, gamma: np.ndarray, middle: float):
    """The window of the followed pair: the one holding the scan point
    nearest the middle of its bracketed life (None: complex nowhere there).
    The subspace following can pass through other pairs' windows before
    and after it."""
    i = int(np.argmin(np.abs(gamma - middle)))
    for w in windows:
        if w[0] <= i <= w[1]:
            return w
    return None


def stage_fig3(main_path: str, npoints: int, path: str, prog: Stages) -> None:
    """A fine AQS scan across one pair's life (gamma_c1 - margin .. gamma_c2 +
    margin) from the replayed run; at each strain the 8 eigenvalues of D
    nearest the pair's real part with right eigenvectors (ARPACK
    shift-invert). The two colliding modes are followed as the 2-D invariant
    subspace best overlapping the previous one (a complex pair, or two real
    modes), outward from the middle of the life. Its own window is the run
    of complex points holding the middle; the others are stored as
    `windows` (strain ranges of every run)."""
    run = read_run(main_path)
    pair = choose_pair_track(run)
    b, de = pair.birth, pair.death
    g1, g2 = float(b["gamma_c"]), float(de["gamma_c"])
    scan = _near_scan(main_path, run, pair, npoints, prog)
    path_ = _follow_pair(scan, run, pair)
    gam = scan.gamma
    windows = _complex_windows(path_.is_complex)
    own = _own_window(windows, gam, 0.5 * (g1 + g2))
    on = np.arange(own[0], own[1] + 1) if own is not None else np.zeros(0, int)
    with open_file(path, "w") as f:
        f.attrs.update(
            dict(
                track=pair.track,
                clean=pair.clean,
                gamma_c1=g1,
                gamma_c2=g2,
                gamma_c1_err=0.5 * (b["gamma_hi"] - b["gamma_lo"]),
                gamma_c2_err=0.5 * (de["gamma_hi"] - de["gamma_lo"]),
                step_size=scan.step_size,
                replay_identical=scan.replay_identical,
                start_step=scan.start_step,
                scan_birth=float(gam[on[0]]) if on.size else np.nan,
                scan_death=float(gam[on[-1]]) if on.size else np.nan,
                n=int(run["scene"]["n"]),
                mu=float(run["scene"]["mu"]),
            )
        )
        f["gamma"], f["lam1"], f["lam2"] = gam, path_.lam1, path_.lam2
        f["scalar_product"], f["complex"], f["match"] = path_.scalar_product, path_.is_complex, path_.match
        f["windows"] = gam[windows] if windows.size else np.zeros((0, 2))
        f["track_gamma"], f["track_re"], f["track_im"] = _pair_curve(run, pair)
    prog.say(
        f"  pair {pair.track}: gamma_c1 = {g1:.6f}, gamma_c2 = {g2:.6f}; scan of {gam.size} strains "
        f"(step {scan.step_size:.2e}), complex on the scan from {gam[on[0]]:.6f} to {gam[on[-1]]:.6f}"
        if on.size
        else "  no complex point"
    )
