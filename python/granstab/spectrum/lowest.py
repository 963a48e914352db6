"""The k lowest eigenvalues of D by spectrum slicing from just below 0
upwards (lowest_by_slicing), with three completeness checks: the floor
(inertia.symmetric_inertia: nothing below the chain of trusted discs), the
determinant-sign parity at every shift (determinant.parity_checks), and the
height of each disc against the |Im| found near it."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._arrays import count, real_number
from ..errors import InvalidInput
from ..linalg import metis_superlu
from .certificate import Certificate, certify_below
from .checks import _tolerance
from .determinant import parity_checks
from .inertia import symmetric_inertia
from .locate import missing_interval
from .merge import merge_slices
from .plan import Planned, _plan_of, _replan
from .problem import ProblemSource, StabilityProblem
from .result import _sorted
from .slices import ALPHA, GAMMA, Slice, _height, _next_radius, _next_shift, _Slicer, disc_height

#: eigenvalues asked per shift by lowest_by_slicing, block size and basis / nev of its Krylov-Schur
#: (benchmarks/bench_slicing.py: at 3N = 3e4 the factorization is cheap against the orthogonalization
#: of a large basis, so many moderate slices beat a few large ones).
LOWEST_PER_SHIFT = 120
LOWEST_BLOCK = 8
LOWEST_BASIS = 3.0
#: a slice is redone with twice the vectors when its disc, at the edge of its trusted interval
#: (height sqrt(1 - ALPHA^2) r), is lower than HEIGHT_MARGIN times the largest |Im| found near it.
HEIGHT_MARGIN = 1.5
#: a certified slicing covers CERTIFY_GUARD + CERTIFY_GUARD_FRACTION k eigenvalues beyond the k lowest:
#: the deflated symmetric part's spectrum starts a few spacings below the top of the list
#: (certificate.py), so the proof at Re lambda_k needs some eigenvalues above it in the list.
#: how far out a certified slicing trusts each disc that is high enough (lowest_by_slicing's
#: alpha_max): a pair missed near a disc's edge fails the proof and brings the repairs, so the
#: wider trust is safe there (2 of 12 shifts fewer, -13 % CPU at N = 4000, k = 1200).
CERTIFIED_ALPHA_MAX = 0.95
CERTIFY_GUARD = 16
#: rounds in which a failed proof redoes the whole chain with twice the eigenvalues per shift
RAISE_ROUNDS = 2
#: rounds in which a proof that counts eigenvalues missing redoes, with twice the eigenvalues, only
#: the slices where the first of them lie (located by bisection of the count: locate.py); locating
#: stops after two rounds in a row that lower no count, and raises no slice past LOCATE_MAX_FACTOR
#: times the per-shift count (at N = 1e4 the lowest deficit of a short deflation is not a missing
#: eigenvalue: benchmarks/README.md).
LOCATE_ROUNDS = 6
LOCATE_MAX_FACTOR = 4
CERTIFY_GUARD_FRACTION = 0.02


@dataclass(frozen=True, eq=False)
class Lowest:
    """What lowest_by_slicing found: the k lowest eigenvalues by Re lambda
    (exact zeros aside, sorted by Re then Im), whether nothing lower can be
    missing, and the details (info: shifts, radii, checks, profile)."""

    eigenvalues: np.ndarray
    complete: bool
    info: dict


def _trust_fraction(radius: float, height: float, alpha_max: float) -> float:
    """The largest fraction alpha <= alpha_max (and >= ALPHA) of a disc's radius
    at which the disc is still HEIGHT_MARGIN times higher than `height`."""
    x = HEIGHT_MARGIN * height / radius if radius > 0 else 1.0
    return float(np.clip(math.sqrt(max(0.0, 1.0 - x * x)), ALPHA, alpha_max))


class _LowestSlicer(_Slicer):
    """The slices of lowest_by_slicing: `nev` eigenvalues per shift unless
    told otherwise, a basis of `basis_per_nev` times that, each disc trusted
    up to alpha_max of its radius (_trust_fraction), and the floors proven."""

    def __init__(
        self,
        prob: StabilityProblem,
        nev: int,
        block: int,
        basis_per_nev: float,
        tol: float,
        seed: int,
        factorize: Callable,
        progress: Callable | None,
        alpha_max: float = ALPHA,
        keep_basis: bool = False,
    ):
        widen = self._widen if alpha_max > ALPHA else None
        super().__init__(
            prob,
            "lowest_by_slicing",
            factorize=factorize,
            tol=tol,
            seed=seed,
            block=block,
            progress=progress,
            trust=widen,
            keep_basis=keep_basis,
        )
        self.nev, self.basis_per_nev, self.alpha_max = nev, basis_per_nev, alpha_max
        self.inertia: dict[float, int | None] = {}  # floor a -> symmetric_inertia(prob, a)
        self.stats["floor_s"] = 0.0

    def _widen(self, s: Slice) -> Slice:
        return dataclasses.replace(s, alpha=_trust_fraction(s.radius, _height(s.lam), self.alpha_max))

    def solve(self, sigma: float, nev: int | None = None, replace: Slice | None = None) -> Slice:
        nev = min(self.nev if nev is None else nev, self.prob.near_limit(self.block))
        basis = min(self.prob.n_free - 1, int(math.ceil(self.basis_per_nev * nev)))
        return self.run(sigma, nev, basis, replace)

    def distrust(self, s: Slice) -> None:
        """Trust s for ALPHA of its radius only (its disc is too low for more)."""
        self.slices = [dataclasses.replace(x, alpha=ALPHA) if x is s else x for x in self.slices]

    def merged(self, lo: float) -> tuple[np.ndarray, float, int]:
        return merge_slices(self.slices, lo, self.prob.gershgorin[1], self.match_tol)


def _lowest_radius(s: Slice) -> float:
    """The next radius as predicted for the nev eigenvalues a slice is sure to
    converge (one that converged more is followed by a smaller disc: a
    prediction from its own count leaves gaps that cost fill-in shifts)."""
    return _next_radius(s, min(s.nev, s.lam.size) if s.nev else None)


def _cover(sl: _LowestSlicer, lo: float, k: int, pending: list[Planned]):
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
        rho = _lowest_radius(sl.solve(sig, nev))


def _to_repair(sl: _LowestSlicer, lam: np.ndarray, checks: list, end: float):
    """(slices to redo with more vectors, slices to trust for ALPHA of their
    radius only): both ends of every failed parity check are redone, and so
    is every slice whose disc is not HEIGHT_MARGIN times higher, at the edge
    of its trusted interval, than the largest |Im| found near it, unless
    trusting it for ALPHA only is enough."""
    bad: dict[int, Slice] = {}
    for c in checks:
        if c["ok"] is False:
            bad.update((id(s), s) for s in sl.slices if s.sigma in (c["a"], c["b"]))
    lower = []
    for s in sl.slices:
        if s.sigma >= end or id(s) in bad:
            continue
        need = HEIGHT_MARGIN * _height(lam[np.abs(lam.real - s.sigma) < 2.0 * s.radius])
        if disc_height(s.radius, s.alpha) >= need:
            continue
        if s.alpha > ALPHA and disc_height(s.radius) >= need:
            lower.append(s)
        else:
            bad[id(s)] = s
    return sorted(bad.values(), key=lambda s: s.sigma), lower


def _prove_floor(sl: _LowestSlicer, lo: float, k: int, pending: list[Planned], floor: bool):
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
    prob: ProblemSource,
    k: int,
    *,
    per_shift: int | None = None,
    block: int = LOWEST_BLOCK,
    basis: float = LOWEST_BASIS,
    tol: float = 1e-12,
    seed: int = 0,
    factorize: Callable | None = None,
    plan: dict[str, Any] | Sequence[float] | None = None,
    floor: bool = True,
    max_repairs: int = 3,
    alpha_max: float = ALPHA,
    certify: bool = False,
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

    certify: also prove the list complete without a bound of |Im lambda|
    (certificate.certify_below, the deflated Bendixson floor: it covers a
    few more eigenvalues and keeps each slice's Schur vectors, n x the
    eigenvalues found); the proof is info["certificate"].

    plan: a previous state's info (its shifts, radii and per_shift, e.g. the
    last AQS step's): the shifts are placed from those radii (_replan)
    instead of by the adaptive search, which then only fills what is left (a
    warm start; the result is the same to the solver's accuracy).
    factorize: the sparse LU
    of K_r - sigma M_r (default: SuperLU on a METIS order). progress: called
    with each slice. prob: a StabilityProblem, a packing or (K, mass)."""
    prob = StabilityProblem.of(prob, name="prob")
    k, nev, block, basis, tol, max_repairs, alpha_max = _lowest_arguments(
        prob, k, per_shift, block, basis, tol, max_repairs, alpha_max
    )
    alpha_plan = float(np.min(plan["alphas"])) if isinstance(plan, dict) and "alphas" in plan else ALPHA
    pending = _replan(_plan_of(plan), min(alpha_plan, alpha_max))
    planned = len(pending)
    fac = metis_superlu if factorize is None else factorize
    sl = _LowestSlicer(prob, nev, block, basis, tol, seed, fac, progress, alpha_max, keep_basis=certify)
    if pending:
        sigma0, _, nev0 = pending.pop(0)
        s0 = sl.solve(sigma0, nev0)
    else:
        s0 = sl.solve(0.0)
    lo = s0.sigma - s0.alpha * s0.radius
    if not certify:
        return _lowest_result(sl, _repaired_rounds(sl, lo, k, pending, floor, max_repairs), k, planned)
    found, cert, proof_s, rounds, located = _certified_rounds(sl, lo, k, pending, floor, max_repairs)
    res = _lowest_result(sl, found, k, planned)
    res.info.update(certificate=cert, certificate_s=proof_s, proof_rounds=rounds, located_rounds=located)
    return res


