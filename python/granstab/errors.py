"""The exceptions granstab raises. Every one derives from GranstabError, so
`except granstab.GranstabError` catches granstab's own failures and nothing
else; each also derives from the built-in a Python user would expect, so
`except ValueError` keeps working.

The Rust extension raises these same classes (it imports them from here)."""

from __future__ import annotations

import numpy as np


class GranstabError(Exception):
    """Base of every exception granstab raises on purpose."""


class InvalidInput(GranstabError, ValueError, TypeError):
    """An argument, a file or a parameter that granstab refuses. The message
    names the field and the value."""


class ConvergenceError(GranstabError, RuntimeError):
    """A relaxation or an iterative solver stopped before reaching its tolerance."""


class SimulationError(GranstabError, RuntimeError):
    """Dynamics or relaxation became unstable (non-finite state, exploding
    velocities); the message names the step."""


class SingularMatrixError(GranstabError, np.linalg.LinAlgError):
    """A matrix that had to be factorized is singular (or numerically so) at
    the requested shift."""


class StorageError(GranstabError, OSError):
    """A file could not be written (disk full, permission denied); the
    message names the file and the cause, and the previous file is intact."""
