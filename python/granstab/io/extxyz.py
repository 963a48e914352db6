"""Files the field reads. Extended XYZ frames open in OVITO (and ASE): the
sheared cell is the `Lattice`, disks carry `radius`, angle, generalized force
and contact number."""

from __future__ import annotations

import os

import numpy as np

from ..errors import InvalidInput
from ..packing import Packing

PROPERTIES = "species:S:1:pos:R:3:radius:R:1:angle:R:1:force:R:3:torque_over_sigma:R:1:z:I:1"


def write_extxyz(packing: Packing, path: str | os.PathLike, append: bool = False, **info) -> None:
    """Write (or append) one frame. The cell is a1 = (L, 0, 0), a2 = (g L, L, 0)
    with g the strain reduced into [-1/2, 1/2] (the same lattice; Box.lattice),
    a3 = (0, 0, 1); positions are wrapped into [0, L)^2 (Box.wrap, an image
    of each disk in the cell's periodic lattice). Extra keyword values go to
    the comment line."""
    L = packing.box_side
    (_, _), (gL, _) = packing.cell.lattice
    xy = packing.wrapped_positions()
    f = packing.forces()
    z = packing.contact_numbers()
    r = packing.radii
    species = np.where(r == r.min(), "S", "L")
    meta = {"gamma": f"{packing.gamma:.17g}", **{k: str(v) for k, v in info.items()}}
    head = f'Lattice="{L:.17g} 0 0 {gL:.17g} {L:.17g} 0 0 0 1" Properties={PROPERTIES} pbc="T T F" ' + " ".join(
        f"{k}={v}" for k, v in meta.items()
    )
    rows = [
        f"{s} {x:.17g} {y:.17g} 0 {ri:.17g} {a:.17g} {fx:.17g} {fy:.17g} 0 {t:.17g} {zi}"
        for s, (x, y), ri, a, (fx, fy, t), zi in zip(species, xy, r, packing.angles, f, z)
    ]
    with open(path, "a" if append else "w") as fh:
        fh.write(f"{packing.n}\n{head}\n" + "\n".join(rows) + "\n")


def read_extxyz(path: str | os.PathLike) -> list[dict]:
    """Frames written by write_extxyz, as dicts (lattice, positions, radii,
    angles, forces, info). A malformed frame is an InvalidInput naming the
    file and the line."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    frames, i = [], 0
    while i < len(lines):
        try:
            frames.append(_frame(lines, i))
        except (ValueError, IndexError) as exc:
            raise InvalidInput(
                f"{os.fspath(path)}: line {i + 1}: not an extended XYZ frame of granstab ({exc})"
            ) from None
        i += 2 + frames[-1]["positions"].shape[0]
    return frames


def _frame(lines: list, i: int) -> dict:
    n = int(lines[i])
    head = lines[i + 1]
    lattice = np.array(head.split('Lattice="')[1].split('"')[0].split(), float).reshape(3, 3)
    info = dict(kv.split("=", 1) for kv in head.split('pbc="T T F"')[1].split())
    data = [line.split() for line in lines[i + 2 : i + 2 + n]]
    cols = np.array([row[1:10] for row in data], float)
    if cols.shape != (n, 9):
        raise ValueError(f"expected {n} rows of 11 columns, got shape {cols.shape}")
    return dict(
        lattice=lattice, positions=cols[:, :2], radii=cols[:, 3], angles=cols[:, 4], forces=cols[:, 5:8], info=info
    )
