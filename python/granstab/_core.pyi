"""Type stub of the native module (rust/python/src/lib.rs); use granstab.Packing."""

from typing import Self, TypedDict, final

import numpy as np

__all__ = [
    "DYNAMICS_DT_FRACTION",
    "FIRE_DT_FRACTION",
    "Core",
    "SparseCholesky",
    "SparseLU",
    "fire_defaults",
    "frictional",
    "law_names",
    "lu_orderings",
    "min_image",
    "reduced_gamma",
    "sparse_cholesky",
    "unwrap",
    "wrap",
]

DYNAMICS_DT_FRACTION: float
FIRE_DT_FRACTION: float

def min_image(d: np.ndarray, box_side: float, gamma: float) -> np.ndarray:
    """Minimum images of the differences d (n, 2), float64, as the core computes them."""

def wrap(positions: np.ndarray, box_side: float, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """(wrapped (n, 2) in [0, L)^2, images (n, 2) int64): positions = wrapped + nx (L, 0) + ny (g L, L),
    g = reduced_gamma(gamma)."""

def unwrap(wrapped: np.ndarray, images: np.ndarray, box_side: float, gamma: float) -> np.ndarray:
    """The inverse of wrap."""

def reduced_gamma(gamma: float) -> float:
    """gamma reduced modulo 1 into [-1/2, 1/2], half away from zero (0.5 -> -0.5)."""

class _ModelArgs(TypedDict):  # the model= dict of Core (a plain dict at run time)
    normal: str
    tangential: str
    tangential_stiffness: str
    mu: float
    kn: float
    kt: float
    truncate_history: bool

def law_names() -> dict[str, list[str]]:
    """The contact laws' names per slot: "normal", "tangential_stiffness", "tangential"."""

def frictional(tangential: str, mu: float) -> bool:
    """Whether the tangential law `tangential` with coefficient mu is a frictional scene (the core's rule)."""

def lu_orderings() -> list[str]:
    """The fill-reducing orders of SparseLU by name, the default first."""

def fire_defaults() -> dict[str, float | int | bool]:
    """The core's FIRE 2.0 defaults by parameter name (the keywords relax_fire accepts)."""

@final
class Core:
    def __new__(
        cls,
        *,
        model: _ModelArgs,
        positions: np.ndarray,
        angles: np.ndarray,
        velocities: np.ndarray,
        angular_velocities: np.ndarray,
        radii: np.ndarray,
        masses: np.ndarray,
        inertia_factor: float,
        box_side: float,
        gamma: float,
        contacts: tuple[np.ndarray, np.ndarray, np.ndarray],
        sliding: np.ndarray | None = None,
        images: np.ndarray | None = None,
        skin: float | None = None,
        threads: int | None = None,
    ) -> Self: ...
    n: int
    gamma: float
    box_side: float
    frictional: bool
    rebuilds: int
    skin: float
    def positions(self) -> np.ndarray: ...
    def wrapped_positions(self) -> np.ndarray: ...
    def images(self) -> np.ndarray: ...
    def angles(self) -> np.ndarray: ...
    def velocities(self) -> np.ndarray: ...
    def angular_velocities(self) -> np.ndarray: ...
    def radii(self) -> np.ndarray: ...
    def masses(self) -> np.ndarray: ...
    def set_velocities(self, velocities: np.ndarray, omegas: np.ndarray) -> None: ...
    def forces(self) -> np.ndarray: ...
    def max_force(self) -> float: ...
    def contacts(self) -> dict[str, np.ndarray]: ...
    def shear(self, dgamma: float) -> None: ...
    def displace(self, dq: np.ndarray, dgamma: float) -> None: ...
    def trial_forces(self, dq: np.ndarray, dgamma: float) -> np.ndarray: ...
    def run(self, nsteps: int, dt: float, eta: float | None = None, eta_rot: float | None = None) -> None: ...
    def relax_fire(self, tol: float, max_iter: int, dt: float | None = None, **params: float | bool) -> dict: ...
    def fire_resume(self, tol: float, max_iter: int, state: dict | None = None) -> tuple[dict, dict]: ...
    def relax_damped(self, tol: float, max_steps: int, eta: float, eta_rot: float, dt: float | None = None) -> dict: ...
    def stiffness_matrix(
        self, order: str, dynamical: bool, linearization: str = "exact"
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]: ...
    def stress(self) -> np.ndarray: ...
    def pressure(self) -> float: ...
    def particle_pressure(self) -> np.ndarray: ...
    def contact_numbers(self) -> np.ndarray: ...
    def sliding_contacts(self) -> int: ...
    def kinetic_energy(self) -> float: ...
    def normal_energy(self) -> float: ...
    def default_dt(self, fraction: float) -> float: ...
    # _time_forces(repeats) and _time_stiffness(repeats) exist only in builds
    # with the cargo feature "bench" (see benchmarks/bench_core.py)
    def __copy__(self) -> Core: ...

@final
class SparseLU:
    """LU factors (faer) of the n x n matrix with CSR arrays (data, indices, indptr)."""
    def __new__(
        cls, data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, n: int, ordering: str | None = None
    ) -> Self: ...
    def solve(self, b: np.ndarray) -> np.ndarray: ...
    n: int
    ordering: str
    nnz_factors: int
    nnz_exact: bool

@final
class SparseCholesky:
    """Cholesky factors L L^T (faer, AMD order) of a symmetric positive definite matrix."""
    def solve(self, b: np.ndarray) -> np.ndarray: ...
    n: int
    nnz_factor: int

def sparse_cholesky(data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, n: int) -> SparseCholesky | None: ...
