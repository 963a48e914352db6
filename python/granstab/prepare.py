"""Preparation of jammed packings (docs/physics.md §6, paper §V.A): random positions,
frictionless relaxation to equilibrium, then friction switched on."""

from __future__ import annotations

import numpy as np

from ._arrays import choice, count, positive_array, real_number
from .errors import InvalidInput
from .model import Model
from .packing import RELAX_METHODS, Packing


def box_side(radii: np.ndarray, phi: float) -> float:
    """Side of the square box that holds disks `radii` at packing fraction phi."""
    return float(np.sqrt(np.pi * np.sum(radii**2) / phi))


def spatial_order(xy: np.ndarray, box: float) -> np.ndarray:
    """A Morton (Z-curve) ordering of points: neighbours in space become
    neighbours in memory, which the force loops of large packings need."""
    bits = 10
    cells = np.clip((xy / box * (1 << bits)).astype(np.int64), 0, (1 << bits) - 1)

    def spread(v):
        v = v & 0x3FF
        v = (v | (v << 16)) & 0x030000FF
        v = (v | (v << 8)) & 0x0300F00F
        v = (v | (v << 4)) & 0x030C30C3
        v = (v | (v << 2)) & 0x09249249
        return v

    code = spread(cells[:, 0]) | (spread(cells[:, 1]) << 1)
    return np.argsort(code, kind="stable")


def random_packing(
    n: int,
    phi: float = 0.88,
    seed: int = 0,
    model: Model | None = None,
    radii=(0.5, 0.7),
    tol: float = 5e-14,
    max_iter: int = 2_000_000,
    threads: int = 1,
    spatial_sort: bool = True,
    relax: str = "fire",
) -> Packing:
    """A jammed binary packing of n disks (50:50 radii) at packing fraction phi
    (docs/physics.md §6): uniform random positions from `seed`, relaxation of the
    frictionless scene to max|f| < tol (default 5e-14, the paper's) by
    `relax` ("fire", "damped" or "newton"), then `model` (default: the
    paper's frictional model) with every history at zero. The same
    arguments give the same packing, bit for bit."""
    n = count("n", n, minimum=2)
    phi = real_number("phi", phi, positive=True, below=1.0)
    seed = count("seed", seed)
    small, large = positive_array("radii", radii, (2,))
    choice("relax", relax, RELAX_METHODS)
    model = Model() if model is None else model
    if not isinstance(model, Model):
        raise InvalidInput(f"model: expected granstab.Model (e.g. Model(normal={model!r})), got {type(model).__name__}")
    rng = np.random.default_rng(seed)
    r = np.where(np.arange(n) % 2 == 0, small, large)
    side = box_side(r, phi)
    xy = rng.uniform(0.0, side, size=(n, 2))
    if spatial_sort:
        order = spatial_order(xy, side)
        xy, r = xy[order], r[order]
    p = Packing(xy, r, box=side, model=model.frictionless(), threads=threads)
    p.relax(relax, tol=tol, max_iter=max_iter)
    return p.with_model(model)
