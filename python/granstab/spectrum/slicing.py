from __future__ import annotations

import math
import time
import warnings
from typing import Callable, NamedTuple

import numpy as np
import scipy.sparse.linalg as spla

from .checks import _count, _real
from .factor import _ShiftInvert
from .krylov import _block_krylov_schur
from .problem import StabilityProblem, _is_packing
from .result import Spectrum, _sorted

class SliceIncompleteWarning(RuntimeWarning):
    """slice_spectrum could not verify that it found every eigenvalue."""


class _Slice(NamedTuple):
    sigma: float
    radius: float        # every eigenvalue with |lambda - sigma| < radius is in lam
    lam: np.ndarray      # those eigenvalues
    solves: int
    restarts: int
    seconds: float


def _trust_radius(lam: np.ndarray, sigma: float, converged: np.ndarray):
    """Radius of the disc in which the list is complete: all eigenvalues nearer
    than the first unconverged one are found; the disc ends in the middle of
    the last clear gap of distances before the farthest, so that an eigenvalue
    tied in distance with the farthest (its conjugate, a near-degenerate
    partner ARPACK left out) never sits on the edge."""
    d = np.abs(lam - sigma)
    o = np.argsort(d, kind="stable")
    d, lam, converged = d[o], lam[o], converged[o]
    nconv = int(np.argmin(converged)) if not converged.all() else d.size
    d, lam = d[:nconv], lam[:nconv]
    if d.size < 2:
        return 0.0, lam[:0]
    gaps = np.diff(d)
    clear = np.flatnonzero(gaps > 1e-6 * d[-1])
    if clear.size == 0:
        return 0.0, lam[:0]
    i = clear[-1]
    rho = 0.5 * (d[i] + d[i + 1])
    return float(rho), lam[: i + 1]


def solve_slice(prob: StabilityProblem, sigma: float, nev: int, *, index: int = 0, seed: int = 0,
                factorize: Callable | None = None, solver: str = "krylov", block: int = 1,
                basis: int | None = None, tol: float = 1e-12) -> tuple[_Slice, float]:
    """One slice: the nev eigenvalues nearest the real shift sigma by
    shift-invert (one sparse LU of K - sigma M), and the radius of the disc
    around sigma in which that list is complete (_trust_radius). `index`
    numbers the slices of one slicing (it seeds the start vectors, so a
    slicing is reproducible). Returns (slice, seconds spent factoring)."""
    W = prob.translations if prob.translations.shape[1] else None
    tol_abs = tol * (prob.norm if prob.norm > 0 else 1.0)
    t0 = time.perf_counter()
    si = _ShiftInvert(prob.reduced, sigma, prob.norm, factorize, W, seed + index)
    t1 = time.perf_counter()
    rng = np.random.default_rng([seed, index])
    if solver == "krylov":
        bas = min(prob.n_free - 1, max(2 * nev, nev + 2 * block) if basis is None else basis)
        bas = max(bas, nev + block)
        lam, ok, restarts = _block_krylov_schur(si, si.n, nev, si.shift, block=block, basis=bas,
                                                tol_abs=tol_abs, rng=rng, W=W)
    else:
        v0 = rng.standard_normal(si.n)
        if W is not None:
            v0 -= W @ (W.T @ v0)
        ident = spla.LinearOperator((si.n, si.n), matvec=lambda x: x, dtype=float)
        op = spla.LinearOperator((si.n, si.n), matvec=si, dtype=float)
        try:
            lam = spla.eigs(ident, k=nev, sigma=si.shift, OPinv=op, v0=v0, tol=tol,
                            ncv=min(prob.n_free - 1, 2 * nev + 1), return_eigenvectors=False)
        except spla.ArpackNoConvergence as exc:
            lam = np.asarray(exc.eigenvalues)
        ok = np.ones(np.size(lam), bool)
        restarts = 0
    rho, inside = _trust_radius(np.asarray(lam, complex), si.shift, np.asarray(ok, bool))
    return _Slice(float(si.shift), rho, inside, si.solves, restarts, time.perf_counter() - t0), t1 - t0


#: a slice with trust radius rho certifies Re lambda in [sigma - ALPHA rho, sigma + ALPHA rho]
#: (the disc is at least sqrt(1 - ALPHA^2) rho = 0.6 rho high there).
ALPHA = 0.8
#: the next shift goes GAMMA * rho beyond the first uncovered point (overlap (ALPHA - GAMMA) rho).
GAMMA = 0.65


