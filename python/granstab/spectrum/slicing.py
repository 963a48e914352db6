"""Spectrum slicing: every eigenvalue in a band of Re lambda, or the k lowest,
by shift-invert at many real shifts, with completeness checks.

Two checks say whether a slicing can have missed something:
- the discs: slice s finds every eigenvalue with |lambda - sigma_s| < r_s
  (_trust_radius) and is trusted for Re lambda within ALPHA r_s of sigma_s;
- the determinant sign: for real K and M, det(K - sigma M) = det(M)
  prod(lambda_i - sigma), and a complex pair contributes |lambda - sigma|^2 > 0,
  so sign det(K - sigma M) = (-1)^(number of REAL eigenvalues below sigma).
  The LU of each shift gives that sign for free (determinant_sign); the real
  eigenvalues the slices found below each shift must have its parity
  (parity_checks). Complex pairs escape it: for them only the discs speak.
For the k lowest (lowest_by_slicing) a floor is proven as well: every Re lambda
is at least the lowest eigenvalue of the symmetric pencil (K + K^T) / 2 - a M
(Bendixson: Re x*Kx = x*(K + K^T)/2 x), whose inertia an LDL^T factorization
counts exactly (symmetric_inertia).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from .. import linalg
from ..errors import ConvergenceError, InvalidInput
from .checks import _count, _real
from .factor import _ShiftInvert
from .krylov import _block_krylov_schur
from .problem import StabilityProblem, _is_packing
from .result import Spectrum, _sorted, _Unpackable


class SliceIncompleteWarning(RuntimeWarning):
    """slice_spectrum could not verify that it found every eigenvalue."""


#: a slice with trust radius rho certifies Re lambda in [sigma - ALPHA rho, sigma + ALPHA rho]
#: (the disc is at least sqrt(1 - ALPHA^2) rho = 0.6 rho high there).
ALPHA = 0.8
#: the next shift goes GAMMA * rho beyond the first uncovered point (overlap (ALPHA - GAMMA) rho).
GAMMA = 0.65


@dataclass(frozen=True, eq=False)
class _Slice:
    """One shift of a slicing and what its solve certified."""

    sigma: float
    radius: float  # every eigenvalue with |lambda - sigma| < radius is in lam
    lam: np.ndarray  # those eigenvalues
    solves: int
    restarts: int
    seconds: float
    sign: int | None = None  # sign det(K_r - sigma M_r) (determinant_sign), None if unknown
    solve_s: float = 0.0  # seconds in the solves (the rest of seconds - factor: orthogonalization)
    nev: int = 0  # eigenvalues asked of the solver
    alpha: float = ALPHA  # trusted for Re lambda within alpha * radius of sigma


# --------------------------------------------------------- determinant sign
def _permutation_parity(p: np.ndarray) -> int:
    """0 for an even permutation, 1 for an odd one: n - (number of cycles), mod 2."""
    n = int(p.size)
    if n == 0:
        return 0
    g = sp.csr_matrix((np.ones(n), (np.arange(n), np.asarray(p))), shape=(n, n))
    cycles = connected_components(g, directed=True, connection="weak")[0]
    return (n - cycles) % 2


def _superlu_of(fac):
    """The scipy SuperLU object whose determinant equals that of the factored
    matrix (through granstab.linalg.Factorization and its symmetric METIS
    permutation, which leaves the determinant unchanged), or None."""
    for _ in range(3):
        if isinstance(fac, spla.SuperLU):
            return fac
        if hasattr(fac, "lu") and hasattr(fac, "perm"):  # linalg._StaticLU: A[p][:, p]
            fac = fac.lu
        elif hasattr(fac, "_solver"):  # linalg.Factorization
            fac = fac._solver
        else:
            return None
    return fac if isinstance(fac, spla.SuperLU) else None


def determinant_sign(factorization) -> int | None:
    """sign det(C) (+1 or -1; 0 for a zero pivot) of a matrix C from its sparse
    LU: a _ShiftInvert (then C = K_r - shift M_r), a scipy SuperLU, a
    granstab.linalg.Factorization on SuperLU, or anything with a
    `determinant_sign()` method. SuperLU factors Pr C Pc = L U with L unit
    lower triangular, so sign det C = sign(perm_r) sign(perm_c) prod sign U_ii.
    None when the factorization does not expose its factors (faer)."""
    fac = getattr(factorization, "fac", factorization)
    if hasattr(fac, "determinant_sign"):
        return int(fac.determinant_sign())
    lu = _superlu_of(fac)
    if lu is None:
        return None
    d = lu.U.diagonal()
    if np.iscomplexobj(d):
        raise InvalidInput("factorization: the determinant sign is defined for real matrices only")
    if not np.all(np.isfinite(d)) or np.any(d == 0):
        return 0
    odd = int(np.count_nonzero(d < 0)) + _permutation_parity(lu.perm_r) + _permutation_parity(lu.perm_c)
    return -1 if odd % 2 else 1


def symmetric_inertia(prob: StabilityProblem, a: float) -> int | None:
    """Number of eigenvalues below `a` of the symmetric pencil ((K_r + K_r^T)/2,
    M_r), by Sylvester's law of inertia on an LDL^T (SuperLU in symmetric mode
    with diagonal pivots, row and column orders equal, so U = D L^T). When it
    is 0 no eigenvalue of D has Re lambda < a (Bendixson). None when SuperLU
    had to leave the diagonal (the count would not be an inertia)."""
    K = prob.reduced.K
    H = (0.5 * (K + K.T) - a * sp.diags(prob.reduced.mass)).tocsr()
    p = linalg.metis_order(H)
    try:
        lu = spla.splu(
            H[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
        )
    except RuntimeError:  # exactly singular: a is an eigenvalue of the pencil
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    d = lu.U.diagonal()
    if not np.all(np.isfinite(d)):
        return None
    return int(np.count_nonzero(d < 0))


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


class _TimedOperator:
    """The shift-invert operator, timing its solves (the profile of a slicing)."""

    def __init__(self, si: _ShiftInvert):
        self.si, self.seconds = si, 0.0

    def __call__(self, X):
        t = time.perf_counter()
        Y = self.si(X)
        self.seconds += time.perf_counter() - t
        return Y


def solve_slice(
    prob: StabilityProblem,
    sigma: float,
    nev: int,
    *,
    index: int = 0,
    seed: int = 0,
    factorize: Callable | None = None,
    solver: str = "krylov",
    block: int = 1,
    basis: int | None = None,
    tol: float = 1e-12,
    sign: bool = False,
) -> tuple[_Slice, float]:
    """One slice: the nev eigenvalues nearest the real shift sigma by
    shift-invert (one sparse LU of K - sigma M), and the radius of the disc
    around sigma in which that list is complete (_trust_radius). `index`
    numbers the slices of one slicing (it seeds the start vectors, so a
    slicing is reproducible). sign: also the sign of det(K_r - sigma M_r) at
    the shift actually used (determinant_sign). Returns (slice, seconds spent
    factoring)."""
    W = prob.translations if prob.translations.shape[1] else None
    tol_abs = tol * (prob.norm if prob.norm > 0 else 1.0)
    t0 = time.perf_counter()
    si = _ShiftInvert(prob.reduced, sigma, prob.norm, factorize, W, seed + index)
    det_sign = determinant_sign(si) if sign else None
    t1 = time.perf_counter()
    rng = np.random.default_rng([seed, index])
    op = _TimedOperator(si)
    if solver == "krylov":
        bas = min(prob.n_free - 1, max(2 * nev, nev + 2 * block) if basis is None else basis)
        bas = max(bas, nev + block)
        lam, ok, restarts = _block_krylov_schur(
            op, si.n, nev, si.shift, block=block, basis=bas, tol_abs=tol_abs, rng=rng, W=W
        )
    else:
        v0 = rng.standard_normal(si.n)
        if W is not None:
            v0 -= W @ (W.T @ v0)
        ident = spla.LinearOperator((si.n, si.n), matvec=lambda x: x, dtype=float)
        lin = spla.LinearOperator((si.n, si.n), matvec=op, dtype=float)
        try:
            lam = spla.eigs(
                ident,
                k=nev,
                sigma=si.shift,
                OPinv=lin,
                v0=v0,
                tol=tol,
                ncv=min(prob.n_free - 1, 2 * nev + 1),
                return_eigenvectors=False,
            )
        except spla.ArpackNoConvergence as exc:
            lam = np.asarray(exc.eigenvalues)
        ok = np.ones(np.size(lam), bool)
        restarts = 0
    rho, inside = _trust_radius(np.asarray(lam, complex), si.shift, np.asarray(ok, bool))
    out = _Slice(
        float(si.shift), rho, inside, si.solves, restarts, time.perf_counter() - t0, det_sign, op.seconds, int(nev)
    )
    return out, t1 - t0


def _next_radius(s: _Slice, count: int | None = None) -> float:
    """Predicted trust radius of the next slice to the right: `count`
    eigenvalues (default: as many as this slice found) at the density of the
    right half of this disc (the spectrum of a packing is far from uniform; a
    good guess saves fill-in shifts)."""
    right = int(np.sum(s.lam.real > s.sigma))
    if s.lam.size < 8 or right == 0:
        return s.radius
    count = s.lam.size if count is None else count
    return float(s.radius * np.clip(0.5 * count / right, 0.5, 2.0))


def _default_k(n_free: int) -> int:
    return int(np.clip(round(1.2 * math.sqrt(n_free)), 24, 256))


def _largest_gap_boundary(values: np.ndarray, L: float, R: float) -> float:
    """The point of [L, R] farthest from every value (values: Re lambda of
    both neighbouring slices, so an eigenvalue and its copy from the other
    slice always fall on the same side)."""
    v = np.sort(values)
    points = [L, R]
    if v.size >= 2:
        mids = 0.5 * (v[1:] + v[:-1])
        points.extend(mids[(mids > L) & (mids < R)])
    cand = np.array(points)
    if v.size == 0:
        return 0.5 * (L + R)
    j = np.clip(np.searchsorted(v, cand), 1, v.size - 1) if v.size > 1 else np.zeros(cand.size, dtype=np.int64)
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
    a = np.array([s.sigma - s.alpha * s.radius for s in slices])
    bnd = np.array([s.sigma + s.alpha * s.radius for s in slices])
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
        for x, c in zip(lam, cell):
            owner = owners[c][2]
            if owner is not s and abs(x - owner.sigma) >= owner.radius:
                orphans.append(x)
    kept: list[complex] = []
    for x in orphans:
        if all(abs(x - q) > match_tol for q in kept):
            kept.append(x)
    lam = np.concatenate(out + [np.array(kept, complex)])
    return lam, end, mismatches


def slice_spectrum(
    K,
    mass_diagonal=None,
    band=None,
    k: int | None = None,
    factorize: Callable | None = None,
    *,
    tol: float = 1e-12,
    seed: int = 0,
    solver: str = "krylov",
    block: int = 1,
    basis: int | None = None,
    max_force: float | None = None,
    force_scale: float | None = None,
    strict: bool = False,
    max_slices: int = 100_000,
    progress: Callable | None = None,
) -> Spectrum:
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
    and info["complete"] is False. A band is checked by the determinant
    sign at its shifts as well (parity_checks, in info["parity"]): a failed
    check redoes the slices on both sides with 2k once, and if it still
    fails the band is incomplete. The whole spectrum records those checks;
    its exact count is the stronger test.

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
        raise InvalidInput("mass_diagonal: required when K is a matrix")
    prob = StabilityProblem.of(K, mass_diagonal, max_force=max_force, force_scale=force_scale)
    tol = _real("tol", tol)
    if not 0 < tol < 1:
        raise InvalidInput(f"tol: must be in (0, 1), got {tol}")
    if solver not in ("krylov", "arpack"):
        raise InvalidInput(f"solver: expected 'krylov' or 'arpack', got {solver!r}")
    block = _count("block", block)
    n_full, red, W, n_free, norm = prob.n_full, prob.reduced, prob.translations, prob.n_free, prob.norm
    g_lo, g_hi = prob.gershgorin
    scale = norm if norm > 0 else 1.0
    whole = band is None
    if not whole:
        try:
            lo, hi = (float(band[0]), float(band[1]))
        except (TypeError, ValueError, IndexError):
            raise InvalidInput(f"band: expected (lo, hi), got {band!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InvalidInput(f"band: expected finite lo < hi, got {band!r}")
    k = _default_k(n_free) if k is None else _count("k", k)
    if k > n_free - 2 - (block if solver == "krylov" else 0):
        raise InvalidInput(
            f"k: {k} is too large for the {n_free}-dimensional reduced problem "
            f"(at most {max(n_free - 2 - block, 0)}); use dense_spectrum"
        )
    tol_abs = tol * scale
    slices: list[_Slice] = []
    stats = dict(solves=0, restarts=0, factor_s=0.0, solve_s=0.0)

    def run(sigma: float, kk: int) -> _Slice:
        if len(slices) >= max_slices:
            raise ConvergenceError(f"slice_spectrum: more than max_slices = {max_slices} shifts")
        s, factor_s = solve_slice(
            prob,
            sigma,
            kk,
            index=len(slices),
            seed=seed,
            factorize=factorize,
            solver=solver,
            block=block,
            basis=basis,
            tol=tol,
            sign=True,
        )
        stats["solves"] += s.solves
        stats["restarts"] += s.restarts
        stats["factor_s"] += factor_s
        stats["solve_s"] += s.seconds - factor_s
        slices.append(s)
        if progress is not None:
            progress(s)
        if s.radius <= 1e-14 * scale:
            raise ConvergenceError(
                f"slice_spectrum: no converged disc at sigma = {s.sigma:.6g} (k = {kk} too small "
                "for a cluster, or the solver did not converge)"
            )
        return s

    def uncovered(lo_: float, hi_: float):
        ivs = sorted((s.sigma - ALPHA * s.radius, s.sigma + ALPHA * s.radius) for s in slices)
        x = lo_
        for a_, b_ in ivs:
            if a_ > x:
                return (x, min(a_, hi_)) if x < hi_ else None
            x = max(x, b_)
        return (x, hi_) if x < hi_ else None

    expected = n_full - W.shape[1] - red.zero_modes  # eigenvalues the slices must find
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
                    lo, extended = g_lo, True  # something below the first disc: sweep down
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
    checks = parity_checks([s for s in slices if lo <= s.sigma < end], lam, W.shape[1], scale, bottom=whole)
    failed = [s for s in slices if any(c["ok"] is False and s.sigma in (c["a"], c["b"]) for c in checks)]
    if failed and not whole:  # a band: redo the slices around a failed check once, with 2k
        repaired += 1
        for s in failed:
            run(s.sigma, min(2 * s.nev, max(n_free - 2 - block, 1)))
        lam, end, mism = _merge(slices, lo, hi, match_tol)
        checks = parity_checks([s for s in slices if lo <= s.sigma < end], lam, W.shape[1], scale, bottom=False)
    parity_ok = all(c["ok"] is not False for c in checks)
    found = int(lam.size)
    if whole:  # the count is exact; the parity checks are recorded
        complete = found == expected
        band_out = (-math.inf, math.inf) if complete else (lo, end)
    else:
        lam = lam[(lam.real >= lo) & (lam.real <= hi)]
        band_out = (lo, hi)
        complete = end >= hi and parity_ok
    zeros = np.zeros(W.shape[1] + red.zero_modes)
    if not whole:
        zeros = zeros if lo <= 0.0 <= hi else zeros[:0]
    lam = np.concatenate([lam, zeros])
    info = dict(
        norm_bound=norm,
        gershgorin=(g_lo, g_hi),
        dimension=n_full,
        reduced_dimension=int(red.K.shape[0]),
        translations=int(W.shape[1]),
        slices=len(slices),
        k=k,
        k_final=k_cur,
        repaired=repaired,
        shifts=np.array([s.sigma for s in slices]),
        radii=np.array([s.radius for s in slices]),
        found=found,
        expected=expected if whole else None,
        complete=complete,
        overlap_mismatches=mism,
        solver=solver,
        parity=checks,
        parity_ok=parity_ok,
        **stats,
    )
    if not complete:
        msg = (
            f"slice_spectrum: found {found} of {expected} eigenvalues"
            if whole
            else f"slice_spectrum: band covered only up to Re lambda = {end:.6g} < {hi:.6g}"
            if end < hi
            else "slice_spectrum: a determinant-sign parity check failed (a real eigenvalue is missing)"
        )
        if strict:
            raise ValueError(msg)
        warnings.warn(msg, SliceIncompleteWarning, stacklevel=2)
    tau = prob.threshold(accuracy=tol)
    return Spectrum(_sorted(lam), tau, "slice", band_out, red.zero_modes, info)


# ------------------------------------------------------------ parity checks
#: a real eigenvalue nearer a shift than this (relative to ||D||) makes its sign check inconclusive.
AMBIGUOUS = 1e-9


def parity_checks(
    slices, lam: np.ndarray, translations: int = 0, scale: float = 1.0, bottom: bool = True
) -> list[dict]:
    """The determinant-sign checks of a slicing whose list `lam` holds every
    eigenvalue below the highest shift checked (the translations aside: they
    are exact zeros of K_r, counted below a positive shift). For each
    neighbouring pair of shifts a < b with known signs: the number of real
    eigenvalues found in (a, b) must have the parity of sign det(K_r - a M_r)
    * sign det(K_r - b M_r); the lowest shift is checked against the count
    below it (-1 to the count is the sign). Each check is a dict (a, b, found,
    sign, ok); ok is None when a real eigenvalue lies within AMBIGUOUS ||D||
    of a shift (its side is then a rounding question) or a sign is 0.
    bottom=False: `lam` starts at some Re lambda = lo below the lowest shift
    (a band), so only neighbouring shifts are compared."""
    real = np.sort(np.asarray(lam).real[np.asarray(lam).imag == 0])
    shifts = sorted((s for s in slices if s.sign is not None), key=lambda s: s.sigma)
    uniq: list[_Slice] = []
    for s in shifts:  # a repaired slice repeats its shift (and its sign)
        if not uniq or s.sigma != uniq[-1].sigma:
            uniq.append(s)

    def below(x):
        return int(np.searchsorted(real, x)) + (translations if x > 0 else 0)

    def unclear(x):
        return real.size > 0 and float(np.min(np.abs(real - x))) < AMBIGUOUS * scale

    signed = [(s.sigma, int(s.sign)) for s in uniq if s.sign is not None]
    out = []
    prev: tuple[float, int] | None = None
    for sigma, sign_b in signed:
        if prev is None and not bottom:
            prev = (sigma, sign_b)
            continue
        a, sign_a = (-math.inf, 1) if prev is None else prev
        found = below(sigma) - (0 if prev is None else below(a))
        sign = sign_a * sign_b
        ok = None if (sign == 0 or unclear(sigma) or (prev is not None and unclear(a))) else ((-1) ** found == sign)
        out.append(dict(a=a, b=sigma, found=found, sign=sign, ok=ok))
        prev = (sigma, sign_b)
    return out


# ------------------------------------------------------------ the k lowest
#: eigenvalues asked per shift by lowest_by_slicing, block size and basis / nev of its Krylov-Schur
#: (benchmarks/bench_slicing.py: at 3N = 3e4 the factorization is cheap against the orthogonalization
#: of a large basis, so many moderate slices beat a few large ones).
LOWEST_PER_SHIFT = 120
LOWEST_BLOCK = 8
LOWEST_BASIS = 3.0
#: a slice is redone with twice the vectors when its disc, at the edge of its trusted interval
#: (height sqrt(1 - ALPHA^2) r), is lower than HEIGHT_MARGIN times the largest |Im| found near it.
HEIGHT_MARGIN = 1.5


@dataclass(frozen=True, eq=False)
class Lowest(_Unpackable):
    """What lowest_by_slicing found: the k lowest eigenvalues by Re lambda
    (exact zeros aside, sorted by Re then Im), whether nothing lower can be
    missing, and the details (info: shifts, radii, checks, profile)."""

    eigenvalues: np.ndarray
    complete: bool
    info: dict


def _lowest_factorize(n: int) -> Callable:
    """SuperLU on a METIS nested-dissection order (granstab.linalg): less fill
    and faster solves than the minimum degree order of the default."""
    return lambda a: linalg.factorize(a, method="superlu", ordering="metis")


class _Slicer:
    """The slices of one slicing and their cost."""

    def __init__(
        self,
        prob: StabilityProblem,
        nev: int,
        block: int,
        basis: float,
        tol: float,
        seed: int,
        factorize: Callable,
        progress: Callable | None,
        alpha_max: float = ALPHA,
    ):
        self.prob, self.nev, self.block, self.basis, self.tol, self.seed = prob, nev, block, basis, tol, seed
        self.factorize, self.progress, self.alpha_max = factorize, progress, alpha_max
        self.slices: list[_Slice] = []
        self.inertia: dict = {}  # floor a -> symmetric_inertia(prob, a)
        self.runs = 0
        self.stats = dict(solves=0, restarts=0, factor_s=0.0, solve_s=0.0, other_s=0.0, floor_s=0.0)

    def run(self, sigma: float, nev: int | None = None, replace: _Slice | None = None) -> _Slice:
        nev = min(self.nev if nev is None else nev, self.prob.n_free - 2 - self.block)
        basis = min(self.prob.n_free - 1, int(math.ceil(self.basis * nev)))
        s, factor_s = solve_slice(
            self.prob,
            sigma,
            nev,
            index=self.runs,
            seed=self.seed,
            factorize=self.factorize,
            block=self.block,
            basis=basis,
            tol=self.tol,
            sign=True,
        )
        self.runs += 1
        st = self.stats
        st["solves"] += s.solves
        st["restarts"] += s.restarts
        st["factor_s"] += factor_s
        st["solve_s"] += s.solve_s
        st["other_s"] += s.seconds - factor_s - s.solve_s
        if self.alpha_max > ALPHA:
            s = dataclasses.replace(s, alpha=_trust_fraction(s.radius, _height(s.lam), self.alpha_max))
        if replace is not None:  # by identity: slices hold arrays
            self.slices = [x for x in self.slices if x is not replace]
        self.slices.append(s)
        if self.progress is not None:
            self.progress(s)
        if s.radius <= 1e-14 * (self.prob.norm or 1.0):
            raise ConvergenceError(f"lowest_by_slicing: no converged disc at sigma = {s.sigma:.6g} (nev = {nev})")
        return s

    def distrust(self, s: _Slice) -> None:
        """Trust s for ALPHA of its radius only (its disc is too low for more)."""
        self.slices = [dataclasses.replace(x, alpha=ALPHA) if x is s else x for x in self.slices]

    def uncovered(self, lo: float, hi: float):
        """The lowest gap of [lo, hi] left by the trusted intervals, or None."""
        x = lo
        for a, b in sorted((s.sigma - s.alpha * s.radius, s.sigma + s.alpha * s.radius) for s in self.slices):
            if a > x:
                return (x, min(a, hi)) if x < hi else None
            x = max(x, b)
        return (x, hi) if x < hi else None

    def merged(self, lo: float):
        scale = self.prob.norm or 1.0
        match_tol = max(1e3 * self.tol * scale, 1e-9 * scale)
        return _merge(self.slices, lo, self.prob.gershgorin[1], match_tol)


def _next_shift(gap, rho_est: float | None, gamma: float = GAMMA) -> float:
    """Where the next shift goes in the uncovered interval `gap`: gamma rho
    beyond its start (rho: the predicted trust radius), or its middle when it
    is narrow; its start when nothing is predicted yet."""
    x0, x1 = gap
    if rho_est is None:
        return x0
    if x1 - x0 <= 2 * gamma * rho_est:
        return 0.5 * (x0 + x1)
    return x0 + gamma * rho_est


def _lowest_radius(s: _Slice) -> float:
    """The next radius as predicted for the nev eigenvalues a slice is sure to
    converge (one that converged more is followed by a smaller disc: a
    prediction from its own count leaves gaps that cost fill-in shifts)."""
    return _next_radius(s, min(s.nev, s.lam.size) if s.nev else None)


#: overlap of neighbouring trusted intervals, in units of the radius, of a plan made from a previous slicing.
PLAN_OVERLAP = 0.1


def _height(lam: np.ndarray) -> float:
    return float(np.abs(lam.imag).max()) if lam.size else 0.0


def _trust_fraction(radius: float, height: float, alpha_max: float) -> float:
    """The largest fraction alpha <= alpha_max (and >= ALPHA) of a disc's radius
    at which the disc is still HEIGHT_MARGIN times higher than `height`."""
    x = HEIGHT_MARGIN * height / radius if radius > 0 else 1.0
    return float(np.clip(math.sqrt(max(0.0, 1.0 - x * x)), ALPHA, alpha_max))


def _replan(plan: list, alpha: float = ALPHA) -> list:
    """Shifts for a new state from a previous slicing's (sigma, radius, nev):
    the radius as a function of sigma (interpolated) places each shift so that
    its trusted interval (alpha of its radius) overlaps the last one by
    PLAN_OVERLAP radii, without the previous run's fill-in shifts. A plan
    without radii is kept as is."""
    sig = np.array([p[0] for p in plan])
    rad = np.array([p[1] for p in plan])
    if np.any(rad <= 0) or sig.size < 2:
        return plan
    nev = [p[2] for p in plan]
    out = [plan[0]]
    top = sig[0] + alpha * rad[0]
    while top < sig[-1] + alpha * rad[-1]:
        x = top + (alpha - PLAN_OVERLAP) * float(np.interp(top, sig, rad))
        for _ in range(3):  # x - (alpha - PLAN_OVERLAP) r(x) = top
            x = top + (alpha - PLAN_OVERLAP) * float(np.interp(x, sig, rad))
        r = float(np.interp(x, sig, rad))
        out.append((x, r, nev[int(np.argmin(np.abs(sig - x)))]))
        top = x + alpha * r
    return out


def _plan_of(plan) -> list:
    """(sigma, radius, nev) of each slice of a previous slicing, ascending:
    from its info dict (shifts, radii, per_shift) or a sequence of shifts
    (radius unknown: 0; nev: the default)."""
    if plan is None:
        return []
    try:
        if isinstance(plan, dict):
            shifts, radii = np.asarray(plan["shifts"], float), np.asarray(plan["radii"], float)
            nev = np.asarray(plan.get("per_shift", np.zeros(shifts.size)), int)
        else:
            shifts = np.asarray(plan, float).ravel()
            radii, nev = np.zeros_like(shifts), np.zeros(shifts.size, int)
        ok = shifts.size > 0 and np.all(np.isfinite(shifts)) and shifts.shape == radii.shape == nev.shape
    except (TypeError, ValueError, KeyError):
        ok = False
    if not ok:
        raise InvalidInput(f"plan: expected a slicing's info (shifts, radii) or finite shifts, got {plan!r}")
    o = np.argsort(shifts)
    return [(float(a), float(r), int(m) or None) for a, r, m in zip(shifts[o], radii[o], nev[o])]


def _cover(sl: _Slicer, lo: float, k: int, pending: list):
    """Add slices (the pending planned shifts first, then adaptive ones) until
    the k lowest eigenvalues above lo lie inside one chain of trusted
    intervals. Returns (merged eigenvalues sorted, end of the chain, overlap
    mismatches, whether the k lowest are covered)."""
    g_hi = sl.prob.gershgorin[1]
    rho = _lowest_radius(sl.slices[-1]) if sl.slices else None
    while True:
        lam, end, mism = sl.merged(lo)
        lam = _sorted(lam)
        gap = sl.uncovered(lo, g_hi)
        if lam.size >= k and lam[k - 1].real < end and (gap is None or gap[0] >= end):
            return lam, end, mism, True
        if gap is None:
            return lam, end, mism, lam.size >= k
        while pending and pending[0][0] + sl.alpha_max * pending[0][1] <= gap[0]:
            pending.pop(0)  # planned interval already covered
        if pending and pending[0][0] < gap[1]:
            sig, _, nev = pending.pop(0)
        else:  # the same overlap margin as slice_spectrum's, at the last slice's trusted fraction
            sig, nev = _next_shift(gap, rho, sl.slices[-1].alpha - (ALPHA - GAMMA)), None
        rho = _lowest_radius(sl.run(sig, nev))


def _to_repair(sl: _Slicer, lam: np.ndarray, checks: list, end: float):
    """(slices to redo with more vectors, slices to trust for ALPHA of their
    radius only): both ends of every failed parity check are redone, and so
    is every slice whose disc is not HEIGHT_MARGIN times higher, at the edge
    of its trusted interval, than the largest |Im| found near it, unless
    trusting it for ALPHA only is enough."""
    bad: dict[int, _Slice] = {}
    for c in checks:
        if c["ok"] is False:
            bad.update((id(s), s) for s in sl.slices if s.sigma in (c["a"], c["b"]))
    lower = []
    for s in sl.slices:
        if s.sigma >= end or id(s) in bad:
            continue
        need = HEIGHT_MARGIN * _height(lam[np.abs(lam.real - s.sigma) < 2.0 * s.radius])
        if math.sqrt(1.0 - s.alpha**2) * s.radius >= need:
            continue
        if s.alpha > ALPHA and math.sqrt(1.0 - ALPHA**2) * s.radius >= need:
            lower.append(s)
        else:
            bad[id(s)] = s
    return sorted(bad.values(), key=lambda s: s.sigma), lower


def _prove_floor(sl: _Slicer, lo: float, k: int, pending: list, floor: bool):
    """Cover the k lowest above lo, then prove that nothing lies below lo
    (symmetric_inertia is 0 there, or lo is at the Gershgorin bound), sweeping
    lo down while it is not. Returns (lo, merged, end, mismatches, covered,
    floor record)."""
    g_lo = sl.prob.gershgorin[0]
    step = 2.0 * max(sl.slices[0].radius, 1e-12 * (sl.prob.norm or 1.0))
    while True:
        lam, end, mism, covered = _cover(sl, lo, k, pending)
        if lo <= g_lo:
            return lo, lam, end, mism, covered, dict(a=lo, below=0, proven=True, by="gershgorin")
        if not floor:
            return lo, lam, end, mism, covered, dict(a=lo, below=None, proven=False, by=None)
        if lo not in sl.inertia:  # a repair round re-proves the same floor: factor once
            t = time.perf_counter()
            sl.inertia[lo] = symmetric_inertia(sl.prob, lo)
            sl.stats["floor_s"] += time.perf_counter() - t
        below = sl.inertia[lo]
        if below == 0:
            return lo, lam, end, mism, covered, dict(a=lo, below=0, proven=True, by="inertia")
        if below is None:
            return lo, lam, end, mism, covered, dict(a=lo, below=None, proven=False, by="inertia")
        lo, step = max(lo - step, g_lo), 4.0 * step


def lowest_by_slicing(
    prob,
    k: int,
    *,
    per_shift: int | None = None,
    block: int = LOWEST_BLOCK,
    basis: float = LOWEST_BASIS,
    tol: float = 1e-12,
    seed: int = 0,
    factorize: Callable | None = None,
    plan=None,
    floor: bool = True,
    max_repairs: int = 3,
    alpha_max: float = ALPHA,
    progress: Callable | None = None,
) -> Lowest:
    """The k lowest eigenvalues of D by Re lambda, the exact zeros (dropped
    DOFs, deflated translations) aside, by spectrum slicing from just below 0
    upwards: shift-invert block Krylov-Schur at real shifts (per_shift
    eigenvalues each, default LOWEST_PER_SHIFT; block size `block`, basis
    `basis` * per_shift), until the k lowest lie inside one chain of trusted
    intervals (slice_spectrum's rules, ALPHA and GAMMA).

    Completeness is checked three ways: the floor (nothing below the chain:
    the symmetric pencil has no eigenvalue there, symmetric_inertia, else
    the chain is extended down; floor=False skips that factorization); the
    determinant-sign parity at every shift (parity_checks); the height of
    each disc against the |Im| found near it. A failed parity or height
    check redoes the slices concerned with twice the vectors (up to
    max_repairs rounds); `complete` is True only when every check passes
    and the overlaps of neighbouring slices agree. What no check sees: a
    complex pair higher than every disc over its Re (|Im| above
    info["height"], the lowest edge of the trusted discs, and far above the
    |Im| found near it); the parity ignores pairs and the height check only
    knows what was found.

    alpha_max > ALPHA trusts each disc for up to alpha_max of its radius
    where it is HEIGHT_MARGIN times higher there than the largest |Im| it
    found (fewer shifts; a pair much higher than its neighbours near the
    edge of a disc is then more easily missed than at ALPHA).

    plan: a previous state's info (its shifts, radii and per_shift, e.g. the
    last AQS step's): the shifts are placed from those radii (_replan)
    instead of by the adaptive search, which then only fills what is left (a
    warm start; the result is the same to the solver's accuracy).
    factorize: the sparse LU
    of K_r - sigma M_r (default: SuperLU on a METIS order). progress: called
    with each slice. prob: a StabilityProblem, a packing or (K, mass)."""
    prob = StabilityProblem.of(prob, name="prob")
    k = _count("k", k)
    block = _count("block", block)
    max_repairs = _count("max_repairs", max_repairs, 0)
    tol = _real("tol", tol)
    if not 0 < tol < 1:
        raise InvalidInput(f"tol: must be in (0, 1), got {tol}")
    basis = _real("basis", basis)
    if basis < 1.2:
        raise InvalidInput(f"basis: must be at least 1.2 (basis / per_shift of the Krylov-Schur), got {basis}")
    if k > prob.n_free:
        raise InvalidInput(f"k: {k} exceeds the {prob.n_free} eigenvalues left once the exact zeros are aside")
    nev = min(LOWEST_PER_SHIFT, k + 8) if per_shift is None else _count("per_shift", per_shift, 2)
    if nev > prob.n_free - 2 - block:
        raise InvalidInput(
            f"per_shift: {nev} is too large for the {prob.n_free}-dimensional reduced problem "
            f"(at most {max(prob.n_free - 2 - block, 0)}); use dense_spectrum"
        )
    alpha_max = _real("alpha_max", alpha_max)
    if not ALPHA <= alpha_max < 1:
        raise InvalidInput(f"alpha_max: must be in [ALPHA = {ALPHA}, 1), got {alpha_max}")
    alpha_plan = float(np.min(plan["alphas"])) if isinstance(plan, dict) and "alphas" in plan else ALPHA
    pending = _replan(_plan_of(plan), min(alpha_plan, alpha_max))
    planned = len(pending)
    fac = _lowest_factorize(prob.n_reduced) if factorize is None else factorize
    sl = _Slicer(prob, nev, block, basis, tol, seed, fac, progress, alpha_max)
    s0 = sl.run(*pending.pop(0)[::2]) if pending else sl.run(0.0)
    lo = s0.sigma - s0.alpha * s0.radius
    scale, t = prob.norm or 1.0, int(prob.translations.shape[1])
    repaired = 0
    while True:
        lo, lam, end, mism, covered, flo = _prove_floor(sl, lo, k, pending, floor)
        checks = parity_checks([s for s in sl.slices if s.sigma < end], lam, t, scale)
        redo, lower = _to_repair(sl, lam, checks, end)
        for s in lower:  # free: the next round covers what it no longer does
            sl.distrust(s)
        redo = redo if repaired < max_repairs else []
        if redo:
            repaired += 1
        elif not lower:
            break
        for s in redo:
            sl.run(s.sigma, min(2 * s.nev, prob.n_free - 2 - block), replace=s)
    heights_ok = not any(_to_repair(sl, lam, [], end))
    height = min((math.sqrt(1.0 - s.alpha**2) * s.radius for s in sl.slices if s.sigma < end), default=0.0)
    parity_ok = all(c["ok"] is not False for c in checks)
    complete = bool(covered and flo["proven"] and parity_ok and heights_ok and mism == 0)
    order = sorted(sl.slices, key=lambda s: s.sigma)
    info = dict(
        shifts=np.array([s.sigma for s in order]),
        radii=np.array([s.radius for s in order]),
        alphas=np.array([s.alpha for s in order]),
        per_shift=np.array([s.nev for s in order]),
        slices=len(order),
        runs=sl.runs,
        repaired=repaired,
        parity=checks,
        parity_ok=parity_ok,
        floor=flo,
        heights_ok=heights_ok,
        overlap_mismatches=mism,
        covered=(lo, end),
        height=height,
        planned=planned,
        complete=complete,
        **sl.stats,
    )
    return Lowest(lam[:k], complete, info)
