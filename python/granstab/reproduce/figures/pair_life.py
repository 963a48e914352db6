"""Fig. 12(a): the longest-lived pair of the harmonic smooth scan across its
life, followed by its eigenvalue, with its birth and its death resolved
over their AQS steps (laws.h5 `collisions`): the two real eigenvalues that
meet, the pair, and the two real eigenvalues it parts into."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..claims import compare
from ..pairs import longest_lived, nearest_real, pair_life, resolve_collision

WINDOW = 4  # strains drawn before the birth and after the death of the followed pair
SQRT_POINTS = 3  # substeps on each side of a collision fitted by the square-root law
#: (name of the collision, its direction away from the pair's life: -1 earlier strains, +1 later)
SIDES = (("birth", -1), ("death", 1))


@dataclass(frozen=True)
class Collision:
    """The pair's birth or death resolved over one AQS step: at each
    substep strain the pair's eigenvalue (nan while real) and the two real
    eigenvalues it collides from or parts into (nan while complex)."""

    gamma: np.ndarray
    lam: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    gamma_real: float  # the real strain next to the collision
    gamma_complex: float  # the complex strain next to it
    gap_far: float  # hi - lo at the end of the step away from the collision
    gap_near: float  # hi - lo at gamma_real
    # where (hi - lo)^2 on the real side and (2 Im)^2 on the complex side,
    # each fitted linearly over its SQRT_POINTS substeps nearest the
    # collision, reach zero (nan: fewer substeps on a side); a square-root
    # collision has them at one strain, and the two slopes opposite
    zero_real: float
    zero_complex: float


@dataclass(frozen=True)
class FollowedPair:
    """One complex pair of the harmonic smooth scan across its life: its
    eigenvalue at each strain while complex, the two real eigenvalues nearest
    it a few strains before its birth and after its death, and the birth and
    death resolved (None: outside the scan, or not found on the substeps)."""

    gamma: np.ndarray
    re: np.ndarray
    im: np.ndarray  # 0 where the pair is real
    lo: np.ndarray  # the two real eigenvalues where it is real (nan while complex)
    hi: np.ndarray
    birth: float  # strain of the first complex point (nan: complex from the first strain)
    death: float  # strain after the last complex point (nan: alive at the end)
    strains: int  # on which the pair is complex
    collisions: dict  # "birth", "death" -> Collision (the ones resolved)


def _collision(scan: dict, lam: complex, toward: int) -> Collision | None:
    """The collision on one resolved step, the pair found from `lam` at the
    step's end inside its life (toward: away from the life)."""
    start = len(scan["gamma"]) - 1 if toward < 0 else 0
    found = resolve_collision(scan["spectra"], scan["thresholds"], start, lam, toward)
    if found is None:
        return None
    track, lo, hi = found
    real = np.flatnonzero(np.isfinite(lo))
    cx = np.flatnonzero(np.isfinite(track.real))
    if not real.size:
        return None
    near, far = (real[-1], real[0]) if toward < 0 else (real[0], real[-1])
    inner = cx[0] if toward < 0 else cx[-1]
    g = np.asarray(scan["gamma"])
    # the substeps nearest the collision on each side
    real_side = real[-SQRT_POINTS:] if toward < 0 else real[:SQRT_POINTS]
    cx_side = cx[:SQRT_POINTS] if toward < 0 else cx[-SQRT_POINTS:]
    gap = hi - lo
    return Collision(
        g,
        track,
        lo,
        hi,
        float(g[near]),
        float(g[inner]),
        float(gap[far]),
        float(gap[near]),
        _zero_of_square(g[real_side], gap[real_side]),
        _zero_of_square(g[cx_side], 2.0 * track.imag[cx_side]),
    )


def _zero_of_square(g: np.ndarray, x: np.ndarray) -> float:
    """Where x^2, fitted linearly in g, reaches zero (nan: fewer than 2 points, or flat)."""
    if g.size < 2:
        return float("nan")
    slope, intercept = np.polyfit(g, x**2, 1)
    return float(-intercept / slope) if slope != 0 else float("nan")


