import numpy as np
import pytest

import granstab as gs


@pytest.fixture(scope="session")
def jammed64():
    """A small jammed frictionless-relaxed packing, friction on (paper model)."""
    return gs.random_packing(64, phi=0.88, seed=3)


@pytest.fixture(scope="session")
def sheared64(jammed64):
    """The same packing after a few AQS steps: contacts carry history."""
    p = jammed64.copy()
    for _ in range(5):
        p.shear(2e-3)
        p.relax("fire", tol=1e-12)
    assert np.any(p.contacts[2] != 0)
    return p
