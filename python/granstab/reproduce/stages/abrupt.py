"""Why a state under the abrupt Coulomb law has complex pairs (Fig. 12).

The paper expects none: below the cap the abrupt law is a linear spring,
Hamiltonian with the harmonic normal force. Two terms of the exact K are
not symmetric there. The turning of the tangent, -(ft/r) n e^T
(docs/physics.md §4), is absent from the paper's linearization. A contact
flagged sliding (at the cap, s = 1, where the abrupt law's force has no
derivative) takes the saturated side's derivative, ft_delta = -sign(tau) mu
|F_n|' with ft_tau = 0. Its antisymmetric part has Frobenius norm
2 mu |F_n|' per contact (blocks ii, jj, ij, ji: mu |F_n|' each).

Each of the two is taken away in turn and the pairs are counted again: the
paper's linearization removes the turning, and the sliding contacts are put
on the elastic side of the cap (s = 1 - ELASTIC_SIDE, unflagged), where
the abrupt law's slope is the spring's -h."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ...packing import Packing
from ...spectrum import StabilityProblem, dense_spectrum
from ..presets import ELASTIC_SIDE

#: pairs not counted at this strain (the exact K has none)
NOT_COUNTED = -1


@dataclass(frozen=True)
class CapCause:
    """Per strain of an abrupt-law scan: the contacts flagged sliding; the
    complex pairs with the sliding contacts on the elastic side of the cap,
    with the paper's linearization (no turning), and with both (NOT_COUNTED
    where the exact K has no pair); the Frobenius norm of the antisymmetric
    part of K from the sliding contacts, from the turning, and its
    prediction 2 mu |F_n|' summed in quadrature over the sliding contacts
    (nan where two of them share a disk, or the normal law is not harmonic)."""

    sliding: np.ndarray
    pairs_elastic: np.ndarray
    pairs_paper: np.ndarray
    pairs_neither: np.ndarray
    asym_sliding: np.ndarray
    asym_turning: np.ndarray
    asym_predicted: np.ndarray


def antisymmetric_norm(k: sp.spmatrix) -> float:
    """||(K - K^T) / 2||_F."""
    a = (k - k.T) / 2.0
    return float(np.sqrt(a.multiply(a).sum()))


def elastic_side(p: Packing) -> Packing:
    """`p` with every contact flagged sliding moved just below the cap
    (|tau| scaled by 1 - ELASTIC_SIDE, unflagged): the other one-sided
    derivative of the abrupt law there."""
    i, j, tau = p.contacts
    flagged = np.asarray(p.contact_sliding, bool)
    tau = np.where(flagged, tau * (1.0 - ELASTIC_SIDE), tau)
    return Packing(
        p.positions,
        p.radii,
        p.box_side,
        p.gamma,
        model=p.model,
        angles=p.angles,
        contacts=(i, j, tau),
        contact_sliding=np.zeros(i.size, bool),
    )


def predicted_asymmetry(p: Packing) -> float:
    """2 mu kn sqrt(n_sliding): the sliding contacts' antisymmetric part of
    K when they share no disk and |F_n|' = kn (harmonic); else nan."""
    i, j, _ = p.contacts
    flagged = np.asarray(p.contact_sliding, bool)
    disks = np.concatenate([i[flagged], j[flagged]])
    if p.model.normal != "harmonic" or np.unique(disks).size < disks.size:
        return float("nan")
    return float(2.0 * p.model.mu * p.model.kn * np.sqrt(np.count_nonzero(flagged)))


def _pairs(p: Packing, linearization: str, max_force: float | None) -> int:
    prob = StabilityProblem.of(p, max_force=max_force, linearization=linearization)
    return int(dense_spectrum(prob).pairs.size)


def cap_cause_at(p: Packing, pairs: int, max_force: float | None) -> tuple:
    """One strain's row of CapCause for the abrupt-law packing `p` with
    `pairs` complex pairs under the exact K; max_force: the census's (None:
    p's own)."""
    q = elastic_side(p)
    mf = p.max_force() if max_force is None else max_force
    k, kq = p.stiffness_matrix(), q.stiffness_matrix()
    counts = (_pairs(q, "exact", mf), _pairs(p, "paper", mf), _pairs(q, "paper", mf)) if pairs else (NOT_COUNTED,) * 3
    asym = (antisymmetric_norm(k - kq), antisymmetric_norm(k - p.stiffness_matrix(linearization="paper")))
    return (int(np.count_nonzero(p.contact_sliding)), *counts, *asym, predicted_asymmetry(p))


def cap_cause(rows: list) -> CapCause:
    """The CapCause of a scan from its rows (cap_cause_at, one per strain)."""
    cols = list(zip(*rows)) if rows else [()] * 7
    ints = [np.array(c, dtype=np.int64) for c in cols[:4]]
    floats = [np.array(c, dtype=float) for c in cols[4:]]
    return CapCause(*ints, *floats)
