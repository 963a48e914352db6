"""One complex pair followed through a sequence of stored spectra by its
nearest eigenvalue (Figs. 8 and 12): which eigenvalue continues it, its
life, the longest-lived pair of a scan, and the two real eigenvalues it
collides from. What the stages and the figures both need; no physics is
computed here."""

from __future__ import annotations

import numpy as np


def complex_members(lam: np.ndarray, thr: float) -> np.ndarray:
    """The Im > thr eigenvalues of a spectrum (one member of each pair)."""
    lam = np.asarray(lam)
    return lam[lam.imag > thr]


def continuing(candidates: np.ndarray, lam: complex, square_root: bool = False) -> int | None:
    """The index of the eigenvalue among `candidates` (Im > 0 members of
    pairs) that continues the pair `lam` from one spectrum to the next: the
    nearest, if within half the Im of `lam` (square_root: the larger Im of
    the two) or 1e-3 of |lam| (None: the pair is gone).

    Along a Newtonian run (Fig. 8) the spectra are close in time and a
    larger move is a jump at a contact change. Between the strains of an
    AQS scan (Fig. 12), near a birth or a death Im goes as the square root
    of the distance to it, and changes between two strains by up to the
    larger of the two: half of it loses a newborn pair that grows fast."""
    if not candidates.size:
        return None
    j = int(np.argmin(np.abs(candidates - lam)))
    im = max(abs(lam.imag), abs(candidates[j].imag)) if square_root else 0.5 * abs(lam.imag)
    return j if abs(candidates[j] - lam) < max(im, 1e-3 * abs(lam)) else None


def _follow(spectra, thresholds, track: np.ndarray, start: int, lam: complex, direction: int) -> tuple[int, complex]:
    """Follow the pair through `lam` from index `start` in `direction` while
    it is complex (continuing, square_root), writing its eigenvalues into
    `track`; (the first index where it is not, its last eigenvalue)."""
    k = start
    while 0 <= k < len(spectra):
        c = complex_members(spectra[k], thresholds[k])
        j = continuing(c, lam, square_root=True)
        if j is None:
            break
        lam = complex(c[j])
        track[k] = lam
        k += direction
    return k, lam


def pair_life(spectra, thresholds, start: int, lam0: complex) -> tuple[int, int, np.ndarray]:
    """(first, last) index of the spectra of a strain scan in which the pair
    through `lam0` at `start` is complex (followed both ways by continuing,
    square_root), and its eigenvalue in each (nan outside its life)."""
    track = np.full(len(spectra), np.nan + 0j)
    for direction in (1, -1):
        _follow(spectra, thresholds, track, start, lam0, direction)
    alive = np.flatnonzero(np.isfinite(track.real))
    if not alive.size:
        raise ValueError(f"no complex eigenvalue continues {lam0} at index {start}")
    return int(alive[0]), int(alive[-1]), track


def longest_lived(spectra, thresholds) -> tuple[int, complex] | None:
    """(index, eigenvalue) of a member of the pair that stays complex over
    the most spectra of a strain scan (pair_life; the first such; None: no pair)."""
    best, found = -1, None
    for k, (lam, thr) in enumerate(zip(spectra, thresholds)):
        for z in complex_members(lam, thr):
            first, last, _ = pair_life(spectra, thresholds, k, complex(z))
            if last - first > best:
                best, found = last - first, (k, complex(z))
    return found


def nearest_real(lam: np.ndarray, thr: float, x: float) -> tuple[float, float]:
    """The two real eigenvalues of a spectrum on either side of x (the two
    nearest x from below and above; nan if there are fewer than two)."""
    lam = np.asarray(lam)
    real = np.sort(lam.real[np.abs(lam.imag) <= thr])
    if real.size < 2:
        return float("nan"), float("nan")
    k = int(np.clip(np.searchsorted(real, x), 1, real.size - 1))
    return float(real[k - 1]), float(real[k])


def resolve_collision(spectra, thresholds, start: int, lam: complex, toward: int):
    """A collision of the pair through `lam` at index `start` of a strain
    scan, resolved: the pair followed toward index 0 (toward = -1) or the
    end (+1) while it is complex, then the two real eigenvalues it collides
    from, each two nearest the midpoint of the two before. (the pair's
    eigenvalue, lo, hi) at every index, nan where not defined; None if no
    complex eigenvalue continues `lam` at `start`."""
    n = len(spectra)
    track, lo, hi = np.full(n, np.nan + 0j), np.full(n, np.nan), np.full(n, np.nan)
    k, lam = _follow(spectra, thresholds, track, start, lam, toward)
    if k == start:
        return None
    anchor = lam.real
    while 0 <= k < n:
        lo[k], hi[k] = nearest_real(spectra[k], thresholds[k], anchor)
        anchor = 0.5 * (lo[k] + hi[k])
        k += toward
    return track, lo, hi
