"""granstab: stability and oscillatory instabilities of frictional disk packings.

>>> import granstab as gs
>>> p = gs.random_packing(64, phi=0.88, seed=1)   # jammed, frictionless-relaxed
>>> p.max_force() < 1e-12
True
"""

import importlib
from typing import TYPE_CHECKING

from .errors import ConvergenceError, GranstabError, InvalidInput, SimulationError, SingularMatrixError, StorageError
from .version import __version__ as __version__  # pyproject.toml's, the one place it is written

if TYPE_CHECKING:
    from . import analysis, dynamics, io, linalg, prepare, spectrum, square_root_law, tracking
    from .aqs import AQSRun, Protocol, Scene
    from .box import Box
    from .model import Model
    from .packing import Packing, RelaxResult
    from .prepare import random_packing
    from .spectrum.census import census
    from .state import PackingState

_LAZY = {
    "AQSRun": "granstab.aqs",
    "Protocol": "granstab.aqs",
    "Scene": "granstab.aqs",
    "Box": "granstab.box",
    "Model": "granstab.model",
    "Packing": "granstab.packing",
    "RelaxResult": "granstab.packing",
    "random_packing": "granstab.prepare",
    "census": "granstab.spectrum",
    "PackingState": "granstab.state",
}
"""Names loaded on first use (the command line starts without numpy's
heavier neighbours: scipy, matplotlib, dask): name -> its module. The
subpackages and modules in __all__ load on first use too."""
_SUBMODULES = ("analysis", "dynamics", "io", "linalg", "prepare", "spectrum", "square_root_law", "tracking")


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"granstab.{name}")
    else:
        raise AttributeError(f"module 'granstab' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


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
    "square_root_law",
    "tracking",
]
