"""Shared fixtures. Tests import the *installed* package (``pip install .``), never the
source tree."""

from __future__ import annotations

import numpy as np
import pytest

import underwater_arm as ua


@pytest.fixture(scope="session")
def paper():
    return ua.ArmModel.paper()


@pytest.fixture(params=["off", "lanes", "avx2", "avx512"])
def simd(request):
    """Each SIMD mode of the batched paths in turn (docs/model.md §7, packs of lanes): the
    results must be the same bits in all four ("avx2" falls back to "lanes" without AVX2,
    "avx512" to "avx2" without AVX-512F)."""
    before = ua.simd_mode()
    yield ua.simd_mode(request.param)
    ua.simd_mode(before)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


Q_CENTRE = np.deg2rad([0.0, 30.0, -60.0, -60.0, -90.0, 0.0])
