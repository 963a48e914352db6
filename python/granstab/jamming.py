"""Newton minimization of the frictionless energy: the finisher of a packing's
preparation (docs/preparation.md).

Without friction the forces derive from the energy of the normal springs
(Packing.potential_energy) and K is its Hessian, symmetric to rounding. On
the rigid backbone (particles with at least 3 contacts among themselves,
found by pruning the others repeatedly), with one particle pinned to remove
the two translations, K is positive definite at a stable minimum, and a
Newton step is a sparse Cholesky solve (granstab._core.sparse_cholesky,
faer, AMD order), backtracked until it lowers the energy (Armijo; where the
energy's change falls below its rounding, until it lowers |f|) without
raising max|f| more than FORCE_GROWTH times. Where K is not positive
definite (a saddle, or a state not yet in the basin of a minimum), or the
step must be cut more than MAX_HALVINGS times, no step is taken: the caller
goes back to FIRE (granstab.prepare), the faster method there. Rattlers
(the pruned particles) have no stable Hessian of their own; between Newton
steps each moves by a Newton step of its own contacts (the positive part of
its 2 x 2 block), which empties its overlaps geometrically. The result is
checked: max|f| < tol and an unshifted Cholesky of the backbone's K that
succeeds (a true minimum, not a saddle).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _core
from ._arrays import count, real_number
from .errors import InvalidInput
from .packing import PAPER_TOL

if TYPE_CHECKING:  # scipy is not imported for the command line's parser (prepare is)
    import scipy.sparse as sp

MIN_CONTACTS = 3
"""Contacts a disk needs within the backbone (d + 1 in d = 2 dimensions)."""
MAX_HALVINGS = 4
"""Halvings of a Newton step before the line search gives up: a step that
needs more is no longer in Newton's region of convergence (FIRE takes over)."""
FORCE_GROWTH = 3.0
"""A step that raises max|f| more than this factor has left the region where
Newton converges (it heads for another basin or a saddle): it is cut."""
ENERGY_RESOLUTION = 1e-10
"""Below this fraction of the energy, a predicted decrease is rounding noise."""
RATTLER_SWEEPS = 30
"""Rattler steps between two Newton steps, at most."""


@dataclass(frozen=True)
class JammingReport:
    converged: bool
    iterations: int  # Newton steps taken
    factorizations: int  # Cholesky factorizations, the final check included
    backbone: int  # particles of the final backbone
    positive_definite: bool  # the final backbone's K factors without a shift
    max_force: float
    history: tuple  # max|f| after each Newton step
    seconds: float
    reason: str


def backbone(packing) -> np.ndarray:
    """Mask of the particles with at least MIN_CONTACTS contacts among
    themselves, the others pruned repeatedly (a pruned disk may leave a
    neighbour short of contacts)."""
    i, j, _ = packing.contacts
    n = packing.n
    alive = np.ones(n, dtype=bool)
    while True:
        kept = alive[i] & alive[j]
        z = np.bincount(i[kept], minlength=n) + np.bincount(j[kept], minlength=n)
        short = alive & (z < MIN_CONTACTS)
        if not short.any():
            return alive
        alive &= ~short