def follow_pair(gamma, spectra, thresholds, step: int, lam0: complex, resolved: dict | None = None):
    """The pair nearest lam0 at strain index `step` across its life, the real
    pair it comes from and goes to, and its collisions on the `resolved`
    steps ("birth"/"death" -> gamma, spectra, thresholds, step). None: no pair at `step`."""
    if not len(spectra) or not np.any(np.asarray(spectra[step]).imag > thresholds[step]):
        return None
    first, last, track = pair_life(spectra, thresholds, step, lam0)
    idx = np.arange(max(first - WINDOW, 0), min(last + WINDOW, len(spectra) - 1) + 1)
    re, im = track.real[idx].copy(), np.nan_to_num(track.imag[idx])
    lo, hi = np.full(idx.size, np.nan), np.full(idx.size, np.nan)
    for n, k in enumerate(idx):
        if not first <= k <= last:
            anchor = track[first].real if k < first else track[last].real
            lo[n], hi[n] = nearest_real(spectra[k], thresholds[k], anchor)
            re[n] = 0.5 * (lo[n] + hi[n])
    collisions = {}
    for name, toward in SIDES:
        scan = (resolved or {}).get(name)
        edge = first if toward < 0 else last
        if scan is not None and int(scan["step"]) == (first - 1 if toward < 0 else last):
            c = _collision(scan, complex(track[edge]), toward)
            if c is not None:
                collisions[name] = c
    return FollowedPair(
        gamma=np.asarray(gamma)[idx],
        re=re,
        im=im,
        lo=lo,
        hi=hi,
        birth=float(gamma[first]) if first > 0 else float("nan"),
        death=float(gamma[last + 1]) if last + 1 < len(spectra) else float("nan"),
        strains=last - first + 1,
        collisions=collisions,
    )


def longest_pair(scan: dict, resolved: dict | None) -> FollowedPair | None:
    """follow_pair of the longest-lived pair of a scan (gamma, spectra, thresholds)."""
    found = longest_lived(scan["spectra"], scan["thresholds"])
    if found is None:
        return None
    return follow_pair(scan["gamma"], scan["spectra"], scan["thresholds"], *found, resolved=resolved)


def draw_pair(a_re, a_im, pair: FollowedPair | None) -> None:
    """Panel (a): Re and Im of lambda across the pair's life, its resolved collisions as small dots."""
    if pair is None:
        a_re.text(0.5, 0.5, "no complex pair to follow", ha="center", transform=a_re.transAxes)
        return
    cx = pair.im > 0
    a_re.plot(pair.gamma, pair.lo, "v", color="C3", ms=4, label="the two real eigenvalues nearest it")
    a_re.plot(pair.gamma, pair.hi, "^", color="C3", ms=4)
    a_re.plot(pair.gamma[cx], pair.re[cx], "o-", color="C0", ms=4, label="Re λ of the pair")
    a_im.plot(pair.gamma[cx], pair.im[cx], "o-", color="C0", ms=4, label="±Im λ")
    a_im.plot(pair.gamma[cx], -pair.im[cx], "o-", color="C0", ms=4)
    a_im.plot(pair.gamma[~cx], 0 * pair.gamma[~cx], "s", color="C3", mfc="none", ms=4, label="real (Im = 0)")
    for n, c in enumerate(pair.collisions.values()):
        label = "resolved over the step" if n == 0 else None
        a_re.plot(c.gamma, c.lo, ".", color="C1", ms=3, label=label)
        a_re.plot(c.gamma, c.hi, ".", color="C1", ms=3)
        a_re.plot(c.gamma, c.lam.real, ".", color="C2", ms=3)
        a_im.plot(c.gamma, c.lam.imag, ".", color="C2", ms=3, label=label)
        a_im.plot(c.gamma, -c.lam.imag, ".", color="C2", ms=3)
        a_im.plot(c.gamma[np.isfinite(c.lo)], 0 * c.gamma[np.isfinite(c.lo)], ".", color="C1", ms=3)
    for a in (a_re, a_im):
        for g in (pair.birth, pair.death):
            if np.isfinite(g):
                a.axvline(g, color="k", ls="--", lw=0.8)
        a.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    a_re.set_ylabel("Re λ")
    a_im.set_ylabel("Im λ")
    a_im.set_xlabel("strain γ")
    a_re.set_title("(a) the longest-lived eigenpair along AQS, harmonic + constant k_t, smooth law", fontsize=10)
    a_re.legend(fontsize=7)
    a_im.legend(fontsize=7)


