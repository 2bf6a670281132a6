"""Shared fixtures: the robot model is built once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

# the same examples on every run and machine: a failure is reproducible, never flaky
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def robot():
    from optgrasp.robot import load_robot

    return load_robot()


@pytest.fixture(scope="session")
def left_robot():
    from optgrasp.robot import load_robot

    return load_robot(arm="left")
