"""A packing of disks in a Lees-Edwards box under one contact model: the
Python face of the Rust core (forces, history, integrators, stability matrix).

Generalized coordinates are q_i = (x_i, y_i, sigma_i theta_i) and forces
f_i = (F_x, F_y, T_i / sigma_i) (docs/physics.md §4). Matrices come in the
particle-interleaved order (3 i + a) or the paper's order (a N + i).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _core
from ._arrays import (
    choice,
    count,
    fire_params,
    float_array,
    index_array,
    optional_real,
    positive_array,
    real_number,
    renamed,
    renamed_property,
)
from .box import Box
from .errors import ConvergenceError, InvalidInput, SimulationError
from .model import Model
from .state import PackingState, image_counts, sliding_flags

if TYPE_CHECKING:
    import scipy.sparse as sp


@dataclass(frozen=True)
class RelaxResult:
    converged: bool
    iterations: int
    max_force: float
    dt: float
    method: str


RELAX_METHODS = ("fire", "damped", "newton")
STEP_RELAX_METHODS = ("tangent", *RELAX_METHODS)
"""The relaxations of an AQS step (granstab.stepping): the packing's own
methods, and "tangent" (Newton along the linear response of the state
before the step)."""
FINISH_METHODS = ("auto", "relax", "newton", "late-newton")
"""How random_packing does the last decades of a preparation: by its `relax`
itself, or by Newton steps on the frictionless energy (granstab.jamming)
from an early or a late hand-over; "auto" picks one by N
(granstab.prepare.finish_method)."""
START_METHODS = ("uniform", "compressed")
"""Where random_packing's disks start: at uniform random positions at the
packing fraction asked, or compressed to it from a relaxed dilute state."""
#: the stability matrices a packing gives: the exact derivative, the paper's Appendix
LINEARIZATIONS = ("exact", "paper")


FIRE_DEFAULTS: dict = _core.fire_defaults()
"""FIRE 2.0's parameters and their defaults, as the core defines them."""
PAPER_ETA = 2.2e-2
"""The paper's damping rate eta0 of its relaxation by damped dynamics."""
PAPER_TOL = 5e-14
"""The paper's equilibrium tolerance on max|f|: the default of every relaxation."""


DAMPED_PARAMS = ("eta", "eta_rot")
"""The parameters of relax method "damped"."""


def _damped_params(params: dict) -> dict:
    """Damped dynamics' parameters checked (those given)."""
    unknown = set(params) - set(DAMPED_PARAMS)
    if unknown:
        raise InvalidInput(f"relax: unknown damped-dynamics parameters {sorted(unknown)} (use {list(DAMPED_PARAMS)})")
    return {name: real_number(name, value, positive=True) for name, value in params.items()}


def _pre_params(pre, params: dict, newton_params) -> dict:
    """The `params` of Newton's pre-relaxation `pre` (the relax method, or
    None), checked as that method checks them; newton_params: Newton's own
    names, for the message."""
    takes = {"fire": tuple(FIRE_DEFAULTS), "damped": DAMPED_PARAMS}.get(pre, ())
    unknown = set(params) - set(takes)
    if unknown:
        raise InvalidInput(
            f"relax: unknown Newton parameters {sorted(unknown)} (Newton's own: {list(newton_params)}; "
            f"its pre-relaxation pre={pre!r} takes {list(takes)})"
        )
    return fire_params(params) if pre == "fire" else _damped_params(params)


@dataclass(frozen=True)
class ContactTable:
    """Per contact (i < j, docs/physics.md §3): the tangential history tau,
    |F_n| (fn), F_t = ft e on i (ft), the overlap delta, the Coulomb
    threshold t* of tau (tstar) and whether the contact slides. Columns are
    arrays of one length; table["fn"] reads like table.fn."""

    i: np.ndarray
    j: np.ndarray
    tau: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    delta: np.ndarray
    tstar: np.ndarray
    sliding: np.ndarray

    def __getitem__(self, column: str) -> np.ndarray:
        if column not in self.__dataclass_fields__:
            raise KeyError(column)
        return getattr(self, column)

    def __len__(self) -> int:
        return int(self.i.size)


