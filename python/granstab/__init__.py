"""granstab: stability and oscillatory instabilities of frictional disk packings.

>>> import granstab as gs
>>> p = gs.random_packing(64, phi=0.88, seed=1)   # jammed, frictionless-relaxed
>>> p.max_force() < 1e-12
True
"""

from . import analysis, dynamics, io, linalg, prepare, spectrum, tracking
from .aqs import AQSRun, Protocol, Scene
from .box import Box
from .errors import ConvergenceError, GranstabError, InvalidInput, SimulationError, SingularMatrixError, StorageError
from .model import Model
from .packing import Packing, RelaxResult
from .prepare import random_packing
from .spectrum import census
from .state import PackingState
from .version import __version__ as __version__  # pyproject.toml's, the one place it is written

__all__ = [
    "AQSRun",
    "Box",
    "ConvergenceError",
    "GranstabError",
    "InvalidInput",
    "Model",
    "Packing",
    "PackingState",
    "Protocol",
    "RelaxResult",
    "Scene",
    "SimulationError",
    "SingularMatrixError",
    "StorageError",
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