def _next_radius(s: "_Slice") -> float:
    """Predicted trust radius of the next slice to the right: the same number
    of eigenvalues at the density of the right half of this disc (the spectrum
    of a packing is far from uniform; a good guess saves fill-in shifts)."""
    right = int(np.sum(s.lam.real > s.sigma))
    if s.lam.size < 8 or right == 0:
        return s.radius
    return float(s.radius * np.clip(0.5 * s.lam.size / right, 0.5, 2.0))


def _default_k(n_free: int) -> int:
    return int(np.clip(round(1.2 * math.sqrt(n_free)), 24, 256))


def _largest_gap_boundary(values: np.ndarray, L: float, R: float) -> float:
    """The point of [L, R] farthest from every value (values: Re lambda of
    both neighbouring slices, so an eigenvalue and its copy from the other
    slice always fall on the same side)."""
    v = np.sort(values)
    cand = [L, R]
    if v.size >= 2:
        mids = 0.5 * (v[1:] + v[:-1])
        cand.extend(mids[(mids > L) & (mids < R)])
    cand = np.array(cand)
    if v.size == 0:
        return 0.5 * (L + R)
    j = np.clip(np.searchsorted(v, cand), 1, v.size - 1) if v.size > 1 else np.zeros(cand.size, int)
    dist = np.minimum(np.abs(cand - v[j]), np.abs(cand - v[np.maximum(j - 1, 0)]))
    return float(cand[np.argmax(dist)])


def _merge(slices: list, lo: float, hi: float, match_tol: float):
    """Partition [lo, hi] of Re lambda into cells, one per slice of a chain of
    overlapping trusted intervals, with the cell boundaries in the widest gaps
    of the eigenvalues both neighbours found; take each cell's eigenvalues from
    its slice only (no duplicates, none lost to rounding at a boundary). An
    eigenvalue whose Re lies in a cell but outside its owner's disc (large
    |Im|) is taken from whichever slice found it ("orphans", deduplicated by
    value). Returns (eigenvalues, end of the covered chain, overlap mismatches)."""
    if not slices:
        return np.zeros(0, complex), lo, 0
    a = np.array([s.sigma - ALPHA * s.radius for s in slices])
    bnd = np.array([s.sigma + ALPHA * s.radius for s in slices])
    chain = []
    x = lo
    cand = np.flatnonzero(a <= x)
    if cand.size == 0:
        return np.zeros(0, complex), lo, 0
    cur = int(cand[np.argmax(bnd[cand])])
    chain.append(cur)
    while bnd[cur] < hi:
        cand = np.flatnonzero((a <= bnd[cur]) & (bnd > bnd[cur]))
        if cand.size == 0:
            break
        cur = int(cand[np.argmax(bnd[cand])])
        chain.append(cur)
    end = min(float(bnd[chain[-1]]), hi)
    cuts = [lo]
    mismatches = 0
    for i, j in zip(chain[:-1], chain[1:]):
        L, R = max(a[j], cuts[-1]), bnd[i]
        vals = np.concatenate([slices[i].lam.real, slices[j].lam.real])
        cuts.append(_largest_gap_boundary(vals, L, R))
        si, sj = slices[i], slices[j]
        in_i = si.lam[(si.lam.real >= L) & (si.lam.real <= R) & (np.abs(si.lam - sj.sigma) < sj.radius * (1 - 1e-9))]
        in_j = sj.lam[(sj.lam.real >= L) & (sj.lam.real <= R) & (np.abs(sj.lam - si.sigma) < si.radius * (1 - 1e-9))]
        mismatches += int(in_i.size != in_j.size)
    cuts.append(end)
    out = []
    owners = []
    for c, s_idx in enumerate(chain):
        lam = slices[s_idx].lam
        x0, x1 = cuts[c], cuts[c + 1]
        last = c == len(chain) - 1
        sel = (lam.real >= x0) & ((lam.real <= x1) if last else (lam.real < x1))
        out.append(lam[sel])
        owners.append((x0, x1, slices[s_idx]))
    # orphans: found by some slice, outside the disc of their cell's owner
    cut_arr = np.array(cuts)
    orphans = []
    for s in slices:
        lam = s.lam[(s.lam.real >= lo) & (s.lam.real <= end)]
        if lam.size == 0:
            continue
        cell = np.clip(np.searchsorted(cut_arr, lam.real, side="right") - 1, 0, len(chain) - 1)
        for l, c in zip(lam, cell):
            owner = owners[c][2]
            if owner is not s and abs(l - owner.sigma) >= owner.radius:
                orphans.append(l)
    kept = []
    for l in orphans:
        if all(abs(l - q) > match_tol for q in kept):
            kept.append(l)
    lam = np.concatenate(out + [np.array(kept, complex)])
    return lam, end, mismatches


