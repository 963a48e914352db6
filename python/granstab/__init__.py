"""granstab: stability and oscillatory instabilities of frictional disk packings.

    >>> import granstab as gs
    >>> p = gs.random_packing(64, phi=0.88, seed=1)   # jammed, frictionless-relaxed
    >>> p.max_force() < 1e-12
    True
"""

from .model import Model
from .packing import ConvergenceError, Packing, RelaxResult, SimulationError
from . import io, linalg, prepare
from .prepare import random_packing
from . import analysis, dynamics, spectrum, tracking
from .spectrum import census
from .aqs import AQSRun, Protocol, Scene

__all__ = ["Model", "Packing", "RelaxResult", "ConvergenceError", "SimulationError", "random_packing",
           "census", "AQSRun", "Protocol", "Scene"]
__version__ = "0.1.0"
