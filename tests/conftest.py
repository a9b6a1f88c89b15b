"""Shared fixtures: the study arms are compiled once per test session."""

import simthrow  # noqa: F401  (first: sets MUJOCO_GL and the BLAS thread count before numpy loads)

# isort: split

import numpy as np
import pytest

from simthrow.model.arm import Arm

from helpers import ARMS


@pytest.fixture(scope="session")
def arms():
    return {name: Arm.builtin(name) for name in ARMS}


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
