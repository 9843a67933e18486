"""Shared fixtures: the shipped two-link arm and the paper scenario."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.model.arms import add_arm


@pytest.fixture(scope="session")
def two_link_plant() -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_arm(plant, "two_link_direct_drive")
    plant.Finalize()
    return plant


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)