def pair_numbers(pair: FollowedPair | None) -> dict:
    """The summary's numbers of panel (a)."""
    if pair is None:
        return {}
    nums = dict(pair_birth=pair.birth, pair_death=pair.death, pair_max_im=float(pair.im.max()))
    for name, c in pair.collisions.items():
        nums.update(
            {
                f"{name}_gamma_real": c.gamma_real,
                f"{name}_gamma_complex": c.gamma_complex,
                f"{name}_gap_far": c.gap_far,
                f"{name}_gap_near": c.gap_near,
                f"{name}_step": float(c.gamma[1] - c.gamma[0]),
                f"{name}_zero_real": c.zero_real,
                f"{name}_zero_complex": c.zero_complex,
                f"{name}_zero_gap": abs(c.zero_real - c.zero_complex),
            }
        )
    return nums


def _collision_line(name: str, nums: dict):
    if f"{name}_gap_near" not in nums:
        side = "before the scan" if name == "birth" else "after the scan"
        return f"Its {name} is not resolved (the collision falls {side}, or the substeps lose the pair)."
    cites = {k: v for k, v in nums.items() if k.startswith(name + "_")}
    n = {k[len(name) + 1 :]: k for k in cites}

    def named(text):
        for short, full in n.items():
            text = text.replace("{" + short + ":", "{" + full + ":")
        return text

    meet = "meet" if name == "birth" else "part"
    head = (
        f"Its {name}, resolved by substeps of dγ = {{step:.1e}}: two real eigenvalues (gap {{gap_far:.3g}} at "
        f"the far end of the step, {{gap_near:.3g}} at γ = {{gamma_real:.7f}}) and the pair (complex "
        f"{'from' if name == 'birth' else 'up to'} γ = {{gamma_complex:.7f}}); their gap² and (2 Im λ)², fitted "
        f"linearly over {SQRT_POINTS} substeps each side, reach zero at γ = {{zero_real:.7f}} and {{zero_complex:.7f}}"
    )
    return compare(
        n["zero_gap"],
        "<=",
        n["step"],
        named(
            head + f", within one substep: the two real eigenvalues {meet} in a square-root collision, as in "
            "the paper's Fig. 12(a)."
        ),
        named(head + ", more than one substep apart: not one square-root collision (the step holds a jump)."),
        when_missing=named(head + " (too few substeps on a side to fit)."),
        **cites,
    )


def pair_lines(pair: FollowedPair | None, nums: dict) -> list:
    """Panel (a)'s sentences: the pair's life, then its birth and death resolved."""
    if pair is None:
        return ["No complex pair in the harmonic smooth scan to follow."]
    life = compare(
        "pair_death",
        ">",
        "pair_birth",
        f"Panel (a): the longest-lived pair of the harmonic smooth scan is complex at {pair.strains} strains, "
        "from γ = {pair_birth:.5f} to before γ = {pair_death:.5f}; largest Im λ {pair_max_im:.3g}.",
        "Panel (a): the longest-lived pair of the harmonic smooth scan dies at γ = {pair_death:.5f}, not after its "
        "birth at γ = {pair_birth:.5f}.",
        when_missing=f"Panel (a): the longest-lived pair of the harmonic smooth scan ({pair.strains} strains) is "
        "complex at the scan's first or last strain; largest Im λ {pair_max_im:.3g}.",
        **{k: nums[k] for k in ("pair_birth", "pair_death", "pair_max_im")},
    )
    return [life, *(_collision_line(name, nums) for name, _ in SIDES)]