def slice_spectrum(K, mass_diagonal=None, band=None, k: int | None = None, factorize: Callable | None = None, *,
                   tol: float = 1e-12, seed: int = 0, solver: str = "krylov", block: int = 1,
                   basis: int | None = None, max_force: float | None = None, force_scale: float | None = None,
                   strict: bool = False, max_slices: int = 100_000, progress: Callable | None = None) -> Spectrum:
    """Eigenvalues of D with Re lambda in `band` (default: the whole spectrum)
    by spectrum slicing with shift-invert: real shifts sigma_s, one sparse LU of
    K - sigma_s M each, the k eigenvalues nearest each shift (block
    Krylov-Schur on (A - sigma_s)^-1, solver="krylov", or ARPACK,
    solver="arpack"). Slice s is complete inside the disc |lambda - sigma_s| <
    r_s (r_s: see _trust_radius) and is trusted for Re lambda within ALPHA r_s
    of sigma_s. Shifts are placed adaptively, left to right, each GAMMA r
    beyond the first point not yet covered (r from the previous slice; a gap
    left by a smaller disc gets a shift of its own), until the trusted
    intervals overlap and cover the band. The slices are then merged without
    duplicates (_merge). The two translations are deflated exactly and added
    as zeros, as are the removed empty DOFs.

    band None: from just below 0 (the first shift sits at -ZERO_SHIFT ||D||) to
    the Gershgorin bound of Re lambda, extended below when needed; the total
    count must equal the dimension: if it does not (an eigenvalue with |Im|
    larger than every disc above its Re), slices whose discs are not much
    higher than the largest |Im| found are redone with 2k, and if the count
    is still wrong a SliceIncompleteWarning is issued (ValueError if strict)
    and info["complete"] is False.

    K may be a Packing (then mass_diagonal is None; its max_force and median
    contact force enter the threshold). tol: target accuracy of each
    eigenvalue relative to ||D|| (it also enters the threshold). k: wanted
    eigenvalues per shift (default 1.2 sqrt(dim), clipped to [24, 256]): the
    discs must stay higher than the largest |Im lambda| (about 2e-3 ||D|| in
    sheared packings, independent of N), which sets a floor on k ~ N.
    block / basis: block size and basis of the Krylov-Schur solver (default
    1 and 2k: one cycle usually converges k + 15 % eigenvalues with 2k
    solves; OpenBLAS's skinny GEMM makes blocks of 2 to 8 no cheaper than
    single vectors). progress: called with each slice (sigma, radius, lam,
    solves, restarts, seconds) as it is done."""
    if mass_diagonal is None and not (_is_packing(K) or isinstance(K, StabilityProblem)):
        raise ValueError("mass_diagonal: required when K is a matrix")
    prob = StabilityProblem.of(K, mass_diagonal, max_force=max_force, force_scale=force_scale)
    tol = _real("tol", tol)
    if not 0 < tol < 1:
        raise ValueError(f"tol: must be in (0, 1), got {tol}")
    if solver not in ("krylov", "arpack"):
        raise ValueError(f"solver: expected 'krylov' or 'arpack', got {solver!r}")
    block = _count("block", block)
    n_full, red, W, n_free, norm = prob.n_full, prob.reduced, prob.translations, prob.n_free, prob.norm
    g_lo, g_hi = prob.gershgorin
    scale = norm if norm > 0 else 1.0
    whole = band is None
    if not whole:
        try:
            lo, hi = (float(band[0]), float(band[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"band: expected (lo, hi), got {band!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"band: expected finite lo < hi, got {band!r}")
    k = _default_k(n_free) if k is None else _count("k", k)
    if k > n_free - 2 - (block if solver == "krylov" else 0):
        raise ValueError(f"k: {k} is too large for the {n_free}-dimensional reduced problem "
                         f"(at most {max(n_free - 2 - block, 0)}); use dense_spectrum")
    tol_abs = tol * scale
    slices: list[_Slice] = []
    stats = dict(solves=0, restarts=0, factor_s=0.0, solve_s=0.0)

    def run(sigma: float, kk: int) -> _Slice:
        if len(slices) >= max_slices:
            raise RuntimeError(f"slice_spectrum: more than max_slices = {max_slices} shifts")
        s, factor_s = solve_slice(prob, sigma, kk, index=len(slices), seed=seed, factorize=factorize,
                                  solver=solver, block=block, basis=basis, tol=tol)
        stats["solves"] += s.solves
        stats["restarts"] += s.restarts
        stats["factor_s"] += factor_s
        stats["solve_s"] += s.seconds - factor_s
        slices.append(s)
        if progress is not None:
            progress(s)
        if s.radius <= 1e-14 * scale:
            raise RuntimeError(f"slice_spectrum: no converged disc at sigma = {s.sigma:.6g} (k = {kk} too small "
                               "for a cluster, or the solver did not converge)")
        return s

    def uncovered(lo_: float, hi_: float):
        ivs = sorted((s.sigma - ALPHA * s.radius, s.sigma + ALPHA * s.radius) for s in slices)
        x = lo_
        for a_, b_ in ivs:
            if a_ > x:
                return (x, min(a_, hi_)) if x < hi_ else None
            x = max(x, b_)
        return (x, hi_) if x < hi_ else None

    expected = n_full - W.shape[1] - red.zero_modes   # eigenvalues the slices must find
    match_tol = max(1e3 * tol_abs, 1e-9 * scale)
    k_cur = k
    if whole:
        s0 = run(0.0, k_cur)
        lo, hi = s0.sigma - ALPHA * s0.radius, g_hi
    rho_est = _next_radius(slices[-1]) if slices else None
    extended = False
    repaired = 0
    while True:
        gap = uncovered(lo, hi)
        if gap is None:
            if whole:
                lam, end, mism = _merge(slices, lo, hi, match_tol)
                if lam.size < expected and not extended and lo > g_lo:
                    lo, extended = g_lo, True      # something below the first disc: sweep down
                    continue
                if lam.size < expected and repaired < 3:
                    # redo the slices whose discs are not much higher than the largest |Im| found
                    hmax = float(np.abs(lam.imag).max()) if lam.size else 0.0
                    low = [s for s in slices if s.radius < 2.5 * hmax]
                    if low and k_cur < n_free // 2:
                        repaired += 1
                        k_cur = min(2 * k_cur, max(n_free - 2 - block, 1))
                        for s in low:
                            run(s.sigma, k_cur)
                        continue
            break
        x0, x1 = gap
        if rho_est is None:
            sig = x0
        elif x1 - x0 <= 2 * GAMMA * rho_est:
            sig = 0.5 * (x0 + x1)
        else:
            sig = x0 + GAMMA * rho_est
        s = run(sig, k_cur)
        rho_est = _next_radius(s)
        if whole and s.sigma + ALPHA * s.radius > 0.5 * (g_hi + s0.sigma):
            lam, end, mism = _merge(slices, lo, hi, match_tol)
            if lam.size == expected and uncovered(lo, end) is None:
                break
    lam, end, mism = _merge(slices, lo, hi, match_tol)
    found = int(lam.size)
    complete = True
    if whole:
        complete = found == expected
        band_out = (-math.inf, math.inf) if complete else (lo, end)
    else:
        lam = lam[(lam.real >= lo) & (lam.real <= hi)]
        band_out = (lo, hi)
        complete = end >= hi
    zeros = np.zeros(W.shape[1] + red.zero_modes)
    if not whole:
        zeros = zeros if lo <= 0.0 <= hi else zeros[:0]
    lam = np.concatenate([lam, zeros])
    info = dict(norm_bound=norm, gershgorin=(g_lo, g_hi), dimension=n_full, reduced_dimension=int(red.K.shape[0]),
                translations=int(W.shape[1]), slices=len(slices), k=k, k_final=k_cur, repaired=repaired,
                shifts=np.array([s.sigma for s in slices]), radii=np.array([s.radius for s in slices]),
                found=found, expected=expected if whole else None, complete=complete,
                overlap_mismatches=mism, solver=solver, **stats)
    if not complete:
        msg = (f"slice_spectrum: found {found} of {expected} eigenvalues" if whole
               else f"slice_spectrum: band covered only up to Re lambda = {end:.6g} < {hi:.6g}")
        if strict:
            raise ValueError(msg)
        warnings.warn(msg, SliceIncompleteWarning, stacklevel=2)
    tau = prob.threshold(accuracy=tol)
    return Spectrum(_sorted(lam), tau, "slice", band_out, red.zero_modes, info)
