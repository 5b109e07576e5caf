"""Shared fixtures: random generators, the Allegro fingers, a UR5 arm, and hypothesis settings."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import handdyn as hd

settings.register_profile(
    "handdyn",
    deadline=None,  # first calls import Pinocchio / build caches
    max_examples=50,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile("handdyn")

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def allegro() -> list[hd.Chain]:
    return hd.allegro_hand()


@pytest.fixture(scope="session")
def ur5() -> hd.Chain:
    return hd.chain_from_urdf(hd.chains.ur5_urdf(), tip="tool0")
