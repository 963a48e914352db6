"""Results are bit-identical to those of an earlier build (tests/reference/).

A refactor must change none of these numbers: the AQS records, pairs, events
and bracketing probes, the final positions, angles and contact history, and a
kicked Newtonian trajectory with its stiffness matrix."""

import importlib.util
import pathlib

import numpy as np
import pytest

HERE = pathlib.Path(__file__).parent / "reference"


@pytest.fixture(scope="module")
def pair():
    spec = importlib.util.spec_from_file_location("make_reference", HERE / "make_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with np.load(HERE / "results.npz") as stored:
        return dict(stored), module.compute()


def test_same_quantities(pair):
    stored, now = pair
    assert set(stored) == set(now)


@pytest.mark.parametrize("prefix", ["aqs/records", "aqs/pairs", "aqs/events", "aqs/probes", "aqs/final", "dynamics"])
def test_bit_identical(pair, prefix):
    stored, now = pair
    keys = [k for k in stored if k.startswith(prefix + "/")]
    assert keys, prefix
    for key in keys:
        a, b = stored[key], now[key]
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), f"{key} differs"
