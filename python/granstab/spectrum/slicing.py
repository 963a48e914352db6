"""Spectrum slicing: every eigenvalue in a band of Re lambda (slice_spectrum),
or the k lowest (lowest.lowest_by_slicing), by shift-invert at many real
shifts, with completeness checks.

The slicing is spread over modules with one job each:
  slices       one slice's solve and trust disc; the set of slices (_Slicer)
  merge        the slices merged into one list without duplicates
  determinant  the determinant-sign parity checks
  inertia      the floor: no eigenvalue below a shift (symmetric_inertia)
  plan         warm starts from a previous slicing
  lowest       the k lowest (lowest_by_slicing)
This module is the band / whole-spectrum driver; it also re-exports the
public names of the others, which callers import from here.

How slice_spectrum places its shifts and checks the result. Slice s is
complete inside the disc |lambda - sigma_s| < r_s (slices._trust_radius) and
is trusted for Re lambda within ALPHA r_s of sigma_s. Shifts are placed
adaptively, left to right, each GAMMA r beyond the first point not yet
covered (r from the previous slice; a gap left by a smaller disc gets a
shift of its own), until the trusted intervals overlap and cover the band.

The whole spectrum runs from just below 0 (the first shift sits at
-ZERO_SHIFT ||D||) to the Gershgorin bound of Re lambda, extended below when
needed; the total count must equal the dimension: if it does not (an
eigenvalue with |Im| larger than every disc above its Re), slices whose
discs are not much higher than the largest |Im| found are redone with 2k
(WHOLE_REPAIRS rounds). A band is checked by the determinant sign at its
shifts as well (determinant.parity_checks, in info["parity"]): a failed
check redoes the slices on both sides with 2k once, and if it still fails
the band is incomplete. The whole spectrum records those checks; its exact
count is the stronger test.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .._arrays import count
from ..errors import InvalidInput
from .checks import MatrixLike, _band, _tolerance
from .determinant import AMBIGUOUS, determinant_sign, parity_checks
from .inertia import symmetric_inertia
from .lowest import HEIGHT_MARGIN, LOWEST_BASIS, LOWEST_BLOCK, LOWEST_PER_SHIFT, Lowest, lowest_by_slicing
from .merge import merge_slices
from .problem import ProblemSource, StabilityProblem, _is_packing
from .result import Spectrum, _sorted
from .slices import ALPHA, GAMMA, Slice, _next_radius, _next_shift, _Slicer, solve_slice

__all__ = [
    "ALPHA",
    "AMBIGUOUS",
    "GAMMA",
    "HEIGHT_MARGIN",
    "LOWEST_BASIS",
    "LOWEST_BLOCK",
    "LOWEST_PER_SHIFT",
    "Lowest",
    "Slice",
    "SliceIncompleteWarning",
    "determinant_sign",
    "lowest_by_slicing",
    "parity_checks",
    "slice_spectrum",
    "solve_slice",
    "symmetric_inertia",
]


class SliceIncompleteWarning(RuntimeWarning):
    """slice_spectrum could not verify that it found every eigenvalue."""


#: times the whole spectrum's slices with low discs are redone with twice k when the count is short
WHOLE_REPAIRS = 3


def _default_k(n_free: int) -> int:
    return int(np.clip(round(1.2 * math.sqrt(n_free)), 24, 256))


def slice_spectrum(
    K: ProblemSource | MatrixLike,
    mass_diagonal: ArrayLike | None = None,
    band: tuple[float, float] | None = None,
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
    by spectrum slicing with shift-invert (the rules: this module's
    docstring): the k eigenvalues nearest each of many real shifts (block
    Krylov-Schur on (A - sigma_s)^-1, solver="krylov", or ARPACK,
    solver="arpack"), merged without duplicates. The two translations are
    deflated exactly and added as zeros, as are the removed empty DOFs. When
    the checks fail, a SliceIncompleteWarning is issued (ValueError if
    strict) and info["complete"] is False.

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
    prob, band, k, tol, block = _slicing_arguments(
        K, mass_diagonal, band, k, tol, solver, block, max_force, force_scale
    )
    sl = _Slicer(
        prob,
        "slice_spectrum",
        factorize=factorize,
        tol=tol,
        seed=seed,
        block=block,
        solver=solver,
        basis=basis,
        progress=progress,
        max_slices=max_slices,
    )
    match_tol = sl.match_tol
    whole = band is None
    if band is None:
        s0 = sl.run(0.0, k)
        lo, hi = s0.sigma - ALPHA * s0.radius, prob.gershgorin[1]
        lo, k_cur, repaired = _sweep(sl, lo, hi, k, match_tol, s0)
    else:
        lo, hi = band
        lo, k_cur, repaired = _sweep(sl, lo, hi, k, match_tol, None)
    lam, end, mism, checks, repaired = _checked_merge(sl, lo, hi, match_tol, whole, repaired)
    found = int(lam.size)
    parity_ok = all(c["ok"] is not False for c in checks)
    complete = found == prob.n_free if whole else end >= hi and parity_ok
    info = _slicing_info(sl, k, k_cur, repaired, found, whole, complete, mism, checks, parity_ok)
    if not complete:
        _warn_incomplete(found, prob.n_free, whole, end, hi, strict)
    lam, band_out = _with_exact_zeros(prob, lam, lo, hi, end, whole, complete)
    return Spectrum(_sorted(lam), prob.threshold(accuracy=tol), "slice", band_out, prob.reduced.zero_modes, info)


def _with_exact_zeros(prob: StabilityProblem, lam: np.ndarray, lo: float, hi: float, end: float, whole, complete):
    """The merged eigenvalues (of a band: those in it) with the exact zeros
    the band holds, and the interval of Re lambda in which the list is complete."""
    zeros = np.zeros(prob.exact_zeros)
    if whole:  # the count is exact; the parity checks are recorded
        band_out = (-math.inf, math.inf) if complete else (lo, end)
    else:
        lam = lam[(lam.real >= lo) & (lam.real <= hi)]
        band_out = (lo, hi)
        zeros = zeros if lo <= 0.0 <= hi else zeros[:0]
    return np.concatenate([lam, zeros]), band_out


def _slicing_arguments(K, mass_diagonal, band, k, tol, solver, block, max_force, force_scale):
    """slice_spectrum's arguments, checked: (problem, band as (lo, hi) or None, k, tol, block)."""
    if mass_diagonal is None and not (_is_packing(K) or isinstance(K, StabilityProblem)):
        raise InvalidInput(f"mass_diagonal: required when K is a matrix, got K of type {type(K).__name__}")
    prob = StabilityProblem.of(K, mass_diagonal, max_force=max_force, force_scale=force_scale)
    tol = _tolerance(tol)
    if solver not in ("krylov", "arpack"):
        raise InvalidInput(f"solver: expected 'krylov' or 'arpack', got {solver!r}")
    block = count("block", block, minimum=1)
    if band is not None:
        band = _band(band)
    n_free = prob.n_free
    k = _default_k(n_free) if k is None else count("k", k, minimum=1)
    most = prob.near_limit(block if solver == "krylov" else 0)
    if k > most:
        raise InvalidInput(
            f"k: {k} is too large for the {n_free}-dimensional reduced problem (at most {most}); use dense_spectrum"
        )
    return prob, band, k, tol, block


