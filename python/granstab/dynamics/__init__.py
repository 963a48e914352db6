"""Kicks along modes of D and the dynamics that follows (paper §VI, §VII;
docs/physics.md §5, §6).

modes       directions: complex pairs (the kick of docs/physics.md §6), real
            modes, random directions; `kick` sets the velocities
horizon     how long a kick along a pair stays linear
trajectory  `follow`: Newtonian or damped dynamics with recorded observables
            (`Trajectory`, HDF5 save/load) and spectra along the run
"""

from .horizon import LinearHorizon, linear_horizon
from .modes import KICK_NORMS, canonical_eigenvector, dominant_pair, kick, kick_direction
from .trajectory import Trajectory, follow, spectrum_dense, spectrum_near

__all__ = [
    "KICK_NORMS",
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
