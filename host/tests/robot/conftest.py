"""Shared fixtures: the scene compiles once per test session (about a second)."""
import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
mujoco = pytest.importorskip("mujoco")
pytest.importorskip("icub_models")


@pytest.fixture(scope="session")
def model():
    from glove.robot.scene import build_model
    return build_model()
