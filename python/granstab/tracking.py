"""Following complex pairs of D from one AQS step to the next (paper §V.B).

A pair is identified by its right eigenvector u (unit 2-norm, complex, of the
member with Im lambda > 0) and recognised at the next step by the overlap of
granstab.spectrum.matching (`pair_overlaps`, matched one to one); `min_overlap`
sets the bar.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .spectrum import growth_rate
from .spectrum.matching import one_to_one, pair_overlaps


@dataclass
class Track:
    id: int
    lam: complex
    vector: np.ndarray
    born: float  # gamma_c1 when bracketed, else the step's strain (nan: before the run)
    max_omega_i: float = 0.0


@dataclass(frozen=True)
class Matching:
    """One step's matching of the new pairs to the live tracks."""

    continued: list = field(default_factory=list)  # (track, index into the new pairs)
    born: list = field(default_factory=list)  # indices of new pairs without a track
    died: list = field(default_factory=list)  # tracks without a new pair


class PairTracker:
    """The set of live complex pairs, matched step to step by eigenvector overlap."""

    def __init__(self, min_overlap: float = 0.5):
        self.min_overlap = float(min_overlap)
        self.tracks: list[Track] = []
        self.next_id = 0

    def match(self, lams, vectors) -> Matching:
        """Greedy matching, best overlap first; nothing is changed."""
        if not self.tracks:
            return Matching(born=list(range(len(lams))))
        if len(lams) == 0:
            return Matching(died=list(self.tracks))
        scores = pair_overlaps(np.column_stack([t.vector for t in self.tracks]), np.column_stack(list(vectors)))
        matched = one_to_one(scores, self.min_overlap)
        used_t, used_p = {t for t, _ in matched}, {p for _, p in matched}
        continued = [(self.tracks[t], p) for t, p in matched]
        return Matching(
            continued=continued,
            born=[p for p in range(len(lams)) if p not in used_p],
            died=[t for k, t in enumerate(self.tracks) if k not in used_t],
        )

    def apply(self, m: Matching, lams, vectors, born_at) -> list[Track]:
        """Update continued tracks, drop dead ones, open new ones (born_at[i]
        is the birth strain of new pair i). Returns the new tracks."""
        for t, p in m.continued:
            t.lam, t.vector = complex(lams[p]), vectors[p]
            t.max_omega_i = max(t.max_omega_i, growth_rate(lams[p]))
        dead = {id(t) for t in m.died}
        self.tracks = [t for t in self.tracks if id(t) not in dead]
        new = []
        for p in m.born:
            t = Track(self.next_id, complex(lams[p]), vectors[p], float(born_at[p]), growth_rate(lams[p]))
            self.next_id += 1
            self.tracks.append(t)
            new.append(t)
        return new

    # ---------------------------------------------------------- checkpoints
    def state(self) -> dict:
        n = len(self.tracks)
        dim = self.tracks[0].vector.size if n else 0
        return {
            "track_id": np.array([t.id for t in self.tracks], dtype=np.int64),
            "track_lam": np.array([t.lam for t in self.tracks], dtype=complex),
            "track_born": np.array([t.born for t in self.tracks], dtype=float),
            "track_max_omega_i": np.array([t.max_omega_i for t in self.tracks], dtype=float),
            "track_vector": np.array([t.vector for t in self.tracks], dtype=complex).reshape(n, dim),
            "next_id": np.array([self.next_id], dtype=np.int64),
        }

    @classmethod
    def from_state(cls, state: dict, min_overlap: float = 0.5) -> PairTracker:
        tr = cls(min_overlap)
        tr.next_id = int(state["next_id"][0])
        for k in range(len(state["track_id"])):
            tr.tracks.append(
                Track(
                    int(state["track_id"][k]),
                    complex(state["track_lam"][k]),
                    np.array(state["track_vector"][k]),
                    float(state["track_born"][k]),
                    float(state["track_max_omega_i"][k]),
                )
            )
        return tr
