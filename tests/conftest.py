"""Shared fixtures. Tests import the *installed* package (``pip install .``), never the
source tree."""

from __future__ import annotations

import numpy as np
import pytest

import underwater_arm as ua


@pytest.fixture(scope="session")
def paper():
    return ua.ArmModel.paper()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


Q_CENTRE = np.deg2rad([0.0, 30.0, -60.0, -60.0, -90.0, 0.0])
