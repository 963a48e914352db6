import time

import numpy as np
import pytest

import granstab as gs

REFUSAL_CPU_SECONDS = 1.0
"""A refusal is quick: it checks before it computes. CPU time, not wall
time, so that a loaded shared machine does not fail the test."""


def _refused_quickly(call, *words, error=gs.InvalidInput):
    """call() raises `error` whose message holds every one of `words`, after
    less than REFUSAL_CPU_SECONDS of this process's CPU time. Returns the
    exception."""
    start = time.process_time()
    with pytest.raises(error) as info:
        call()
    spent = time.process_time() - start
    assert spent < REFUSAL_CPU_SECONDS, f"refused after {spent:.2f} CPU seconds: {info.value}"
    for w in words:
        assert w in str(info.value), f"{w!r} not in {info.value}"
    return info.value


@pytest.fixture(scope="session")
def refused_quickly():
    """The function _refused_quickly(call, *words, error=InvalidInput)."""
    return _refused_quickly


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