def _certified_rounds(sl: _LowestSlicer, lo: float, k: int, pending: list[Planned], floor: bool, max_repairs: int):
    """Slice and prove (_certificate) until the proof holds: first without
    repairs (the proof sees every pair, so the height checks' repairs wait
    until it fails); then, while it counts eigenvalues missing, up to
    LOCATE_ROUNDS times with the slices where the first of them lie
    (locate.missing_interval) redone with twice their eigenvalues; then with
    the repairs; then up to RAISE_ROUNDS times with every slice of the chain
    redone with twice its eigenvalues (discs twice as high, over pairs no
    check saw) and a guard twice as long. Returns (rounds state,
    Certificate, seconds of the proofs and of locating, proofs of the whole
    list made, located rounds)."""
    n_free, guard = sl.prob.n_free, CERTIFY_GUARD + int(CERTIFY_GUARD_FRACTION * k)
    clock = dict(proof_s=0.0)

    def timed(f, *args):
        t = time.perf_counter()
        out = f(*args)
        clock["proof_s"] += time.perf_counter() - t
        return out

    found = _repaired_rounds(sl, lo, min(n_free, k + guard), pending, floor, 0)
    cert = timed(_certificate, sl, found, k)
    rounds = located = stalled = 0
    while not cert.complete and max_repairs and located < LOCATE_ROUNDS and _lacks(cert) and stalled < 2:
        a, b = timed(
            missing_interval, sl.prob, sl.slices, found.eigenvalues, found.lo, cert.region[1], guard, sl.match_tol
        )
        if not _raise_between(sl, a, b):
            break
        lacking = _lacking(cert)
        found = _repaired_rounds(sl, found.lo, min(n_free, k + guard), pending, floor, 0)
        cert, located = timed(_certificate, sl, found, k), located + 1
        stalled = stalled + 1 if _lacking(cert) >= lacking else 0
    for attempt in range(1, 2 + RAISE_ROUNDS if max_repairs and not cert.complete else 1):
        if attempt >= 2:
            for s in [s for s in sl.slices if s.sigma < found.end]:
                sl.solve(s.sigma, 2 * s.nev, replace=s)
            guard *= 2
        runs, before = sl.runs, found.eigenvalues
        found = _repaired_rounds(sl, found.lo, min(n_free, k + guard), pending, floor, max_repairs)
        if attempt == 1 and sl.runs == runs and np.array_equal(found.eigenvalues, before):
            continue  # the repairs changed nothing: the same proof would fail again
        cert, rounds = timed(_certificate, sl, found, k), rounds + 1
        if cert.complete:
            break
    return found, cert, clock["proof_s"], 1 + located + rounds, located


