"""Kicks along complex modes of D and the dynamics that follows (paper §VI,
§VII; docs/physics.md §5, §6).

The kick (docs/physics.md §6). For a complex pair lambda = lr +- i li of D = M^-1 K with
right eigenvector u = u_r + i u_i of the member with li > 0,

    D [u_r u_i] = [u_r u_i] [[lr, li], [-li, lr]],

so the plane span(u_r, u_i) is invariant and D acts on it as a
rotation-scaling. The kick sets the generalized velocities q' = (v_x, v_y,
sigma omega) along

    w = (lr - li) u_r + (lr + li) u_i

(granstab's default; the paper's sum of the columns of [u_r u_i] B,
(lr + li) u_r + (lr - li) u_i = D (u_r + u_i), lies in the same plane).
Any velocity in the plane excites the growing mode: started from q = 0 the
plane's motion is c(t) = sin(sqrt(B) t) sqrt(B)^-1 c'(0), a growing and a
decaying spiral of equal weight, so the growth shows after a transient of a
few 1/omega_i. Because u is only defined up to a complex factor, the formula
needs a fixed normalization: `canonical_eigenvector` scales u to unit 2-norm
(sum |u_j|^2 = 1, docs/physics.md §6) and turns its phase so that u^T u (no conjugate) is
real and >= 0, i.e. u_r is orthogonal to u_i and |u_r| >= |u_i|, with the
largest |component| of u_r positive.

`follow` runs Newtonian or damped dynamics in chunks of `Packing.run` and
records the observables of docs/physics.md §6 in a `Trajectory`, which saves to and
loads from HDF5.
"""

from __future__ import annotations

import math
import numbers
import time as _time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ._arrays import count, float_array, real_number
from .errors import SimulationError
from .packing import Packing
from .progress import progress_bar
from .spectrum import census

__all__ = [
    "LinearHorizon",
    "Trajectory",
    "canonical_eigenvector",
    "dominant_pair",
    "follow",
    "kick",
    "kick_direction",
    "linear_horizon",
    "spectrum_dense",
    "spectrum_near",
]