def reduced_hessian(packing, alive: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """The frictionless K on the (x, y) of the backbone `alive`, its first
    particle pinned (the translations removed), and the DOF indices (3 i + a)."""
    idx = np.flatnonzero(alive)
    dofs = np.column_stack([3 * idx, 3 * idx + 1]).ravel()[2:]
    k = packing.stiffness_matrix().tocsr()
    h = k[dofs][:, dofs].tocsr()
    h.sum_duplicates()
    h.sort_indices()
    return h, dofs


def cholesky(h: sp.csr_matrix):
    """Cholesky factors of h (granstab._core.SparseCholesky), or None when h
    is not positive definite."""
    return _core.sparse_cholesky(
        np.ascontiguousarray(h.data, dtype=np.float64),
        np.ascontiguousarray(h.indices, dtype=np.int64),
        np.ascontiguousarray(h.indptr, dtype=np.int64),
        h.shape[0],
    )


def check_minimum(packing, tol: float) -> str:
    """Whether the frictionless `packing` is a true minimum of its energy
    with max|f| < tol: "" if it is, else what fails. Its backbone (the
    disks left with >= MIN_CONTACTS contacts among themselves) must exist
    and its K, the translations removed, be positive definite (an
    unshifted Cholesky factors it); the rattlers are out of that problem
    and, with max|f| < tol, carry no force."""
    if packing.max_force() >= tol:
        return f"max|f| = {packing.max_force():.2e} is not below tol = {tol:.1e}"
    h, _ = reduced_hessian(packing, backbone(packing))
    if h.shape[0] == 0:
        return "no backbone: the packing is not jammed"
    if cholesky(h) is None:
        return "a saddle: K of the backbone is not positive definite"
    return ""


def _rattler_step(packing, rattlers: np.ndarray) -> np.ndarray:
    """Each rattler's Newton step on its own contacts, the others held: the
    positive part of its 2 x 2 block of K, and no longer than its largest
    overlap (it never needs to move further to leave its contacts)."""
    f = packing.forces()[rattlers, :2]
    k = packing.stiffness_matrix().tocsr()
    rows = k[np.column_stack([3 * rattlers, 3 * rattlers + 1]).ravel()].tocoo()
    own = rows.col // 3 == rattlers[rows.row // 2]
    b = np.zeros((rattlers.size, 2, 2))
    b[rows.row[own] // 2, rows.row[own] % 2, rows.col[own] % 3] = rows.data[own]
    w, v = np.linalg.eigh(b)
    inv = np.where(w > 1e-12 * np.abs(w).max(axis=1, keepdims=True), 1.0 / np.where(w > 0, w, 1.0), 0.0)
    step = np.einsum("kab,kb,kcb,kc->ka", v, inv, v, f)
    table = packing.contact_table()
    reach = np.zeros(packing.n)
    np.maximum.at(reach, table.i, table.delta)
    np.maximum.at(reach, table.j, table.delta)
    length = np.linalg.norm(step, axis=1)
    limit = reach[rattlers]
    too_long = length > limit
    step[too_long] *= (limit[too_long] / length[too_long])[:, None]
    dq = np.zeros((packing.n, 3))
    dq[rattlers, :2] = step
    return dq


def _relax_rattlers(packing, alive: np.ndarray, tol: float) -> None:
    """Rattler steps until every rattler's force is below tol (or
    RATTLER_SWEEPS), each halved until it does not raise the energy."""
    rattlers = np.flatnonzero(~alive)
    for _ in range(RATTLER_SWEEPS):
        if rattlers.size == 0 or np.linalg.norm(packing.forces()[rattlers], axis=1).max() < tol:
            return
        dq = _rattler_step(packing, rattlers)
        energy = packing.potential_energy()
        for _ in range(30):
            trial = packing.copy()
            trial.displace(dq)
            if trial.potential_energy() <= energy:
                break
            dq *= 0.5
        packing.displace(dq)


class _Minimizer:
    """One minimize_energy: the counters and the history."""

    def __init__(self, packing):
        self.packing = packing
        self.factorizations = 0
        self.history: list[float] = []

    def step(self, alive: np.ndarray) -> str:
        """One Newton step on the backbone, backtracked (module docstring);
        "" or why none was taken."""
        p = self.packing
        h, dofs = reduced_hessian(p, alive)
        if h.shape[0] == 0:
            return "no backbone: the packing is not jammed"
        llt = cholesky(h)
        self.factorizations += 1
        if llt is None:
            return "K of the backbone is not positive definite (a saddle, or not yet near a minimum)"
        f = p.forces()[:, :2]
        fb = f[alive] - f[alive].mean(axis=0)  # the rattlers' net force is no task of the backbone
        rhs = fb.ravel()[2:]
        u = llt.solve(rhs)
        dq = np.zeros(3 * p.n)
        dq[dofs] = u
        dq = dq.reshape(-1, 3)
        energy, norm0 = p.potential_energy(), float(np.linalg.norm(fb))
        slope = float(rhs @ u)  # -dE/dalpha at alpha = 0
        alpha = 1.0
        for _ in range(MAX_HALVINGS):
            trial = p.copy()
            trial.displace(alpha * dq)
            if slope > ENERGY_RESOLUTION * energy:
                accepted = trial.potential_energy() <= energy - 1e-4 * alpha * slope
            else:  # an energy change below its rounding is no evidence: |f| must fall
                ft = trial.forces()[alive, :2]
                accepted = float(np.linalg.norm(ft - ft.mean(axis=0))) < norm0
            if accepted and trial.max_force() <= FORCE_GROWTH * p.max_force():
                p.displace(alpha * dq)
                return ""
            alpha *= 0.5
        return "line search failed: no step along the Newton direction lowers the energy within FORCE_GROWTH"


def minimize_energy(packing, tol: float = PAPER_TOL, max_iter: int = 30, progress=None) -> JammingReport:
    """Bring the frictionless `packing` (in place) to a minimum of its energy
    with max|f| < tol, by Newton steps on its backbone (module docstring).
    Start close to a minimum (FIRE to 1e-6 or so). Returns a JammingReport; never raises on
    non-convergence (the caller decides), but reports why it stopped."""
    if packing.model.frictional:
        raise InvalidInput("packing: the energy minimization needs a frictionless model (mu = 0)")
    tol = real_number("tol", tol, positive=True)
    max_iter = count("max_iter", max_iter)
    t0 = time.perf_counter()
    run = _Minimizer(packing)
    reason, converged = f"max_iter = {max_iter} Newton steps did not reach tol", False
    alive = backbone(packing)
    for _ in range(max_iter):
        _relax_rattlers(packing, alive, tol)
        if packing.max_force() < tol:
            reason, converged = "converged", True
            break
        failure = run.step(alive)
        if failure:
            reason = failure
            break
        run.history.append(packing.max_force())
        if progress is not None:
            progress.update(1, postfix=f"Newton: max|f| = {run.history[-1]:.1e}")
        alive = backbone(packing)
    else:
        _relax_rattlers(packing, alive, tol)
        converged = packing.max_force() < tol
        reason = "converged" if converged else reason
    definite = check_minimum(packing, math.inf) == ""
    return JammingReport(
        converged=converged and definite,
        iterations=len(run.history),
        factorizations=run.factorizations + 1,
        backbone=int(backbone(packing).sum()),
        positive_definite=definite,
        max_force=packing.max_force(),
        history=tuple(run.history),
        seconds=time.perf_counter() - t0,
        reason=reason if definite else "a saddle: K of the backbone is not positive definite",
    )