def _lacks(cert: Certificate) -> bool:
    """Whether a failed proof counted eigenvalues missing from the list."""
    return cert.expected is not None and cert.expected > cert.found


def _lacking(cert: Certificate) -> int:
    return 0 if cert.expected is None else cert.expected - cert.found


def _raise_between(sl: _LowestSlicer, a: float, b: float) -> bool:
    """Redo with twice their eigenvalues the slices whose trusted intervals meet
    (a, b), none beyond LOCATE_MAX_FACTOR times the slicer's per-shift count;
    whether any was redone."""
    redo = [s for s in sl.slices if s.sigma - s.alpha * s.radius < b and s.sigma + s.alpha * s.radius > a]
    redo = [s for s in redo if 2 * s.nev <= LOCATE_MAX_FACTOR * sl.nev]
    for s in redo:
        sl.solve(s.sigma, 2 * s.nev, replace=s)
    return bool(redo)


def _certificate(sl: _LowestSlicer, r: _Rounds, k: int) -> Certificate:
    """The deflated Bendixson floor of the whole merged list at tau halfway
    between Re lambda_k and the next larger Re in the list (or the end of the chain)."""
    lam = r.eigenvalues
    if lam.size < k:
        region = (-math.inf, r.end, math.inf)
        return Certificate("deflated-bendixson", region, None, int(lam.size), False, f"only {lam.size} of {k} found")
    top = float(lam[k - 1].real)
    above = lam.real[lam.real > top]
    tau = 0.5 * (top + (float(above.min()) if above.size else r.end))
    return certify_below(sl.prob, sl.slices, lam, tau, sl.match_tol)


