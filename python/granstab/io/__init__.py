"""Files the field reads, beside granstab's own HDF5 (granstab.storage).

gsd     GSD trajectories in the HOOMD schema (HOOMD-blue, OVITO, freud), with
        the exact state of every frame: write_gsd, GSDWriter, read_gsd
extxyz  extended XYZ frames (OVITO, ASE): write_extxyz, read_extxyz
"""

from .extxyz import read_extxyz, write_extxyz
from .gsd import GSDFrame, GSDWriter, StepFrames, gsd_frame, read_gsd, write_gsd

__all__ = ["GSDFrame", "GSDWriter", "StepFrames", "gsd_frame", "read_extxyz", "read_gsd", "write_extxyz", "write_gsd"]