def _sweep(sl: _Slicer, lo: float, hi: float, k: int, match_tol: float, first: Slice | None):
    """Add shifts left to right, each GAMMA r beyond the first point not yet
    covered, until the trusted intervals cover [lo, hi]. For the whole
    spectrum (first: its first slice) also until the count is right: sweep
    down to the Gershgorin bound once, then redo the low discs with 2k.
    Returns (lo, the k used last, repair rounds)."""
    prob, whole = sl.prob, first is not None
    g_lo, g_hi = prob.gershgorin
    rho_est = _next_radius(sl.slices[-1]) if sl.slices else None
    extended, repaired, k_cur = False, 0, k
    while True:
        gap = sl.uncovered(lo, hi)
        if gap is None:
            if whole:
                lam, _, _ = merge_slices(sl.slices, lo, hi, match_tol)
                if lam.size < prob.n_free and not extended and lo > g_lo:
                    lo, extended = g_lo, True  # something below the first disc: sweep down
                    continue
                if lam.size < prob.n_free and repaired < WHOLE_REPAIRS:
                    k_next = _redo_low_discs(sl, lam, k_cur)
                    if k_next is not None:
                        repaired, k_cur = repaired + 1, k_next
                        continue
            break
        s = sl.run(_next_shift(gap, rho_est, GAMMA), k_cur)
        rho_est = _next_radius(s)
        if first is not None and s.sigma + ALPHA * s.radius > 0.5 * (g_hi + first.sigma):
            lam, end, _ = merge_slices(sl.slices, lo, hi, match_tol)
            if lam.size == prob.n_free and sl.uncovered(lo, end) is None:
                break
    return lo, k_cur, repaired


