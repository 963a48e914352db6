"""Contact statistics of a packing and of the dynamics that follows a kick
(paper §VII; docs/physics.md §6): P(z), P_ij, P_i, the margins of the
linear regime. The growth fits live in granstab.growth; their names are
re-exported here for existing callers."""

from __future__ import annotations

import numpy as np

from .growth import GrowthFit, Phases, damped_growth, find_maxima, fit_growth, growth_phases, undamped_growth

__all__ = [
    "GrowthFit",
    "Phases",
    "contact_margins",
    "contact_number_distribution",
    "contact_pressures",
    "damped_growth",
    "find_maxima",
    "fit_growth",
    "growth_phases",
    "particle_pressures",
    "pdf",
    "pressure_by_z",
    "undamped_growth",
]


# ------------------------------------------------------- contact statistics
def contact_number_distribution(packing_or_z):
    """P(z_i): (z values 0..max, fraction of particles with that many
    contacts), rattlers (z = 0) included."""
    z = packing_or_z.contact_numbers() if hasattr(packing_or_z, "contact_numbers") else np.asarray(packing_or_z)
    z = np.asarray(z).astype(np.int64)
    counts = np.bincount(z)
    return np.arange(counts.size), counts / z.size


def contact_margins(packing) -> dict:
    """How far the contacts are from a change of the force law, the bounds
    of the linear regime of a kick: min_overlap, the smallest delta (a
    contact breaks when the relative normal displacement reaches it);
    min_slip, the smallest (1 - s) t* = t* - |tau| over the contacts below
    the Coulomb threshold (the tangential displacement that brings one to
    it; the smooth law is strongly nonlinear there, dF_t/dtau -> 0); the
    contacts (indices into contact_table) where they occur; max_s, the
    largest s = |tau| / t* below the threshold; sliding, the number at it.
    A kick whose motion reaches these displacements leaves the linear regime
    early, whatever M(t) is."""
    c = packing.contact_table()
    out = {
        "contacts": int(c["i"].size),
        "sliding": int(np.count_nonzero(c["sliding"])),
        "min_overlap": float("nan"),
        "min_overlap_contact": -1,
        "min_slip": float("nan"),
        "min_slip_contact": -1,
        "max_s": float("nan"),
    }
    if c["i"].size == 0:
        return out
    k = int(np.argmin(c["delta"]))
    out.update(min_overlap=float(c["delta"][k]), min_overlap_contact=k)
    below = np.flatnonzero(~np.asarray(c["sliding"], bool) & (c["tstar"] > 0))
    if below.size:
        margin = c["tstar"][below] - np.abs(c["tau"][below])
        j = int(np.argmin(margin))
        out.update(
            min_slip=float(margin[j]),
            min_slip_contact=int(below[j]),
            max_s=float(np.max(np.abs(c["tau"][below]) / c["tstar"][below])),
        )
    return out


def contact_pressures(packing) -> np.ndarray:
    """P_ij = r_ij . F_ij for every contact (packing.contact_table order),
    F_ij the force on i from j and r_ij = r_i - r_j (minimum image). The
    tangential force is orthogonal to r_ij, so P_ij = |r_ij| fn with
    |r_ij| = sigma_i + sigma_j - delta: positive for a repulsive contact.
    Each contact appears twice in the pressure's double sum
    P = (1 / 4L^2) sum_i sum_j r_ij . F_ij (r_ji . F_ji = r_ij . F_ij), so
    sum over contacts of P_ij = 2 L^2 P."""
    c = packing.contact_table()
    r = packing.radii
    return (r[c["i"]] + r[c["j"]] - c["delta"]) * c["fn"]


def particle_pressures(packing) -> np.ndarray:
    """P_i = (1 / 4L^2) sum_j P_ij from contact_pressures (equals
    packing.particle_pressure())."""
    c = packing.contact_table()
    pij = contact_pressures(packing)
    n = packing.n
    return (np.bincount(c["i"], pij, minlength=n) + np.bincount(c["j"], pij, minlength=n)) / (4 * packing.box_side**2)


def pressure_by_z(packing):
    """Mean particle pressure P_i over the particles with z contacts:
    (z values present, mean P_i, number of particles)."""
    z = np.asarray(packing.contact_numbers()).astype(np.int64)
    pi = packing.particle_pressure()
    zs = np.unique(z)
    means = np.array([pi[z == k].mean() for k in zs])
    counts = np.array([np.count_nonzero(z == k) for k in zs])
    return zs, means, counts


def pdf(values, bins=50, log: bool = False, range=None):
    """Histogram normalized as a density: (bin centres, density). log=True
    uses logarithmic bins (positive values only), as for the tail of P_ij."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if log:
        v = v[v > 0]
        if v.size == 0:
            return np.zeros(0), np.zeros(0)
        lo, hi = (v.min(), v.max()) if range is None else range
        edges = np.geomspace(lo, hi * (1 + 1e-12), int(bins) + 1)
        h, e = np.histogram(v, bins=edges, density=True)
        return np.sqrt(e[:-1] * e[1:]), h
    h, e = np.histogram(v, bins=bins, density=True, range=range)
    return 0.5 * (e[:-1] + e[1:]), h