def _lowest_arguments(prob: StabilityProblem, k, per_shift, block, basis, tol, max_repairs, alpha_max):
    """lowest_by_slicing's arguments, checked: (k, nev, block, basis, tol, max_repairs, alpha_max)."""
    k = count("k", k, minimum=1)
    block = count("block", block, minimum=1)
    max_repairs = count("max_repairs", max_repairs, 0)
    tol = _tolerance(tol)
    basis = real_number("basis", basis)
    if basis < 1.2:
        raise InvalidInput(f"basis: must be at least 1.2 (basis / per_shift of the Krylov-Schur), got {basis}")
    if k > prob.n_free:
        raise InvalidInput(f"k: {k} exceeds the {prob.n_free} eigenvalues left once the exact zeros are aside")
    nev = min(LOWEST_PER_SHIFT, k + 8) if per_shift is None else count("per_shift", per_shift, 2)
    if nev > prob.near_limit(block):
        raise InvalidInput(
            f"per_shift: {nev} is too large for the {prob.n_free}-dimensional reduced problem "
            f"(at most {prob.near_limit(block)}); use dense_spectrum"
        )
    alpha_max = real_number("alpha_max", alpha_max)
    if not ALPHA <= alpha_max < 1:
        raise InvalidInput(f"alpha_max: must be in [ALPHA = {ALPHA}, 1), got {alpha_max}")
    return k, nev, block, basis, tol, max_repairs, alpha_max


@dataclass(frozen=True, eq=False)
class _Rounds:
    """The state of a slicing after its last repair round."""

    lo: float
    eigenvalues: np.ndarray
    end: float
    mismatches: int
    covered: bool
    floor: dict[str, Any]
    checks: list[dict]
    repaired: int


def _repaired_rounds(
    sl: _LowestSlicer, lo: float, k: int, pending: list[Planned], floor: bool, max_repairs: int
) -> _Rounds:
    """Cover the k lowest and prove the floor, check the parity and the heights,
    and redo the slices that fail them with twice the vectors, up to
    max_repairs rounds (distrusting a disc beyond ALPHA costs no round)."""
    prob, repaired = sl.prob, 0
    scale, t = prob.norm or 1.0, int(prob.translations.shape[1])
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
            return _Rounds(lo, lam, end, mism, covered, flo, checks, repaired)
        for s in redo:
            sl.solve(s.sigma, min(2 * s.nev, prob.n_free - 2 - sl.block), replace=s)


def _lowest_result(sl: _LowestSlicer, r: _Rounds, k: int, planned: int) -> Lowest:
    heights_ok = not any(_to_repair(sl, r.eigenvalues, [], r.end))
    height = min((disc_height(s.radius, s.alpha) for s in sl.slices if s.sigma < r.end), default=0.0)
    parity_ok = all(c["ok"] is not False for c in r.checks)
    complete = bool(r.covered and r.floor["proven"] and parity_ok and heights_ok and r.mismatches == 0)
    order = sorted(sl.slices, key=lambda s: s.sigma)
    info = dict(
        shifts=np.array([s.sigma for s in order]),
        radii=np.array([s.radius for s in order]),
        alphas=np.array([s.alpha for s in order]),
        per_shift=np.array([s.nev for s in order]),
        slices=len(order),
        runs=sl.runs,
        repaired=r.repaired,
        parity=r.checks,
        parity_ok=parity_ok,
        floor=r.floor,
        heights_ok=heights_ok,
        overlap_mismatches=r.mismatches,
        covered=(r.lo, r.end),
        height=height,
        planned=planned,
        complete=complete,
        **sl.stats,
    )
    return Lowest(r.eigenvalues[:k], complete, info)
