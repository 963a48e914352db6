"""census: the one entry point to the spectrum of D.

    census(packing)                    every eigenvalue
    census(packing, k=20)              the 20 lowest by Re lambda, exact zero modes aside
    census(packing, near=0.3, k=50)    the 50 nearest 0.3
    census(packing, band=(0.1, 0.2))   every eigenvalue with 0.1 <= Re lambda <= 0.2

The result says which of them are complex pairs (Im lambda above the state's
threshold) and whether the list is complete: `complete` is True only where
no member of the requested set can be missing, and `certificate` says how
that was proved (certificate.Certificate): dense LAPACK always; the k lowest
by slicing when the symmetric part deflated of the list's invariant
subspace has no eigenvalue below Re lambda_k (the deflated Bendixson floor,
which no complex pair can escape); the whole spectrum by slicing when the
count equals the dimension; a band when the trusted discs are higher than
Bendixson's bound of |Im lambda|; shift-invert when the k nearest lie
inside the disc the solver certifies. The exact zeros (dropped DOFs, deflated translations) are known
without solving and are part of the spectrum where a request includes them.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .._arrays import choice, count, real_number
from ..budget import check_dense_size
from ..errors import InvalidInput
from .certificate import Certificate
from .checks import _band, _tolerance
from .dense import dense_eigenpairs, dense_eigenvalues
from .krylov import eigenvector
from .lowest import CERTIFIED_ALPHA_MAX
from .problem import ProblemSource, StabilityProblem
from .result import _sorted, growth_rate, pairs_of
from .slices import disc_height
from .slicing import ALPHA, SliceIncompleteWarning, lowest_by_slicing, slice_spectrum, solve_slice
from .vectors import _full

METHODS = ("auto", "dense", "slicing", "shift-invert")
#: reduced dimension up to which "auto" answers every request by dense LAPACK
#: (it is exact and, at these sizes, not slower than many shift-invert solves).
DENSE_UP_TO = 3000
#: pair vectors come from LAPACK's full eigendecomposition instead of one
#: sparse inverse iteration per pair from DENSE_VECTORS_FROM * n^1.5 expected
#: pairs on (n reduced DOFs): the extra cost of LAPACK's vectors grows as n^3,
#: a sparse complex LU in 2D as n^1.5 (benchmarks/bench_census.py).
DENSE_VECTORS_FROM = 1.0e-3
#: Krylov-Schur basis per wanted eigenvalue of a near + k census: at k = 50,
#: 3N = 3e4 it needs 119-122 solves against 155 with a basis of 2 (and a
#: few more wanted), with the k nearest still inside the certified disc.
BASIS_PER_NEV = 1.6
#: times a band's slicing is redone with twice the eigenvalues per shift when
#: its discs are not higher than the bound of |Im lambda|
MAX_HEIGHT_RETRIES = 2
#: relative accuracy asked of the iterative solvers (it enters the threshold).
ITERATIVE_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class Census:
    """What census() found.

    eigenvalues: the requested eigenvalues of D, sorted by (Re, Im);
    pairs: the member with Im > threshold of each complex pair, sorted by Re;
    vectors: their right eigenvectors (3N x len(pairs), unit 2-norm) when asked
      for (vectors=True), or those of every eigenvalue (vectors="all");
    complete: True only where nothing in the requested set can be missing;
    method: the solver used; request: what was asked; timings: seconds per phase;
    problem: the StabilityProblem solved (reduction, norm, threshold inputs);
    certificate: how `complete` was proved, or why not (Certificate)."""

    eigenvalues: np.ndarray
    threshold: float
    complete: bool
    method: str
    request: dict
    problem: StabilityProblem
    vectors: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    certificate: Certificate | None = None

    @property
    def pairs(self) -> np.ndarray:
        return pairs_of(self.eigenvalues, self.threshold)

    @property
    def growth_rates(self) -> np.ndarray:
        """omega_i = Im sqrt(lambda) of each pair (the order of `pairs`)."""
        return growth_rate(self.pairs)

    def __len__(self) -> int:
        return int(self.eigenvalues.size)


def census(
    packing: ProblemSource,
    band: tuple[float, float] | None = None,
    near: float | None = None,
    k: int | None = None,
    method: str = "auto",
    *,
    vectors: bool | str = False,
    expected_pairs: int | None = None,
    per_shift: int | None = None,
    tol: float = ITERATIVE_TOL,
    seed: int = 0,
    linearization: str | None = None,
) -> Census:
    """Eigenvalues of D = M^-1 K of `packing` (a packing, a StabilityProblem or
    (K, mass_diagonal)): the whole spectrum (no band, near or k), the k lowest
    by Re lambda with the exact zero modes aside (k alone), the k nearest the
    real shift `near` (near and k), or every eigenvalue with Re lambda in
    `band` = (lo, hi).

    method: "auto" (dense LAPACK up to DENSE_UP_TO reduced DOFs, else the
    sparse methods), "dense", "slicing" (shift-invert at many real shifts,
    for the whole spectrum, a band or the k lowest) or "shift-invert" (one
    shift, for near and k). vectors: also the right eigenvectors of the pairs
    (one sparse inverse iteration per pair, or LAPACK's eigendecomposition
    with the dense method when `expected_pairs`, e.g. the pairs of the last
    AQS step, makes that cheaper; None: LAPACK's); vectors="all": the right
    eigenvectors of every eigenvalue (the whole spectrum by dense LAPACK
    only). per_shift: eigenvalues per shift of the slicing (default: its own
    choice). tol: relative accuracy of the iterative solvers. linearization:
    of a packing's K, "exact" (default) or "paper" (the Appendix's matrix,
    Packing.stiffness_matrix). Returns a Census."""
    mode = _check_request(band, near, k, method)
    if vectors not in (True, False, "all"):
        raise InvalidInput(f"vectors: expected True, False or 'all', got {vectors!r}")
    if vectors == "all" and (mode != "whole" or method not in ("auto", "dense")):
        raise InvalidInput(f"vectors: 'all' needs the whole spectrum by the dense method, got method {method!r}")
    t0 = time.perf_counter()
    prob = StabilityProblem.of(packing, name="packing", linearization=linearization)
    t1 = time.perf_counter()
    if per_shift is not None:
        per_shift = count("per_shift", per_shift, 2)
    if mode == "near":
        near = real_number("near", near)
    if k is not None and k > prob.n_full:
        raise InvalidInput(f"k: {k} exceeds the number of eigenvalues ({prob.n_full} degrees of freedom)")
    use = _choose(prob, mode, k, method)
    tol = _tolerance(tol)
    if vectors == "all" and use != "dense":
        raise InvalidInput(
            f"vectors: 'all' needs the dense method ({prob.n_reduced} reduced DOFs is above "
            f"DENSE_UP_TO = {DENSE_UP_TO}; pass method='dense')"
        )
    dense_vectors = vectors == "all" or bool(
        vectors
        and use == "dense"
        and mode == "whole"
        and (expected_pairs is None or expected_pairs >= DENSE_VECTORS_FROM * prob.n_reduced**1.5)
    )
    lam, vec, complete, info, accuracy = _eigenvalues(
        prob, mode, use, band, near, k, per_shift, tol, seed, dense_vectors
    )
    t2 = time.perf_counter()
    thr = prob.threshold(accuracy=accuracy)
    request = dict(band=None if band is None else (float(band[0]), float(band[1])), near=near, k=k)
    order = np.lexsort((lam.imag, lam.real))
    lam = lam[order]
    if vec is not None:
        vec = vec[:, order]
        if vectors != "all":
            vec = vec[:, lam.imag > thr]  # the pairs, sorted by (Re, Im) as `pairs`
    elif vectors:
        vec = pair_vectors(prob, pairs_of(lam, thr))
    t3 = time.perf_counter()
    timings = dict(problem=t1 - t0, eigenvalues=t2 - t1, vectors=t3 - t2, total=t3 - t0)
    cert = _certificate_of(prob, mode, use, band, lam, complete, info)
    return Census(lam, thr, cert.complete, use, request, prob, vec, timings, info, cert)


def _eigenvalues(
    prob: StabilityProblem, mode: str, use: str, band, near, k, per_shift, tol: float, seed: int, dense_vectors: bool
) -> tuple[np.ndarray, np.ndarray | None, bool, dict, float]:
    """(eigenvalues, their vectors or None, complete, info, relative accuracy) by the chosen method."""
    if dense_vectors:
        lam, vec = _dense_with_vectors(prob)
        return lam, vec, True, {}, 0.0
    if use == "dense":
        return _dense(prob, mode, band, near, k), None, True, {}, 0.0
    if use == "shift-invert":
        lam, complete, info = _nearest(prob, near, k, tol, seed)
    else:
        lam, complete, info = _sliced(prob, mode, band, k, per_shift, tol, seed)
    return lam, None, complete, info, tol


def pair_vectors(prob: StabilityProblem, pairs: ArrayLike) -> np.ndarray:
    """Right eigenvectors (3N x len(pairs)) of the given eigenvalues of D."""
    cols = [eigenvector(prob, None, lam, left=False).right for lam in np.asarray(pairs, complex)]
    return np.column_stack(cols) if cols else np.zeros((prob.n_full, 0), complex)


# ------------------------------------------------------------ the request
def _check_request(band, near, k, method) -> str:
    choice("method", method, METHODS)
    if k is not None:
        count("k", k, minimum=1)
    if band is not None:
        if near is not None or k is not None:
            raise InvalidInput(
                f"band: cannot be combined with near or k (a band asks for every eigenvalue in it), got near={near!r}, k={k!r}"
            )
        _band(band)
        return "band"
    if near is not None:
        if k is None:
            raise InvalidInput("near: needs k (the number of eigenvalues nearest the shift)")
        return "near"
    return "lowest" if k is not None else "whole"


def _choose(prob: StabilityProblem, mode: str, k, method: str) -> str:
    n = prob.n_reduced
    if method == "dense":
        check_dense_size(n, "method 'dense'")
    if method == "shift-invert" and mode != "near":
        raise InvalidInput(
            "method: 'shift-invert' answers near + k only; use 'slicing' for a band, the k lowest or the whole spectrum"
        )
    if method == "slicing" and mode == "near":
        raise InvalidInput("method: 'slicing' does not answer near + k; use 'shift-invert'")
    if method != "auto":
        return method
    if n <= DENSE_UP_TO or n < 8:
        return "dense"
    return "shift-invert" if mode == "near" else "slicing"


# -------------------------------------------------------------- dense
def _dense(prob: StabilityProblem, mode: str, band, near, k) -> np.ndarray:
    lam = dense_eigenvalues(prob)
    zeros = np.zeros(prob.reduced.zero_modes, complex)
    if mode == "lowest":
        lam = _sorted(_without_translations(prob, lam))[:k]
        return lam
    lam = np.concatenate([lam, zeros])
    if mode == "band":
        return lam[(lam.real >= band[0]) & (lam.real <= band[1])]
    if mode == "near":
        order = np.lexsort((lam.imag, lam.real, np.abs(lam - near)))
        return lam[order[:k]]
    return lam


def _dense_with_vectors(prob: StabilityProblem):
    """Every eigenvalue (exact zeros included) and the unit right vectors of D
    in the full space, columns in the order of the eigenvalues."""
    found = dense_eigenpairs(prob)
    lam, w = found.values, found.vectors
    z = prob.reduced.zero_modes
    u = np.zeros((prob.n_full, lam.size + z), complex)
    u[:, : lam.size] = _full(prob.reduced, prob.n_full, w)
    removed = np.setdiff1d(np.arange(prob.n_full), prob.reduced.kept)
    u[removed, lam.size + np.arange(z)] = 1.0
    return np.concatenate([lam, np.zeros(z, complex)]), u


def _without_translations(prob: StabilityProblem, lam: np.ndarray) -> np.ndarray:
    """Drop the eigenvalues of the t deflatable translations (the t nearest 0:
    they are exact zeros of A, computed to rounding)."""
    t = prob.translations.shape[1]
    if t == 0:
        return lam
    return np.delete(lam, np.argsort(np.abs(lam), kind="stable")[:t])


# ------------------------------------------------------------ iterative
def _nearest(prob: StabilityProblem, near: float, k: int, tol: float, seed: int):
    """The k nearest `near`: one slice; complete when the k-th nearest lies
    inside the certified disc (else the slice is redone with more vectors)."""
    exact = np.zeros(prob.exact_zeros, complex)
    nev = min(k + max(4, k // 10), prob.n_free - 3)
    if nev < 1:
        raise InvalidInput(f"k: the reduced problem has only {prob.n_free} free degrees of freedom; use method='dense'")
    for attempt in range(3):
        basis = min(prob.n_free - 1, max(int(BASIS_PER_NEV * nev), nev + 16))
        s = solve_slice(prob, near, nev, seed=seed, tol=tol, index=attempt, basis=basis)
        lam = np.concatenate([s.lam, exact])
        d = np.abs(lam - s.sigma)
        order = np.lexsort((lam.imag, lam.real, d))[:k]
        inside = d[order] < s.radius
        if order.size == k and inside.all():
            return lam[order], True, dict(sigma=s.sigma, radius=s.radius, solves=s.solves, attempts=attempt + 1)
        if nev >= prob.n_free - 3:
            break
        nev = min(2 * nev, prob.n_free - 3)
    return lam[order], False, dict(sigma=s.sigma, radius=s.radius, solves=s.solves, attempts=attempt + 1)


def _sliced(prob: StabilityProblem, mode: str, band, k, per_shift, tol: float, seed: int):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SliceIncompleteWarning)  # reported through `complete`
        if mode == "lowest":
            res = lowest_by_slicing(
                prob, k, per_shift=per_shift, tol=tol, seed=seed, certify=True, alpha_max=CERTIFIED_ALPHA_MAX
            )
            return res.eigenvalues, res.info["certificate"].complete, res.info
        bound = prob.pair_height_bound() if mode == "band" else 0.0
        kk = per_shift
        for _ in range(MAX_HEIGHT_RETRIES + 1):
            s = slice_spectrum(prob, band=band, k=kk, tol=tol, seed=seed)
            lam, complete, info = s.eigenvalues, s.complete, s.info
            if mode == "whole":  # the count of all eigenvalues is checked: nothing can hide
                return lam, complete, info
            height = _band_height(info, band)
            if height > bound or info["k_final"] >= prob.n_free // 2:
                break
            kk = 2 * info["k_final"]  # higher discs, until no pair can sit above them
    # A pair higher than every disc over its Re would slip through the counts;
    # Bendixson's bound |Im lambda| <= ||(A - A^T) / 2||_2 says when none can.
    info = dict(info, pair_height_bound=bound, trusted_height=height)
    return lam, complete and height > bound, info


def _certificate_of(prob: StabilityProblem, mode: str, use: str, band, lam: np.ndarray, complete, info) -> Certificate:
    """The Certificate of a census result: the slicing's own for the k
    lowest, else how `complete` was decided by the method used."""
    inf, found = math.inf, int(lam.size)
    if "certificate" in info:
        return info["certificate"]
    if use == "dense":
        return Certificate("dense", (-inf, inf, inf), found, found, True)
    if use == "shift-invert":
        d = (info["sigma"] - info["radius"], info["sigma"] + info["radius"], info["radius"])
        return Certificate(
            "disc", d, None, found, bool(complete), "" if complete else "the k-th nearest is outside the disc"
        )
    if mode == "whole":
        reason = "" if complete else f"found {info['found']} of {info['expected']} eigenvalues"
        return Certificate("count", (-inf, inf, inf), prob.n_free, int(info["found"]), bool(complete), reason)
    region = (float(band[0]), float(band[1]), float(info["trusted_height"]))
    reason = (
        ""
        if complete
        else (
            "a check of the slicing failed"
            if not info["complete"]
            else f"the discs ({info['trusted_height']:.3g} high) are lower than Bendixson's bound {info['pair_height_bound']:.3g}"
        )
    )
    return Certificate("bendixson", region, None, found, bool(complete), reason)


def _band_height(info: dict, band) -> float:
    """Lowest height of the trusted part of the discs that cover the band."""
    sig, rad = np.asarray(info["shifts"]), np.asarray(info["radii"])
    reach = ALPHA * rad
    over = (sig + reach >= band[0]) & (sig - reach <= band[1])
    return float(np.min(disc_height(rad[over], ALPHA))) if over.any() else 0.0