COARSE_TOLERANCE = 1e-2
"""A tolerance above this fraction of the median contact force is warned about."""
ROUNDING_ULPS = 4.0
"""A relaxation tolerance must exceed this many ulps of the largest contact
load of a particle (Packing.force_rounding_floor)."""


class Packing:
    """Disks with positions (N, 2), radii (N,), in a periodic square box of side
    `box_side` at shear strain `gamma`, under `model` (default: the paper's).
    (`box`, the side's old name, is accepted for one version.)

    contacts: optional (i, j, tau) arrays with i < j giving the tangential
    history of overlapping pairs; every listed pair must overlap, and
    overlapping pairs not listed start with tau = 0.
    skin: Verlet skin of the contact list (None: the core's default,
    `Options::default()` in rust/core/src/system.rs); threads: worker
    threads of the force passes (results do not depend on it).
    images: optional (N, 2) integer image counts: the particles sit at
    positions + nx a1 + ny a2 (Box.unwrap), e.g. a state's wrapped positions.
    contact_sliding: optional sliding flag of each listed contact, as a
    state stores it (None: from |tau| / t*, within 4 ulps of the threshold).
    """

    def __init__(
        self,
        positions,
        radii,
        box_side=None,
        gamma=0.0,
        model: Model | None = None,
        angles=None,
        velocities=None,
        masses=None,
        contacts=None,
        angular_velocities=None,
        skin: float | None = None,
        threads: int = 1,
        images=None,
        contact_sliding=None,
        box=None,
    ):
        box_side = renamed("box_side", box_side, "box", box, "Packing")
        model = Model() if model is None else model
        if not isinstance(model, Model):
            raise InvalidInput(f"model: expected granstab.Model, got {type(model).__name__}")
        positions = float_array("positions", positions, (None, 2))
        n = positions.shape[0]
        if n == 0:
            raise InvalidInput("positions: at least one particle is needed, got shape (0, 2)")
        radii = positive_array("radii", radii, (n,))
        masses = np.ones(n) if masses is None else positive_array("masses", masses, (n,))
        angles = np.zeros(n) if angles is None else float_array("angles", angles, (n,))
        velocities = np.zeros((n, 2)) if velocities is None else float_array("velocities", velocities, (n, 2))
        omegas = (
            np.zeros(n) if angular_velocities is None else float_array("angular_velocities", angular_velocities, (n,))
        )
        box_side = real_number("box_side", box_side, positive=True)  # its size against the radii: the core's rule
        gamma = real_number("gamma", gamma)
        images = None if images is None else image_counts(images, n)
        skin = None if skin is None else real_number("skin", skin, minimum=0.0)
        threads = count("threads", threads, minimum=1)
        if contacts is None:
            ci = cj = np.zeros(0, dtype=np.int64)
            ctau = np.zeros(0)
        else:
            try:
                ci, cj, ctau = contacts
            except (TypeError, ValueError):
                raise InvalidInput(f"contacts: expected a tuple of arrays (i, j, tau), got {contacts!r:.80}") from None
            ci, cj = index_array("contacts i", ci), index_array("contacts j", cj)
            ctau = float_array("contacts tau", ctau, (None,))
            if not (ci.shape == cj.shape == ctau.shape):
                raise InvalidInput(
                    f"contacts: i, j and tau must have the same length, got {ci.size}, {cj.size}, {ctau.size}"
                )
        if contact_sliding is not None:
            contact_sliding = sliding_flags(contact_sliding, ci.size)
        self.model = model
        self._threads = threads
        self._core = _core.Core(
            model={
                "normal": model.normal,
                "tangential": model.tangential,
                "tangential_stiffness": model.tangential_stiffness,
                "mu": float(model.mu),
                "kn": float(model.kn),
                "kt": model.tangential_stiffness_constant,
                "truncate_history": model.truncate_history,
            },
            positions=positions,
            angles=angles,
            velocities=velocities,
            angular_velocities=omegas,
            radii=radii,
            masses=masses,
            inertia_factor=float(model.I0),
            box_side=box_side,
            gamma=gamma,
            contacts=(ci, cj, ctau),
            sliding=contact_sliding,
            images=images,
            skin=skin,
            threads=threads,
        )

    def __repr__(self) -> str:
        return (
            f"Packing(n={self.n}, box_side={self.box_side:.6g}, gamma={self.gamma:.6g}, contacts={self.contacts[0].size}, "
            f"max|f|={self.max_force():.2e}, model={self.model})"
        )

    # ----------------------------------------------------------------- state
    @property
    def n(self) -> int:
        return self._core.n

    @property
    def box_side(self) -> float:
        """The side L of the square cell."""
        return self._core.box_side

    box = renamed_property("Packing", "box", "box_side")

    @property
    def gamma(self) -> float:
        return self._core.gamma

    @property
    def positions(self) -> np.ndarray:
        """(N, 2), as the particles moved, continuous in time (unwrapped:
        wrapped_positions() + images . lattice, docs/physics.md §2)."""
        return self._core.positions()

    @property
    def images(self) -> np.ndarray:
        """(N, 2) int64 image counts (nx, ny) of wrapped_positions()."""
        return self._core.images()

    @property
    def skin(self) -> float:
        """Verlet skin of the contact list."""
        return self._core.skin

    @property
    def threads(self) -> int:
        """Worker threads of the force passes (results do not depend on them)."""
        return self._threads

    @property
    def angles(self) -> np.ndarray:
        return self._core.angles()

    @property
    def velocities(self) -> np.ndarray:
        return self._core.velocities()

    @property
    def angular_velocities(self) -> np.ndarray:
        return self._core.angular_velocities()

    @property
    def radii(self) -> np.ndarray:
        return self._core.radii()

    @property
    def masses(self) -> np.ndarray:
        return self._core.masses()

    def set_velocities(self, velocities, angular_velocities=None) -> None:
        v = float_array("velocities", velocities, (self.n, 2))
        w = (
            np.zeros(self.n)
            if angular_velocities is None
            else float_array("angular_velocities", angular_velocities, (self.n,))
        )
        self._core.set_velocities(v, w)

    @property
    def cell(self) -> Box:
        """The Lees-Edwards box (side, strain) as a granstab.Box."""
        return Box(self.box_side, self.gamma)

    def wrapped_positions(self) -> np.ndarray:
        """Positions in the primary cell [0, L)^2, as the core stores them
        (Box.unwrap with `images` gives `positions`)."""
        return self._core.wrapped_positions()

    def generalized_velocities(self) -> np.ndarray:
        """(N, 3) velocities of q: (v_x, v_y, sigma omega)."""
        return np.column_stack([self.velocities, self.radii * self.angular_velocities])

    def with_model(self, model: Model, keep_history: bool = False) -> Packing:
        """The same particles under another model (e.g. friction switched on):
        histories start at zero unless keep_history."""
        contacts = self.contacts if keep_history and model.frictional else None
        sliding = self.contact_sliding if contacts is not None else None
        return Packing(
            self.wrapped_positions(),
            self.radii,
            self.box_side,
            self.gamma,
            model,
            angles=self.angles,
            velocities=self.velocities,
            masses=self.masses,
            contacts=contacts,
            angular_velocities=self.angular_velocities,
            skin=self.skin,
            threads=self._threads,
            images=self.images,
            contact_sliding=sliding,
        )

    @property
    def state(self) -> PackingState:
        """Everything needed to rebuild this packing bit for bit (Packing.from_state)."""
        parts = {f.name: getattr(self, f.name) for f in dataclasses.fields(PackingState) if f.name != "positions"}
        return PackingState(positions=self.wrapped_positions(), **parts)

    @classmethod
    def from_state(cls, state: PackingState, model: Model, threads: int = 1) -> Packing:
        """The packing of `state` under `model`: its forces, and everything that
        follows from them, are those of the packing the state was taken from."""
        if not isinstance(state, PackingState):
            raise InvalidInput(f"state: expected granstab.PackingState, got {type(state).__name__}")
        fields = {f.name: getattr(state, f.name) for f in dataclasses.fields(PackingState)}
        return cls(**fields, model=model, threads=threads)  # a state's fields are Packing's arguments of that name

    def copy(self) -> Packing:
        new = Packing.__new__(Packing)
        new.model = self.model
        new._threads = self._threads
        new._core = self._core.__copy__()
        return new

    # -------------------------------------------------------------- contacts
    @property
    def contacts(self):
        """(i, j, tau) of every overlapping pair, i < j (docs/physics.md §3 sign)."""
        c = self._core.contacts()
        return c["i"], c["j"], c["tau"]

    @property
    def contact_sliding(self) -> np.ndarray:
        """The sliding flag of each pair of `contacts`, in the same order."""
        return self._core.contacts()["sliding"]

    def contact_table(self) -> ContactTable:
        """Every contact's history, forces, overlap, threshold and sliding flag."""
        c = self._core.contacts()
        return ContactTable(**{name: c[name] for name in ContactTable.__dataclass_fields__})

    # ---------------------------------------------------------------- forces
    def forces(self) -> np.ndarray:
        """(N, 3) generalized forces (F_x, F_y, T / sigma)."""
        return self._core.forces()

    def force_rounding_floor(self) -> float:
        """The max|f| below which rounding decides: ROUNDING_ULPS ulps of the
        largest sum of |contact force| on one particle (a force is a sum of
        its contacts' forces, each rounded)."""
        t = self._core.contacts()
        if t["i"].size == 0:
            return 0.0
        load = np.zeros(self.n)
        mag = np.hypot(t["fn"], t["ft"])
        np.add.at(load, t["i"], mag)
        np.add.at(load, t["j"], mag)
        return ROUNDING_ULPS * np.finfo(float).eps * float(load.max())

    def reachable_tolerance(self, tol) -> float:
        """`tol` checked: a positive number above force_rounding_floor (else
        an InvalidInput naming the floor: no relaxation can reach it); a
        warning when it is not small against the contact forces (median
        |F_n| / tol < 1/COARSE_TOLERANCE: a scene of another scale than the
        default tolerances were chosen for, e.g. radii of 1e-8)."""
        tol = real_number("tol", tol, positive=True)
        floor = self.force_rounding_floor()
        fn = np.abs(self._core.contacts()["fn"])
        if fn.size and tol > COARSE_TOLERANCE * float(np.median(fn)):
            warnings.warn(
                f"tol: {tol:g} is not small against this packing's contact forces (median |F_n| = "
                f"{float(np.median(fn)):.3g}): the relaxation resolves them to less than "
                f"{-math.log10(COARSE_TOLERANCE):.0f} digits; scale tol with the forces",
                stacklevel=3,
            )
        if tol < floor:
            raise InvalidInput(
                f"tol: {tol:g} is below the rounding floor of this packing's forces ({floor:.2e}: "
                f"{ROUNDING_ULPS:g} ulps of the largest sum of contact forces on a particle); no relaxation can reach it"
            )
        return tol

    def max_force(self) -> float:
        """max_i |f_i|, the equilibrium criterion."""
        return self._core.max_force()

    def trial_forces(self, dq, dgamma: float = 0.0) -> np.ndarray:
        """Forces after a displacement dq (N, 3) of q with the history advanced
        by the kinematic rule; the packing itself is not changed."""
        return self._core.trial_forces(float_array("dq", dq, (self.n, 3)), real_number("dgamma", dgamma))

    def stress(self) -> np.ndarray:
        """2 x 2 Cauchy stress from contact forces (tension positive, so sigma_xy > 0
        resists positive shear); the kinetic part is not included."""
        return self._core.stress()

    def pressure(self) -> float:
        """P = (1 / 4L^2) sum_i sum_j r_ij . F_ij = -tr(stress) / 2."""
        return self._core.pressure()

    def shear_stress(self) -> float:
        return float(self.stress()[0, 1])

    def particle_pressure(self) -> np.ndarray:
        """P_i = (1 / 4L^2) sum_j r_ij . F_ij (sums to the pressure)."""
        return self._core.particle_pressure()

    def contact_numbers(self) -> np.ndarray:
        return self._core.contact_numbers()

    def sliding_contacts(self) -> int:
        """Number of contacts at the Coulomb threshold."""
        return self._core.sliding_contacts()

    def kinetic_energy(self) -> float:
        return self._core.kinetic_energy()

    def potential_energy(self) -> float:
        """Elastic energy of the normal springs: the potential energy of a
        frictionless scene (frictional scenes have none)."""
        return self._core.normal_energy()

    # ------------------------------------------------------------ protocols
    def shear(self, dgamma: float) -> None:
        """Affine step x_i += dgamma y_i, gamma += dgamma, histories advanced by
        the affine relative displacements (docs/physics.md §6)."""
        self._core.shear(real_number("dgamma", dgamma))

    def displace(self, dq, dgamma: float = 0.0) -> None:
        """Move q by dq (N, 3) (and the strain by dgamma), advancing histories."""
        self._core.displace(float_array("dq", dq, (self.n, 3)), real_number("dgamma", dgamma))

    def default_dt(self, method: str = "dynamics") -> float:
        """Default time step: a fixed fraction (dynamics 0.05, FIRE 0.1) of the
        stability limit 2 / omega_max, omega_max from a Gershgorin bound on D."""
        fractions = {"dynamics": _core.DYNAMICS_DT_FRACTION, "fire": _core.FIRE_DT_FRACTION}
        return self._core.default_dt(fractions[choice("method", method, fractions)])

    def run(self, nsteps: int, dt: float | None = None, eta: float | None = None, eta_rot: float | None = None) -> None:
        """Velocity Verlet for nsteps: Newtonian (eta None) or damped by -m eta v
        and -I eta_rot omega (eta_rot defaults to eta; the paper's eta0 is PAPER_ETA)."""
        nsteps = count("nsteps", nsteps)
        dt = self.default_dt() if dt is None else real_number("dt", dt, positive=True)
        eta = optional_real("eta", eta, minimum=0.0)
        eta_rot = optional_real("eta_rot", eta_rot, minimum=0.0)
        if eta is None and eta_rot is not None:
            raise InvalidInput(f"eta_rot: only meaningful with eta (damped dynamics), got eta_rot = {eta_rot}")
        if eta is not None and eta_rot is None:
            eta_rot = eta
        self._core.run(nsteps, dt, eta, eta_rot)

    def relax(
        self,
        method: str = "fire",
        tol: float = PAPER_TOL,
        max_iter: int = 2_000_000,
        check: bool = True,
        dt: float | None = None,
        **params,
    ) -> RelaxResult:
        """Relax to max_i |f_i| < tol.

        method "fire": FIRE 2.0 (Guenole et al. 2020); params: any of
          FIRE_DEFAULTS (the core's published defaults: abc, max_step,
          dt_max_factor, dt_min_factor, n_delay, f_inc, f_dec, alpha0, f_alpha).
        method "damped": damped dynamics, the paper's protocol; params: eta
          (default PAPER_ETA), eta_rot (= eta).
        method "newton": `pre` ("damped" default, "fire" or None) to pre_tol
          (1e-9), then Newton steps with the exact K and a line search
          (granstab.newton); params: NEWTON_PARAMS and the pre-relaxation's
          own; max_iter bounds the pre-relaxation, at most 100 Newton steps.
          iterations counts both.
        The two follow different paths, so frictional histories differ.
        Raises ConvergenceError when the budget runs out (unless check=False).
        """
        tol = self.reachable_tolerance(tol)
        max_iter = count("max_iter", max_iter)
        dt = optional_real("dt", dt, positive=True)
        choice("method", method, RELAX_METHODS)
        if method == "fire":
            r = self._core.relax_fire(tol, max_iter, dt, **fire_params(params))
        elif method == "damped":
            damping = _damped_params(params)
            eta = damping.get("eta", PAPER_ETA)
            r = self._core.relax_damped(tol, max_iter, eta, damping.get("eta_rot", eta), dt)
        elif method == "newton":
            from .newton import NEWTON_PARAMS, PRE_RELAXATION, newton_relax

            own = {k: v for k, v in params.items() if k in NEWTON_PARAMS}
            rest = {k: v for k, v in params.items() if k not in NEWTON_PARAMS}
            pre_params = _pre_params(own.get("pre", PRE_RELAXATION), rest, NEWTON_PARAMS)
            rep = newton_relax(self, tol, max_iter=min(max_iter, 100), pre_max_iter=max_iter, **own, **pre_params)
            r = {
                "converged": rep.converged,
                "iterations": rep.pre_iterations + rep.iterations,
                "max_force": rep.max_force,
                "dt": float("nan"),
            }
            if check and not rep.converged:
                raise ConvergenceError(
                    f"newton: {rep.reason} (max|f| = {rep.max_force:.3e}, tol = {tol:.1e}, "
                    f"{rep.iterations} Newton steps after {rep.pre_iterations} pre-relaxation iterations)"
                )
        if not (math.isfinite(r["max_force"]) and np.isfinite(self.wrapped_positions()).all()):
            raise SimulationError(
                f"relax ({method}): the state became non-finite after {r['iterations']} iterations "
                f"(max|f| = {r['max_force']}); check the parameters"
            )
        result = RelaxResult(r["converged"], r["iterations"], r["max_force"], r["dt"], method)
        if check and not result.converged:
            raise ConvergenceError(
                f"{method} stopped after {result.iterations} iterations at max|f| = "
                f"{result.max_force:.3e} > tol = {tol:.1e}"
            )
        return result

    def fire_resume(self, tol: float, max_iter: int, state: dict | None = None) -> tuple[RelaxResult, dict]:
        """At most max_iter FIRE steps (default parameters) towards max|f| <
        tol, from `state` (what an earlier call returned) or from the start
        (None), the velocities kept at both ends: a run cut into pieces
        takes the same steps as relax("fire") (which starts and ends at
        rest). Returns the result of this piece and the state to resume from."""
        tol = self.reachable_tolerance(tol)
        max_iter = count("max_iter", max_iter)
        r, new_state = self._core.fire_resume(tol, max_iter, state)
        if not (math.isfinite(r["max_force"]) and np.isfinite(self.wrapped_positions()).all()):
            raise SimulationError(f"fire: the state became non-finite (max|f| = {r['max_force']})")
        return RelaxResult(r["converged"], r["iterations"], r["max_force"], r["dt"], "fire"), new_state

    # ------------------------------------------------------------- matrices
    def _matrix(self, order: str, dynamical: bool, linearization: str) -> sp.csr_matrix:
        choice("order", order, ("particle", "paper"))
        choice("linearization", linearization, LINEARIZATIONS)
        data, indices, indptr, nrows = self._core.stiffness_matrix(order, dynamical, linearization)
        import scipy.sparse as sp  # on first use: a packing's forces need no scipy

        return sp.csr_matrix((data, indices, indptr), shape=(nrows, nrows))

    def stiffness_matrix(self, order: str = "particle", linearization: str = "exact") -> sp.csr_matrix:
        """K = -df/dq (3N x 3N), including the history's response to dq.
        linearization "exact" (default): the derivative of the code's own
        forces and history update; "paper": the paper's Appendix, where an
        existing tangential displacement does not turn with the contact
        (docs/physics.md §4). Frictionless scenes store no rotational
        entries (those rows are empty)."""
        return self._matrix(order, False, linearization)

    def dynamical_matrix(self, order: str = "particle", linearization: str = "exact") -> sp.csr_matrix:
        """D = M^-1 K with M = diag(m, m, I0 m): q'' = -D q (docs/physics.md §4);
        linearization as for stiffness_matrix."""
        return self._matrix(order, True, linearization)
