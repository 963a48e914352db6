"""granstab: stability and oscillatory instabilities of frictional disk packings.

>>> import granstab as gs
>>> p = gs.random_packing(64, phi=0.88, seed=1)   # jammed, frictionless-relaxed
>>> p.max_force() < 1e-12
True
"""

from . import analysis, dynamics, io, linalg, prepare, spectrum, tracking
from .aqs import AQSRun, Protocol, Scene
from .model import Model
from .packing import ConvergenceError, Packing, RelaxResult, SimulationError
from .prepare import random_packing
from .spectrum import census

__all__ = [
    "AQSRun",
    "ConvergenceError",
    "Model",
    "Packing",
    "Protocol",
    "RelaxResult",
    "Scene",
    "SimulationError",
    "analysis",
    "census",
    "dynamics",
    "io",
    "linalg",
    "prepare",
    "random_packing",
    "spectrum",
    "tracking",
]
__version__ = "0.1.0"
