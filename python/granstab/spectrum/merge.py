"""Merging the slices of a slicing into one list without duplicates: the
trusted intervals of Re lambda form a chain, each cell of the chain takes its
eigenvalues from one slice, and the boundaries between cells lie in the
widest gaps of the eigenvalues both neighbours found."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .slices import Slice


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


def _chain(a: np.ndarray, bnd: np.ndarray, lo: float, hi: float) -> list[int]:
    """Indices of the slices whose trusted intervals [a, bnd] reach farthest,
    one after the other, from lo towards hi (empty if none covers lo)."""
    cand = np.flatnonzero(a <= lo)
    if cand.size == 0:
        return []
    cur = int(cand[np.argmax(bnd[cand])])
    chain = [cur]
    while bnd[cur] < hi:
        cand = np.flatnonzero((a <= bnd[cur]) & (bnd > bnd[cur]))
        if cand.size == 0:
            break
        cur = int(cand[np.argmax(bnd[cand])])
        chain.append(cur)
    return chain


def _cuts(slices: Sequence[Slice], chain: list[int], a: np.ndarray, bnd: np.ndarray, lo: float, end: float):
    """The cell boundaries of the chain (lo, ..., end) and the number of
    overlaps in which the two neighbours found different counts."""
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
    return cuts, mismatches


def _orphans(slices: Sequence[Slice], owners: list[Slice], cuts: list, lo: float, end: float, match_tol: float):
    """Eigenvalues found by some slice outside the disc of their cell's owner
    (large |Im|), deduplicated by value."""
    cut_arr = np.array(cuts)
    orphans = []
    for s in slices:
        lam = s.lam[(s.lam.real >= lo) & (s.lam.real <= end)]
        if lam.size == 0:
            continue
        cell = np.clip(np.searchsorted(cut_arr, lam.real, side="right") - 1, 0, len(owners) - 1)
        for x, c in zip(lam, cell):
            owner = owners[c]
            if owner is not s and abs(x - owner.sigma) >= owner.radius:
                orphans.append(x)
    kept: list[complex] = []
    for x in orphans:
        if all(abs(x - q) > match_tol for q in kept):
            kept.append(x)
    return np.array(kept, complex)


def merge_slices(slices: Sequence[Slice], lo: float, hi: float, match_tol: float) -> tuple[np.ndarray, float, int]:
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
    chain = _chain(a, bnd, lo, hi)
    if not chain:
        return np.zeros(0, complex), lo, 0
    end = min(float(bnd[chain[-1]]), hi)
    cuts, mismatches = _cuts(slices, chain, a, bnd, lo, end)
    out = []
    for c, s_idx in enumerate(chain):
        lam = slices[s_idx].lam
        x0, x1 = cuts[c], cuts[c + 1]
        last = c == len(chain) - 1
        sel = (lam.real >= x0) & ((lam.real <= x1) if last else (lam.real < x1))
        out.append(lam[sel])
    owners = [slices[i] for i in chain]
    lam = np.concatenate(out + [_orphans(slices, owners, cuts, lo, end, match_tol)])
    return lam, end, mismatches