def _redo_low_discs(sl: _Slicer, lam: np.ndarray, k_cur: int) -> int | None:
    """Redo with twice k the slices whose discs are not much higher than the
    largest |Im| found; the new k, or None when there is none or k is large."""
    n_free = sl.prob.n_free
    hmax = float(np.abs(lam.imag).max()) if lam.size else 0.0
    low = [s for s in sl.slices if s.radius < 2.5 * hmax]
    if not low or k_cur >= n_free // 2:
        return None
    k_next = min(2 * k_cur, max(sl.prob.near_limit(sl.block), 1))
    for s in low:
        sl.run(s.sigma, k_next)
    return k_next


def _checked_merge(sl: _Slicer, lo: float, hi: float, match_tol: float, whole: bool, repaired: int):
    """Merge the slices and check the determinant-sign parity; a band redoes
    the slices around a failed check once with twice their k. Returns
    (eigenvalues, end of the chain, overlap mismatches, checks, repair rounds)."""
    prob = sl.prob
    scale, t = (prob.norm if prob.norm > 0 else 1.0), int(prob.translations.shape[1])
    lam, end, mism = merge_slices(sl.slices, lo, hi, match_tol)
    checks = parity_checks([s for s in sl.slices if lo <= s.sigma < end], lam, t, scale, bottom=whole)
    failed = [s for s in sl.slices if any(c["ok"] is False and s.sigma in (c["a"], c["b"]) for c in checks)]
    if failed and not whole:
        repaired += 1
        for s in failed:
            sl.run(s.sigma, min(2 * s.nev, max(prob.near_limit(sl.block), 1)))
        lam, end, mism = merge_slices(sl.slices, lo, hi, match_tol)
        checks = parity_checks([s for s in sl.slices if lo <= s.sigma < end], lam, t, scale, bottom=False)
    return lam, end, mism, checks, repaired


def _slicing_info(
    sl: _Slicer,
    k: int,
    k_cur: int,
    repaired: int,
    found: int,
    whole: bool,
    complete: bool,
    mism: int,
    checks,
    parity_ok,
) -> dict:
    prob = sl.prob
    return dict(
        norm_bound=prob.norm,
        gershgorin=prob.gershgorin,
        dimension=prob.n_full,
        reduced_dimension=prob.n_reduced,
        translations=int(prob.translations.shape[1]),
        slices=len(sl.slices),
        k=k,
        k_final=k_cur,
        repaired=repaired,
        shifts=np.array([s.sigma for s in sl.slices]),
        radii=np.array([s.radius for s in sl.slices]),
        found=found,
        expected=prob.n_free if whole else None,
        complete=complete,
        overlap_mismatches=mism,
        solver=sl.solver,
        parity=checks,
        parity_ok=parity_ok,
        **sl.stats,
    )


def _warn_incomplete(found: int, expected: int, whole: bool, end: float, hi: float, strict: bool) -> None:
    """SliceIncompleteWarning (ValueError if strict) saying what is missing."""
    if whole:
        msg = f"slice_spectrum: found {found} of {expected} eigenvalues"
    elif end < hi:
        msg = f"slice_spectrum: band covered only up to Re lambda = {end:.6g} < {hi:.6g}"
    else:
        msg = "slice_spectrum: a determinant-sign parity check failed (a real eigenvalue is missing)"
    if strict:
        raise ValueError(msg)
    warnings.warn(msg, SliceIncompleteWarning, stacklevel=3)