# ------------------------------------------------------------------ modes
def _dense_d(d_or_packing) -> np.ndarray:
    if isinstance(d_or_packing, Packing):
        return d_or_packing.dynamical_matrix().toarray()
    if sp.issparse(d_or_packing):
        return d_or_packing.toarray()
    d = np.asarray(d_or_packing, dtype=float)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise ValueError(f"D_or_packing: expected a square matrix or a Packing, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("D_or_packing: matrix entries must be finite")
    return d


def canonical_eigenvector(u) -> np.ndarray:
    """u scaled to unit 2-norm with the phase that makes u^T u real and >= 0
    (Re u orthogonal to Im u, |Re u| >= |Im u|) and the largest |component| of
    Re u positive. Unique for a simple eigenvalue (unless u^T u = 0, where any
    phase is as good and the one given is kept)."""
    u = np.asarray(u, dtype=complex).ravel()
    nrm = np.linalg.norm(u)
    if not np.isfinite(nrm) or nrm == 0:
        raise ValueError("u: eigenvector must be finite and non-zero")
    u = u / nrm
    s = np.sum(u * u)
    if abs(s) > 1e-14:
        u = u * np.exp(-0.5j * np.angle(s))
    k = int(np.argmax(np.abs(u.real)))
    if u.real[k] < 0:
        u = -u
    return u


def _all_eigenpairs(d_or_packing):
    """Every eigenvalue of D (sorted by Re, then Im), its unit right vectors and
    the complex-pair threshold, by granstab.census (dense LAPACK)."""
    if isinstance(d_or_packing, Packing):
        source = d_or_packing
    else:
        d = _dense_d(d_or_packing)
        source = (d, np.ones(d.shape[0]))  # D itself: M = 1
    c = census(source, method="dense", vectors="all")
    return c.eigenvalues, c.vectors, c.threshold


def dominant_pair(d_or_packing, threshold: float | None = None):
    """The complex pair of D with the largest omega_i = Im sqrt(lambda), by
    dense eigendecomposition: (lambda with Im > 0, canonical eigenvector u).
    Eigenvalues with |Im lambda| <= threshold (default: the census's
    complex-pair threshold of the state) count as real. ValueError if D has no complex pair."""
    lam, vecs, thr = _all_eigenpairs(d_or_packing)
    thr = thr if threshold is None else real_number("threshold", threshold)
    cand = np.flatnonzero(lam.imag > thr)
    if cand.size == 0:
        raise ValueError(f"D_or_packing: D has no complex pair (|Im lambda| <= {thr:.3g} for all eigenvalues)")
    growth = np.sqrt(lam[cand].astype(complex)).imag
    k = cand[int(np.argmax(np.abs(growth)))]
    return complex(lam[k]), canonical_eigenvector(vecs[:, k])


def kick_direction(
    d_or_packing,
    lam=None,
    u=None,
    *,
    mode: str | int | np.ndarray = "pair",
    seed: int | None = None,
    canonical: bool = True,
) -> np.ndarray:
    """A real unit-2-norm direction of the 3N generalized velocities
    (particle order, DOF 3 i + a).

    mode "pair" (default): the kick of docs/physics.md §6, (lr - li) u_r + (lr + li) u_i,
      from `lam` and its complex eigenvector `u` (given a member with
      Im lam < 0, its conjugate pair is used); if both are None, the pair of D
      with the largest omega_i (dominant_pair). With canonical=True (default)
      u is first brought to canonical_eigenvector's normalization; with
      canonical=False it is used as given (the direction depends on u's phase).
    mode "random": a normally distributed direction from `seed`, with the mean
      translation removed (mass-weighted when a Packing is given) so that the
      kick carries no momentum.
    mode k (int): the real eigenvector of D with the k-th smallest eigenvalue
      (ValueError if that eigenvalue is complex).
    mode an array of 3N reals: that vector, normalized.
    """
    if isinstance(mode, str) and mode == "random":
        if isinstance(d_or_packing, Packing):
            n3 = 3 * d_or_packing.n
            masses = d_or_packing.masses
        else:
            n3 = _shape_of(d_or_packing)
            masses = np.ones(n3 // 3) if n3 % 3 == 0 else None
        rng = np.random.default_rng(seed)
        w = rng.standard_normal(n3)
        if masses is not None:
            q = w.reshape(-1, 3)
            q[:, :2] -= (masses[:, None] * q[:, :2]).sum(0) / masses.sum()
        return w / np.linalg.norm(w)
    if isinstance(mode, np.ndarray) or (not isinstance(mode, (str, numbers.Integral)) and mode is not None):
        w = float_array("mode", mode, (None,))
        n3 = 3 * d_or_packing.n if isinstance(d_or_packing, Packing) else _shape_of(d_or_packing)
        if w.size != n3:
            raise ValueError(f"mode: expected a vector of length {n3}, got {w.size}")
        nrm = np.linalg.norm(w)
        if nrm == 0:
            raise ValueError("mode: the direction must be non-zero")
        return w / nrm
    if isinstance(mode, numbers.Integral) and not isinstance(mode, bool):
        lam_all, vecs, thr = _all_eigenpairs(d_or_packing)
        order = np.argsort(lam_all.real, kind="stable")
        if not 0 <= mode < order.size:
            raise ValueError(f"mode: index {mode} outside 0..{order.size - 1}")
        k = order[mode]
        if abs(lam_all[k].imag) > thr:
            raise ValueError(f"mode: eigenvalue {mode} ({lam_all[k]:.6g}) is complex; use mode='pair'")
        w = vecs[:, k].real
        w = w / np.linalg.norm(w)
        i = int(np.argmax(np.abs(w)))
        return w if w[i] > 0 else -w
    if mode != "pair":
        raise ValueError(f"mode: expected 'pair', 'random', an eigenvalue index or a vector, got {mode!r}")
    if lam is None and u is None:
        lam, u = dominant_pair(d_or_packing)
    elif lam is None or u is None:
        raise ValueError("lam, u: give both (a complex eigenvalue and its eigenvector) or neither")
    lam = complex(lam)
    if not (math.isfinite(lam.real) and math.isfinite(lam.imag)):
        raise ValueError(f"lam: must be finite, got {lam}")
    u = np.asarray(u, dtype=complex).ravel()
    if d_or_packing is not None:
        n3 = 3 * d_or_packing.n if isinstance(d_or_packing, Packing) else _shape_of(d_or_packing)
        if u.size != n3:
            raise ValueError(f"u: expected an eigenvector of length {n3}, got {u.size}")
    if lam.imag < 0:
        lam, u = lam.conjugate(), np.conj(u)
    if lam.imag == 0:
        raise ValueError(f"lam: not a complex eigenvalue ({lam}); use mode=<index> for a real mode")
    if canonical:
        u = canonical_eigenvector(u)
    lr, li = lam.real, lam.imag
    w = (lr - li) * u.real + (lr + li) * u.imag
    nrm = np.linalg.norm(w)
    if nrm == 0 or not np.isfinite(nrm):
        raise ValueError("u: the kick direction vanishes (u_r = u_i = 0?)")
    return w / nrm


def _shape_of(d) -> int:
    if d is None:
        raise ValueError("D_or_packing: needed to know the number of degrees of freedom")
    shape = d.shape if hasattr(d, "shape") else np.shape(d)
    if len(shape) != 2 or shape[0] != shape[1]:
        raise ValueError(f"D_or_packing: expected a square matrix or a Packing, got shape {tuple(shape)}")
    return int(shape[0])


KICK_NORMS = ("max", "l2")


def kick(packing: Packing, direction, amplitude: float, norm: str = "max", add: bool = False) -> np.ndarray:
    """Set the generalized velocities q' = (v_x, v_y, sigma omega) of `packing`
    to `amplitude` times `direction` (3N in particle order, or (N, 3)),
    scaled so that the chosen norm of q' equals amplitude:
    norm "max" (default): max over the 3N components |q'_k| = amplitude;
    norm "l2": sqrt(sum_k q'_k^2) = amplitude.
    Angular velocities are omega_i = q'_{3i+2} / sigma_i. With add=True the
    kick is added to the current velocities. Returns the (N, 3) kick."""
    if not isinstance(packing, Packing):
        raise TypeError(f"packing: expected granstab.Packing, got {type(packing).__name__}")
    n = packing.n
    w = np.asarray(direction, dtype=float) if not isinstance(direction, np.ndarray) else direction.astype(float)
    if w.shape not in ((3 * n,), (n, 3)):
        raise ValueError(f"direction: expected {3 * n} components (or shape ({n}, 3)), got shape {w.shape}")
    w = w.reshape(n, 3)
    if not np.all(np.isfinite(w)):
        raise ValueError("direction: values must be finite (found NaN or inf)")
    amplitude = real_number("amplitude", amplitude)
    if amplitude < 0:
        raise ValueError(f"amplitude: must be >= 0, got {amplitude}")
    if norm not in KICK_NORMS:
        raise ValueError(f"norm: expected one of {KICK_NORMS}, got {norm!r}")
    scale = np.abs(w).max() if norm == "max" else np.linalg.norm(w)
    if scale == 0:
        raise ValueError("direction: must be non-zero")
    v = amplitude * w / scale
    if add:
        v = v + packing.generalized_velocities()
    packing.set_velocities(v[:, :2], v[:, 2] / packing.radii)
    return v


# ------------------------------------------------------- linear horizon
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


def _contact_geometry(packing: Packing, c: dict):
    """Unit normals n (from j to i) of the contacts, minimum image (docs/physics.md §2)."""
    x = packing.positions
    L, g = packing.box, packing.gamma
    d = x[c["i"]] - x[c["j"]]
    ny = np.round(d[:, 1] / L)
    d[:, 1] -= ny * L
    d[:, 0] -= ny * g * L
    d[:, 0] -= L * np.round(d[:, 0] / L)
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
        raise ValueError(f"u: expected an eigenvector of length {3 * n}, got {u.size}")
    w = kick_direction(packing, lam, u) if direction is None else np.asarray(direction, float).ravel()
    if w.size != 3 * n:
        raise ValueError(f"direction: expected {3 * n} components, got {w.size}")
    if norm not in KICK_NORMS:
        raise ValueError(f"norm: expected one of {KICK_NORMS}, got {norm!r}")
    v = amplitude * w / (np.abs(w).max() if norm == "max" else np.linalg.norm(w))
    basis = np.column_stack([u.real, u.imag])
    coef = np.linalg.lstsq(basis, v, rcond=None)[0]
    omega = np.sqrt(lam)
    scale = float(np.linalg.norm(coef) / abs(omega))
    c = packing.contact_table()
    nvec = _contact_geometry(packing, c)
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


# ------------------------------------------------- spectra along the run
def spectrum_dense(packing: Packing) -> np.ndarray:
    """Every eigenvalue of D at the packing's current (moving, not
    equilibrium) state, dense LAPACK, sorted by real part: a `spectrum`
    callable for follow() at small N (N = 500: seconds per call)."""
    lam = census(packing, method="dense").eigenvalues
    return lam[np.argsort(lam.real, kind="stable")]


def spectrum_near(sigma: float, k: int = 8):
    """A `spectrum` callable for follow(): the k eigenvalues of D nearest
    the real shift sigma (e.g. Re lambda of the kicked pair), by sparse
    shift-invert (granstab.census), sorted by real part. A real shift finds
    both members of a pair alike."""
    sigma = real_number("sigma", sigma)
    k = count("k", k, minimum=1)

    def spectrum(packing: Packing) -> np.ndarray:
        lam = census(packing, near=sigma, k=min(k, 3 * packing.n - 8), method="shift-invert").eigenvalues
        return lam[np.argsort(lam.real, kind="stable")]

    return spectrum


# ------------------------------------------------------------- trajectory
_SERIES = (
    "t",
    "msd",
    "asd",
    "pressure",
    "shear_stress",
    "z_mean",
    "contacts",
    "sliding",
    "births",
    "breaks",
    "kinetic",
)


@dataclass
class Trajectory:
    """Records of `follow`, one row per record (t = 0 first).

    t: time; msd: M(t) = (1/N) sum |r_i(t) - r_i(0)|^2 (unwrapped positions);
    asd: A(t) = (1/N) sum (theta_i(t) - theta_i(0))^2; pressure; shear_stress
    (sigma_xy); z_mean: 2 contacts / N; contacts: number of contacts;
    sliding: contacts at the Coulomb threshold; births, breaks: contacts
    present now and absent at the previous record and vice versa (contacts
    born and broken between two records are not seen); kinetic: kinetic
    energy (translation + rotation). With follow(full_every=m > 1) the
    contact observables are NaN / -1 except every m-th record. spectrum_t, spectrum: the times and
    results of the `spectrum` callable. meta: n, dt, eta, eta_rot,
    record_steps, full_every, steps, box, gamma, model, seconds, seconds_per_unit_time,
    stopped (True when `stop` ended the run early). positions0, angles0: the
    state at t = 0.
    """

    t: np.ndarray
    msd: np.ndarray
    asd: np.ndarray
    pressure: np.ndarray
    shear_stress: np.ndarray
    z_mean: np.ndarray
    contacts: np.ndarray
    sliding: np.ndarray
    births: np.ndarray
    breaks: np.ndarray
    kinetic: np.ndarray
    spectrum_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spectrum: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    positions0: np.ndarray | None = None
    angles0: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.t.size)

    def save(self, path) -> None:
        """Write to an HDF5 file (overwritten): datasets /t, /msd, ...;
        /spectrum/<k> one dataset per spectrum result and /spectrum_t; the
        meta values as root attributes."""
        import h5py

        with h5py.File(path, "w") as f:
            f.attrs["format"] = "granstab-trajectory-1"
            for k, v in self.meta.items():
                f.attrs[k] = "" if v is None else v
            f.attrs["_none"] = [k for k, v in self.meta.items() if v is None] or [""]
            for name in _SERIES:
                f.create_dataset(name, data=np.asarray(getattr(self, name)))
            f.create_dataset("spectrum_t", data=np.asarray(self.spectrum_t, float))
            g = f.create_group("spectrum")
            for k, s in enumerate(self.spectrum):
                g.create_dataset(f"{k:08d}", data=np.asarray(s))
            if self.positions0 is not None:
                f.create_dataset("positions0", data=self.positions0)
                f.create_dataset("angles0", data=self.angles0)

    @classmethod
    def load(cls, path) -> Trajectory:
        import h5py

        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != "granstab-trajectory-1":
                raise ValueError(f"path: {path} is not a granstab trajectory file")
            none = {str(k) for k in np.atleast_1d(f.attrs["_none"])}
            meta = {}
            for k, v in f.attrs.items():
                if k in ("format", "_none"):
                    continue
                if isinstance(v, np.generic):
                    v = v.item()
                meta[k] = None if k in none else v
            series = {name: f[name][()] for name in _SERIES}
            spec = [f["spectrum"][k][()] for k in sorted(f["spectrum"].keys())]
            return cls(
                **series,
                spectrum_t=f["spectrum_t"][()],
                spectrum=spec,
                meta=meta,
                positions0=f["positions0"][()] if "positions0" in f else None,
                angles0=f["angles0"][()] if "angles0" in f else None,
            )


class _Recorder:
    """Observables of one state into preallocated arrays, with the contact
    set of the previous record (no per-record Python objects are kept, so a
    run of 1e6 records costs 1e6 x 11 x 8 bytes)."""

    INTS = ("contacts", "sliding", "births", "breaks")

    def __init__(self, p: Packing, capacity: int):
        self.p = p
        self.n = p.n
        self.x0 = p.positions.copy()
        self.a0 = p.angles.copy()
        self.keys = None
        self.size = 0
        self.cols = {name: np.zeros(capacity, dtype=np.int64 if name in self.INTS else float) for name in _SERIES}

    def record(self, t: float, full: bool = True) -> int:
        p = self.p
        dx = p.positions - self.x0
        da = p.angles - self.a0
        k = self.size
        cols = self.cols
        cols["t"][k] = t
        cols["msd"][k] = np.einsum("ij,ij->", dx, dx) / self.n
        cols["asd"][k] = da @ da / self.n
        cols["kinetic"][k] = p.kinetic_energy()
        if full:
            s = p.stress()
            c = p.contact_table()
            keys = c["i"].astype(np.int64) * self.n + c["j"].astype(np.int64)
            if self.keys is None or np.array_equal(keys, self.keys):
                born = broken = 0
            else:
                born = int(np.count_nonzero(~np.isin(keys, self.keys, assume_unique=True)))
                broken = int(np.count_nonzero(~np.isin(self.keys, keys, assume_unique=True)))
            self.keys = keys
            cols["pressure"][k] = -0.5 * (s[0, 0] + s[1, 1])
            cols["shear_stress"][k] = s[0, 1]
            cols["z_mean"][k] = 2.0 * keys.size / self.n
            cols["contacts"][k] = keys.size
            cols["sliding"][k] = np.count_nonzero(c["sliding"])
            cols["births"][k] = born
            cols["breaks"][k] = broken
        else:
            for name in ("pressure", "shear_stress", "z_mean"):
                cols[name][k] = np.nan
            for name in self.INTS:
                cols[name][k] = -1
        self.size = k + 1
        return k

    def row(self, k: int) -> dict:
        return {name: self.cols[name][k].item() for name in _SERIES}

    def arrays(self) -> dict:
        return {name: col[: self.size].copy() for name, col in self.cols.items()}


def follow(
    packing: Packing,
    time: float,
    dt: float | None = None,
    eta: float | None = None,
    eta_rot: float | None = None,
    record_every: float = 1.0,
    full_every: int = 1,
    spectrum_every: int | None = None,
    spectrum=None,
    on_frame=None,
    frame_every: int = 1,
    stop=None,
    progress=False,
) -> Trajectory:
    """Run Newtonian (eta None) or damped dynamics (-m eta v, -I eta_rot omega;
    eta_rot defaults to eta) on `packing` (changed in place) for `time` time
    units and record the observables of docs/physics.md §6 (see Trajectory).

    dt: time step (default: packing.default_dt() at the start, a fixed
      fraction 0.05 of the stability limit 2 / omega_max), kept for the run.
    record_every: time between records, rounded to a whole number k >= 1 of
      steps; each chunk is one packing.run(k), so the Python work per record
      (~80 us for N = 500, about three Verlet steps) is spread over k steps;
      the records are preallocated arrays (88 bytes per record).
    full_every: the observables that need the contacts (pressure,
      shear_stress, z_mean, contacts, sliding, births, breaks; about 3/4 of
      a record's cost) every `full_every` records only (t = 0 included);
      in between they are NaN (floats) or -1 (counts), and births/breaks
      count the changes since the previous full record. t, msd, asd and
      kinetic are recorded every time.
      The run has round(time / dt) steps; the last chunk may be shorter.
    spectrum: callable(packing) -> array, called every `spectrum_every`
      records (default 1 when spectrum is given), t = 0 included, e.g. the
      imaginary parts of the eigenvalues of D at the current state.
    on_frame: callable(packing, t), every `frame_every` records (t = 0
      included), e.g. to write extended-XYZ frames with granstab.io.
    stop: callable(packing, row) -> bool with row the latest record (a dict
      of the Trajectory's fields); True ends the run after that record.
    progress: True (a bar on stderr: tqdm on a terminal, a line every 30 s
      otherwise) or a granstab.progress.Stages (a bar of its current stage).

    A SimulationError of the integrator (e.g. an unstable dt) is re-raised
    with the time it happened; its `trajectory` attribute holds the records
    up to then.
    """
    if not isinstance(packing, Packing):
        raise TypeError(f"packing: expected granstab.Packing, got {type(packing).__name__}")
    time = real_number("time", time, positive=True)
    dt = packing.default_dt() if dt is None else real_number("dt", dt, positive=True)
    if eta is not None:
        eta = real_number("eta", eta)
        if eta < 0:
            raise ValueError(f"eta: damping rate must be >= 0, got {eta}")
        eta_rot = eta if eta_rot is None else real_number("eta_rot", eta_rot)
        if eta_rot < 0:
            raise ValueError(f"eta_rot: damping rate must be >= 0, got {eta_rot}")
    elif eta_rot is not None:
        raise ValueError("eta_rot: only meaningful with eta (damped dynamics)")
    record_every = real_number("record_every", record_every, positive=True)
    if spectrum is not None and not callable(spectrum):
        raise TypeError("spectrum: expected a callable(packing) or None")
    if spectrum_every is not None:
        spectrum_every = count("spectrum_every", spectrum_every, minimum=1)
        if spectrum is None:
            raise ValueError("spectrum_every: given without a spectrum callable")
    elif spectrum is not None:
        spectrum_every = 1
    if on_frame is not None and not callable(on_frame):
        raise TypeError("on_frame: expected a callable(packing, t) or None")
    frame_every = count("frame_every", frame_every, minimum=1)
    full_every = count("full_every", full_every, minimum=1)
    if stop is not None and not callable(stop):
        raise TypeError("stop: expected a callable(packing, row) or None")

    total = int(round(time / dt))
    if total < 1:
        raise ValueError(f"time: {time} is shorter than one step (dt = {dt:.3g})")
    k = max(1, int(round(record_every / dt)))
    nrec = -(-total // k)

    rec = _Recorder(packing, nrec + 1)
    spec_t, spec = [], []
    bar = progress_bar(progress, nrec, "follow", unit="record")
    meta = {
        "n": packing.n,
        "dt": dt,
        "eta": eta,
        "eta_rot": eta_rot,
        "record_steps": k,
        "full_every": full_every,
        "steps": 0,
        "box": packing.box,
        "gamma": packing.gamma,
        "model": repr(packing.model),
        "time": time,
        "seconds": 0.0,
        "seconds_per_unit_time": float("nan"),
        "stopped": False,
    }

    def observe(index: int, t: float) -> bool:
        k = rec.record(t, index % full_every == 0)
        if spectrum is not None and index % spectrum_every == 0:
            spec_t.append(t)
            spec.append(np.asarray(spectrum(packing)))
        if on_frame is not None and index % frame_every == 0:
            on_frame(packing, t)
        return bool(stop(packing, rec.row(k))) if stop is not None else False

    def result(steps: int, seconds: float, stopped: bool) -> Trajectory:
        meta.update(
            steps=steps,
            seconds=seconds,
            stopped=stopped,
            seconds_per_unit_time=seconds / (steps * dt) if steps else float("nan"),
        )
        return Trajectory(
            **rec.arrays(),
            spectrum_t=np.asarray(spec_t, float),
            spectrum=spec,
            meta=dict(meta),
            positions0=rec.x0,
            angles0=rec.a0,
        )

    start = _time.perf_counter()
    done = 0
    stopped = observe(0, 0.0)
    try:
        index = 0
        while done < total and not stopped:
            m = min(k, total - done)
            try:
                packing.run(m, dt, eta, eta_rot)
            except SimulationError as exc:
                err = SimulationError(f"follow: at t = {done * dt:.6g} (within the next {m} steps): {exc}")
                err.trajectory = result(done, _time.perf_counter() - start, False)
                raise err from exc
            done += m
            index += 1
            stopped = observe(index, done * dt)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return result(done, _time.perf_counter() - start, stopped)
