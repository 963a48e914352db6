"""Bracketing of the birth or death of a complex pair inside one AQS step
(paper §III.C, §V.B).

From the saved state before the step, the strain where the pair appears or
disappears is located by probes, each one AQS sub-step from a relaxed state
at a lower strain, followed by the pair's two eigenvalues (`probe`). The
probes on both sides of gamma_c sample |lambda_1 - lambda_2|, to which the
square-root law is fitted (`summarize_event`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .newton import mass_diagonal
from .spectrum import dynamical_norm1 as _norm1, force_scale as _force_scale
from .tracking import fit_square_root, pair_overlap

@dataclass
class Probe:
    gamma: float
    complex_: bool
    lam: complex       # the pair's eigenvalue (complex side) or the midpoint (real side)
    delta: float       # |lambda_1 - lambda_2|: 2 Im lambda, or the real splitting


def _probe_eigs(p, lam_ref: complex, u_ref: np.ndarray, thr: float):
    """Fallback probe: the eigenvalues of D nearest Re lam_ref by ARPACK
    shift-invert; the pair is the complex one that overlaps u_ref best."""
    from . import spectrum as spec
    k = p.stiffness_matrix()
    lam, vec, _ = spec.eigs_near(k, mass_diagonal(p), lam_ref.real, min(8, k.shape[0] - 2))
    best, score = None, 0.0
    for a in range(lam.size):
        if lam[a].imag > thr:
            s_ = pair_overlap(u_ref, vec[:, a])
            if s_ > score:
                best, score = a, s_
    if best is not None and score > 0.3:
        return Probe(p.gamma, True, complex(lam[best]), 2.0 * lam[best].imag), vec[:, best]
    real = lam[np.abs(lam.imag) <= thr].real
    if real.size < 2:
        return Probe(p.gamma, False, complex(lam_ref.real), float("nan")), u_ref
    two = real[np.argsort(np.abs(real - lam_ref.real))[:2]]
    return Probe(p.gamma, False, complex(two.mean()), float(abs(two[0] - two[1]))), u_ref


def _probe(p, lam_ref: complex, basis: np.ndarray, iterations: int = 8, tol: float = 1e-10):
    """Is the pair complex at this state? The pair spans a two-dimensional
    invariant subspace of D on both sides of gamma_c (a complex pair's Re u,
    Im u; the two colliding real modes), well conditioned even where the
    eigenvectors themselves are not. Subspace iteration with (D - sigma)^-1,
    sigma = Re lam_ref, from the previous probe's subspace converges in a few
    solves of one real LU (the pair is much nearer sigma than any other
    eigenvalue), and the 2 x 2 Rayleigh-Ritz matrix gives both eigenvalues of
    the pair. Falls back to ARPACK (_probe_eigs) if the subspace does not
    converge. Returns (Probe, basis as a complex vector u_r + i u_i)."""
    from . import spectrum as spec
    k = p.stiffness_matrix().tocsr()
    mdiag = mass_diagonal(p)
    norm = _norm1(k, mdiag)
    thr = spec.complex_threshold(norm, p.max_force(), _force_scale(p))
    live = np.flatnonzero(np.diff(k.indptr) > 0)
    kr, m = k[live][:, live], mdiag[live]
    sigma = lam_ref.real if abs(lam_ref.real) > 1e-9 * norm else -1e-9 * norm
    b = np.column_stack([basis.real, basis.imag])[live] if np.iscomplexobj(basis) else basis[live]
    x, _ = np.linalg.qr(b)
    try:
        lu = spec.superlu((kr - sigma * sp.diags(m)).tocsc())
    except RuntimeError:
        return _probe_eigs(p, lam_ref, basis, thr)
    res = np.inf
    for _ in range(iterations):
        x, _ = np.linalg.qr(lu.solve(m[:, None] * x))
        dx = (kr @ x) / m[:, None]
        h = x.T @ dx
        res = np.linalg.norm(dx - x @ h) / max(np.linalg.norm(h), 1e-300)
        if res < tol:
            break
    if not res < 1e-7:
        return _probe_eigs(p, lam_ref, basis, thr)
    mu = np.linalg.eigvals(h)
    full = np.zeros((k.shape[0], 2))
    full[live] = x
    u = full[:, 0] + 1j * full[:, 1]
    if abs(mu[0].imag) > thr:
        top = mu[0] if mu[0].imag > 0 else mu[1]
        return Probe(p.gamma, True, complex(top), float(2.0 * abs(top.imag))), u
    return Probe(p.gamma, False, complex(mu.real.mean()), float(abs(mu[0].real - mu[1].real))), u


def bisect_event(lo: float, hi: float, left, evaluate, birth: bool, precision: float):
    """Bisect (lo, hi] for the strain where a pair appears (birth) or
    disappears (death). evaluate(left, gamma) -> (Probe, vector, state) probes
    the system at gamma starting from the state `left` at the bracket's lower
    end (an AQS sub-step for a packing). Returns (lo, hi, probes, state at hi)."""
    probes, state_hi = [], None
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        pr, vec, state = evaluate(left, mid)
        probes.append(pr)
        if pr.complex_ == birth:          # the event is at or before mid
            hi, state_hi = mid, state
        else:
            lo, left = mid, state
    return lo, hi, probes, (state_hi if state_hi is not None else left)


class SubStepTree:
    """Relaxed states at the dyadic strains of one AQS step, each reached by
    one sub-step from the state at the lower end of its dyadic interval. Every
    event of the step bisects on this same tree, so their probes share the
    relaxations (a state is a deterministic function of its parent)."""

    def __init__(self, before, relax, max_particles: float = 2e8):
        self.relax = relax
        self.states = {before.gamma: before}
        self.capacity = max(1, int(max_particles // before.n))

    def at(self, left, gamma):
        q = self.states.get(gamma)
        if q is None:
            q = left.copy()
            q.shear(gamma - left.gamma)
            self.relax(q)
            if len(self.states) < self.capacity:
                self.states[gamma] = q
        return q


def bracket_event(before, gamma_after: float, precision: float, relax, lam_ref: complex, u_ref, birth: bool,
                  tree: SubStepTree | None = None):
    """bisect_event for a packing: each probe is one AQS sub-step from the
    bracket's lower end, relaxed (shared through `tree`), then the pair's two
    eigenvalues by subspace iteration from the previous probe's subspace."""
    tree = SubStepTree(before, relax) if tree is None else tree
    ref = {"lam": complex(lam_ref), "u": u_ref}

    def evaluate(left, gamma):
        q = tree.at(left, gamma)
        pr, u = _probe(q, ref["lam"], ref["u"])
        ref["lam"], ref["u"] = pr.lam, u
        return pr, u, q

    return bisect_event(before.gamma, gamma_after, before, evaluate, birth, precision)


