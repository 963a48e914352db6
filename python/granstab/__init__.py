"""granstab: stability and oscillatory instabilities of frictional disk packings.

>>> import granstab as gs
>>> p = gs.random_packing(64, phi=0.88, seed=1)   # jammed, frictionless-relaxed
>>> p.max_force() < 1e-12
True
"""

from importlib.metadata import version as _version

from . import analysis, dynamics, io, linalg, prepare, spectrum, tracking
from .aqs import AQSRun, Protocol, Scene
from .box import Box
from .errors import ConvergenceError, GranstabError, InvalidInput, SimulationError, SingularMatrixError
from .model import Model
from .packing import Packing, RelaxResult
from .prepare import random_packing
from .spectrum import census
from .state import PackingState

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
__version__ = _version("granstab")  # pyproject.toml's, the one place it is written
