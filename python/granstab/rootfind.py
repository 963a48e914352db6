"""The event root-find of granstab.bracketing, on probes that classify a
pair as complex or real and carry its signed squared gap Delta.

The root-find (`find_event`). Brent-Dekker on F = +-Delta (the sign chosen
so that F > 0 before the event, F <= 0 after it): inverse quadratic or
secant interpolation, each step accepted only if it at least halves the
step before last, otherwise bisection; a step shorter than the tolerance is
lengthened to it, so once the interpolation has converged the next probe
lands just past the root and closes the bracket. The bracket only ever
shrinks to the sub-interval whose ends are classified on opposite sides,
exactly as bisection does, so (lo, hi] is always a valid bracket whatever
Delta does (noise, a kink at a contact change, a jump of the relaxed state);
a non-smooth Delta only costs probes. `method="bisect"` is plain bisection
on the same probes, the reference of the tests and benchmarks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._arrays import choice
from .errors import InvalidInput
from .records import Unpackable


@dataclass(frozen=True)
class Probe:
    """The pair at one strain: which side it is on, and its gap."""

    gamma: float
    complex_: bool
    lam: complex  # the pair's eigenvalue (complex side) or the midpoint (real side)
    delta: float  # |lambda_1 - lambda_2|: 2 Im lambda, or the real splitting
    gap2: float = float("nan")  # signed squared gap Delta: delta^2 on the real side, -delta^2 on the complex side
    role: str = "root"  # "end" (a step end), "root" (the root-find), "fit" (added for the exponent fits)


@dataclass(frozen=True)
class Bracket(Unpackable):
    """find_event's result: the bracket (lo, hi] of the event, the probes in
    the order made, and the secant root of F on the bracket (the best
    estimate of gamma_c)."""

    lo: float
    hi: float
    probes: list
    root: float


def _happened(pr: Probe, birth: bool) -> bool:
    return pr.complex_ == birth


def _value(pr: Probe, birth: bool) -> float:
    """F = +-Delta, > 0 before the event and <= 0 after it; its sign always
    follows the classification (Delta within 4 tau^2 of 0, or nan, is set
    to the smallest value of the right sign)."""
    f = pr.gap2 if birth else -pr.gap2
    if not math.isfinite(f):
        return f
    if _happened(pr, birth):
        return min(f, 0.0)
    return max(f, 5e-324)


def _bisect(lo, hi, evaluate, birth, precision, probes):
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # precision below the spacing of floats
            break
        pr = evaluate(mid)
        probes.append(pr)
        if _happened(pr, birth):
            hi = mid
        else:
            lo = mid
    return lo, hi


EPS = float(np.finfo(float).eps)
CONVERGED = 200.0
"""An interpolation step shorter than CONVERGED x precision means the next
estimate is good to far better than the precision (superlinear
convergence): the probe is then placed just past it (by half the
precision), so that the next one, just before it, closes the bracket;
both lie where the exponent fits want them, and no probe is spent on the
root itself."""


def _brent(a, fa, b, fb, evaluate, birth, precision, probes, max_probes):
    """Brent-Dekker zeroin on F from a (F > 0) to b (F <= 0). b is the best
    point, c the contrapoint, the event lies in between; the bracket ends
    when |c - b| <= precision. Returns (lo, hi) or None after max_probes."""
    c, fc = a, fa
    d = e = b - a
    for _ in range(max_probes):
        if (fb > 0) == (fc > 0):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        floor = 4.0 * EPS * max(abs(b), abs(c))  # below this a step no longer moves b
        if abs(c - b) <= max(precision, floor):
            return (b, c) if b < c else (c, b)
        tol1 = max(0.49 * precision, floor)
        m = 0.5 * (c - b)
        if abs(e) < tol1 or not abs(fa) > abs(fb) or not all(map(math.isfinite, (fa, fb, fc))):
            d = e = m  # bisection
        else:
            s = fb / fa
            if a == c:  # secant
                p, q = 2.0 * m * s, 1.0 - s
            else:  # inverse quadratic interpolation
                q, r = fa / fc, fb / fc
                p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0:
                q = -q
            p = abs(p)
            if 2.0 * p < min(3.0 * m * q - abs(tol1 * q), abs(e * q)):
                e, d = d, p / q
            else:
                d = e = m
        a, fa = b, fb
        if abs(d) < CONVERGED * precision and abs(d) + tol1 < abs(2.0 * m):
            b = b + d + math.copysign(tol1, m)  # converging: land just past the estimate
        else:
            b = b + (d if abs(d) > tol1 else math.copysign(tol1, m))
        pr = evaluate(b)
        probes.append(pr)
        fb = _value(pr, birth)
        if not math.isfinite(fb):  # no Delta: the sign from the classification
            fb = -math.inf if _happened(pr, birth) else math.inf
    return None


def find_event(
    lo: float,
    hi: float,
    evaluate,
    birth: bool,
    precision: float,
    method: str = "brent",
    ends: tuple | None = None,
    max_probes: int = 60,
):
    """Bracket (lo, hi] for the strain where a pair appears (birth) or
    disappears (death). evaluate(gamma) -> Probe. ends: the Probes at lo
    and hi if known (they are evaluated otherwise, and counted); each is
    taken on the side the step assigns it (lo before the event, hi after)
    even if its own classification disagrees. Returns (lo, hi, probes,
    gamma_root), probes in the order made; gamma_root is the secant root of
    F on the final bracket (the best estimate of gamma_c, within (lo, hi])."""
    choice("method", method, ("brent", "bisect"))
    if not hi - lo > 0:
        raise InvalidInput(f"lo, hi: empty bracket, got lo = {lo!r}, hi = {hi!r}")
    probes: list[Probe] = []
    if ends is None:
        ends = (evaluate(lo), evaluate(hi))
        probes += ends
    f_lo, f_hi = (_value(pr, birth) for pr in ends)
    f_lo = f_lo if f_lo > 0 else math.inf  # a contradicting end (or nan) forces bisection
    f_hi = f_hi if f_hi <= 0 else -math.inf
    out = None
    if method == "brent":
        out = _brent(lo, f_lo, hi, f_hi, evaluate, birth, precision, probes, max_probes)
    if out is None:
        lo_b, hi_b = (lo, hi) if method == "bisect" else _last_bracket(lo, hi, probes, birth)
        out = _bisect(lo_b, hi_b, evaluate, birth, precision, probes)
    return Bracket(out[0], out[1], probes, secant_root(out[0], out[1], list(ends) + probes, birth))


def _last_bracket(lo, hi, probes, birth):
    """The tightest (lo, hi] the probes so far certify."""
    for pr in probes:
        if lo < pr.gamma < hi:
            if _happened(pr, birth):
                hi = pr.gamma
            else:
                lo = pr.gamma
    return lo, hi


def secant_root(lo, hi, probes, birth) -> float:
    at = {pr.gamma: _value(pr, birth) for pr in probes}
    f_lo, f_hi = at.get(lo, math.nan), at.get(hi, math.nan)
    if math.isfinite(f_lo - f_hi) and f_lo > 0 >= f_hi:
        return min(hi, lo + (hi - lo) * f_lo / (f_lo - f_hi)) if f_lo - f_hi > 0 else hi
    return 0.5 * (lo + hi)
