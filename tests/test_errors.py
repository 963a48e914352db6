"""One exception family: faults found in Python and in the Rust core raise
the same granstab classes, which also are the built-ins users expect."""

import numpy as np
import pytest

import granstab as gs


def test_core_argument_errors_are_granstab_invalid_input():
    p = gs.random_packing(8, phi=0.85, seed=0)
    with pytest.raises(gs.InvalidInput) as info:
        p._core.stiffness_matrix("sideways", False)
    assert isinstance(info.value, ValueError) and isinstance(info.value, gs.GranstabError)


def test_core_instability_is_granstab_simulation_error():
    p = gs.random_packing(8, phi=0.85, seed=0, model=gs.Model(mu=0.5))
    p.set_velocities(np.full((p.n, 2), 1.0))
    with pytest.raises(gs.SimulationError) as info:
        p.run(10, dt=1e3)
    assert isinstance(info.value, RuntimeError) and isinstance(info.value, gs.GranstabError)


def test_hierarchy():
    assert issubclass(gs.SingularMatrixError, np.linalg.LinAlgError)
    for cls in (gs.InvalidInput, gs.ConvergenceError, gs.SimulationError, gs.SingularMatrixError):
        assert issubclass(cls, gs.GranstabError)