EVENT_BIRTH, EVENT_DEATH = 0, 1


def summarize_event(kind: int, track_id: int, step: int, lo: float, hi: float, probes: list, g_step: tuple):
    """One row of the events table, with square-root fits on both sides."""
    gc = 0.5 * (lo + hi)
    g = np.array([pr.gamma for pr in probes])
    d = np.array([pr.delta for pr in probes])
    c = np.array([pr.complex_ for pr in probes], bool)
    fits = {}
    for side, mask in (("complex", c), ("real", ~c)):
        fits[side] = fit_square_root(g[mask], d[mask], gc, min_distance=2.0 * (hi - lo))
    cplx = [pr for pr in probes if pr.complex_]
    nearest = min(cplx, key=lambda pr: abs(pr.gamma - gc)) if cplx else None
    row = {
        "kind": kind, "track": track_id, "step": step, "gamma_step_lo": g_step[0], "gamma_step_hi": g_step[1],
        "gamma_lo": lo, "gamma_hi": hi, "gamma_c": gc,
        "lam_c": complex(nearest.lam.real) if nearest else complex("nan"),
        "probes": len(probes),
    }
    for side in ("complex", "real"):
        f = fits[side]
        nan = float("nan")
        row[f"x_{side}"] = f.exponent if f else nan
        row[f"x_{side}_err"] = f.exponent_err if f else nan
        row[f"gamma_c_fit_{side}"] = f.gamma_c if f else nan
        row[f"gamma_c_fit_{side}_err"] = f.gamma_c_err if f else nan
    return row
