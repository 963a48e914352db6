"""How long the motion after a kick along a complex pair stays linear."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._arrays import real_number
from ..errors import InvalidInput
from ..packing import ContactTable, Packing
from .modes import KICK_NORMS, kick_direction


@dataclass(frozen=True)
class LinearHorizon:
    """How long a kick along a pair stays linear (linear_horizon).
    t: time at which the first contact's overlap or slip margin has changed
      by `fraction` of itself, by the bound below (inf if none can);
    M: the estimate of M(t) there (mean over the pair's plane);
    contact: its index in contact_table; kind: "overlap" or "slip";
    rate: the bound's growth rate omega_i; scale: the displacement
      amplitude R(0) = |c'(0)| / |omega| of the kick in the pair's plane;
    ratios: per contact, the change of (overlap / delta, slip / margin) per
      unit R, the larger of the two (overlap only for sliding contacts,
      which sit at the Coulomb threshold, a non-smooth point of the history
      rule, from the start);
    sliding: how many of those there are."""

    t: float
    M: float
    contact: int
    kind: str
    rate: float
    scale: float
    ratios: np.ndarray
    sliding: int


def _contact_normals(packing: Packing, c: ContactTable) -> np.ndarray:
    """Unit normals n (from j to i) of the contacts, nearest image (docs/physics.md §2)."""
    x = packing.positions
    d = packing.cell.min_image(x[c.i] - x[c.j])
    return d / np.linalg.norm(d, axis=1)[:, None]


def linear_horizon(
    packing: Packing, lam, u, amplitude: float, direction=None, norm: str = "max", fraction: float = 0.1
) -> LinearHorizon:
    """When the motion of a kick along the pair (lam, u) leaves the linear
    regime: the first time a contact's overlap delta or slip margin
    t* - |tau| (analysis.contact_margins) changes by `fraction` of itself.

    In the linear regime the displacement stays in the pair's plane,
    q(t) = a(t) u_r + b(t) u_i, with |(a, b)| <= R(0) e^{omega_i t} and
    R(0) = |c'(0)| / |sqrt(lambda)| (c'(0): the kick's coordinates in the
    plane; from q(0) = 0, c(t) = sin(sqrt(B) t) sqrt(B)^-1 c'(0)). A contact's
    overlap and tangential displacement are linear in q, so each changes by at
    most R(t) sqrt(X_r^2 + X_i^2), X_r, X_i their changes along u_r, u_i.
    This bound is what it returns; the actual changes are smaller by a
    factor of order one. direction defaults to kick_direction(packing, lam,
    u); amplitude and norm as in kick(). u is used as given (any scaling:
    the bound does not depend on it)."""
    amplitude = real_number("amplitude", amplitude, positive=True)
    fraction = real_number("fraction", fraction, positive=True)
    lam = complex(lam)
    u = np.asarray(u, dtype=complex).ravel()
    if lam.imag < 0:
        lam, u = lam.conjugate(), np.conj(u)
    n = packing.n
    if u.size != 3 * n:
        raise InvalidInput(f"u: expected an eigenvector of length {3 * n}, got {u.size}")
    w = kick_direction(packing, lam, u) if direction is None else np.asarray(direction, float).ravel()
    if w.size != 3 * n:
        raise InvalidInput(f"direction: expected {3 * n} components, got {w.size}")
    if norm not in KICK_NORMS:
        raise InvalidInput(f"norm: expected one of {KICK_NORMS}, got {norm!r}")
    v = amplitude * w / (np.abs(w).max() if norm == "max" else np.linalg.norm(w))
    basis = np.column_stack([u.real, u.imag])
    coef = np.linalg.lstsq(basis, v, rcond=None)[0]
    omega = np.sqrt(lam)
    scale = float(np.linalg.norm(coef) / abs(omega))
    c = packing.contact_table()
    nvec = _contact_normals(packing, c)
    evec = np.column_stack([-nvec[:, 1], nvec[:, 0]])

    def changes(q):
        q = q.reshape(n, 3)
        dr = q[c["i"], :2] - q[c["j"], :2]
        return -np.sum(nvec * dr, axis=1), np.sum(evec * dr, axis=1) - (q[c["i"], 2] + q[c["j"], 2])

    dn_r, dt_r = changes(u.real)
    dn_i, dt_i = changes(u.imag)
    sliding = np.asarray(c["sliding"], bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        r_overlap = np.hypot(dn_r, dn_i) / c["delta"]
        margin = c["tstar"] - np.abs(c["tau"])
        r_slip = np.where(sliding | (margin <= 0), np.nan, np.hypot(dt_r, dt_i) / margin)
    ratios = np.fmax(r_overlap, r_slip)
    if ratios.size == 0 or np.all(np.isnan(ratios)):
        return LinearHorizon(float("inf"), float("inf"), -1, "", float(omega.imag), scale, ratios, int(sliding.sum()))
    k = int(np.nanargmax(ratios))
    kind = "overlap" if r_overlap[k] >= np.nan_to_num(r_slip[k], nan=-1.0) else "slip"
    t = float(np.log(fraction / (ratios[k] * scale)) / omega.imag) if omega.imag > 0 else float("inf")
    t = max(t, 0.0)
    trans = basis.reshape(n, 3, 2)[:, :2, :]
    m_unit = float(np.sum(trans**2) / 2 / n)
    M = (scale * np.exp(omega.imag * t)) ** 2 * m_unit if np.isfinite(t) else float("inf")
    return LinearHorizon(t, float(M), k, kind, float(omega.imag), scale, ratios, int(sliding.sum()))
