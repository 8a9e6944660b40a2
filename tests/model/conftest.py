"""Fixtures for the model tests."""

from __future__ import annotations

import mujoco
import pytest
from model_sim import Sim

from wheelleg import model as wm


@pytest.fixture(scope="session")
def scene_model() -> mujoco.MjModel:
    return wm.load("scene.xml")


@pytest.fixture
def sim(scene_model) -> Sim:
    return Sim(scene_model)
