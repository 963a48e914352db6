"""Recognising a mode or a pair of D again at a nearby state, by the overlap
of its subspace: step to step in an AQS run (granstab.tracking) and along
the strain scans of the figures (granstab.reproduce.stages.scans). Within
one Ritz basis, where no eigenvectors are at hand, the same rule is
`pair.match_pair` (the probes of an event).

Eigenvectors turn little between nearby states, so the overlap of a mode
with itself stays near 1 while two different modes overlap little (the
eigenvectors of a non-symmetric matrix are not orthogonal, so "little" is
not 0; the callers set the bar).
"""

from __future__ import annotations

import numpy as np


def mode_overlaps(V: np.ndarray, u: np.ndarray) -> np.ndarray:
    """|v^H u| of every column v of V with the vector u (unit columns: in [0, 1])."""
    return np.abs(V.conj().T @ u)


def nearest_mode(V: np.ndarray, u: np.ndarray) -> int:
    """The column of V that overlaps u most: the same mode at the next state."""
    return int(np.argmax(mode_overlaps(V, u)))


def pair_overlaps(U, V) -> np.ndarray:
    """Overlaps of every pair of U (columns) with every pair of V: a pair's
    modes are u and conj(u), so the better of |u^H v| and |u^H conj(v)| =
    |u^T v| counts, of unit-normalized columns; in [0, 1], 1 for the same
    pair. One matrix product each, so matching hundreds of pairs stays cheap."""
    U, V = (np.asarray(X, complex) for X in (U, V))
    U, V = (X[:, None] if X.ndim == 1 else X for X in (U, V))
    U, V = U / np.linalg.norm(U, axis=0), V / np.linalg.norm(V, axis=0)
    return np.maximum(np.abs(U.conj().T @ V), np.abs(U.T @ V))


def pair_overlap(u: np.ndarray, v: np.ndarray) -> float:
    """pair_overlaps of two single pairs."""
    return float(pair_overlaps(u, v)[0, 0])


def plane_overlap(qa: np.ndarray, qb: np.ndarray) -> float:
    """Mean squared cosine of the principal angles of two orthonormal bases (1: the same plane)."""
    return float(np.sum((qa.T @ qb) ** 2) / max(qa.shape[1], qb.shape[1]))


def nearest_plane(q: np.ndarray, bases) -> tuple[int, float]:
    """(index, overlap) of the orthonormal basis among `bases` whose plane
    overlaps q's most: a pair (a complex vector's Re and Im, or two real
    modes) at the next state."""
    scores = [plane_overlap(q, b) for b in bases]
    best = int(np.argmax(scores))
    return best, scores[best]


def one_to_one(scores: np.ndarray, min_overlap: float) -> list[tuple[int, int]]:
    """Greedy one-to-one matching of the rows of `scores` (old) to its
    columns (new), best overlap first, pairs below min_overlap left
    unmatched: the (row, column) pairs in the order they were matched."""
    used_rows: set[int] = set()
    used_cols: set[int] = set()
    matched = []
    for flat in np.argsort(-scores, axis=None):
        r, c = (int(i) for i in np.unravel_index(flat, scores.shape))
        if scores[r, c] < min_overlap:
            break
        if r in used_rows or c in used_cols:
            continue
        used_rows.add(r)
        used_cols.add(c)
        matched.append((r, c))
    return matched
