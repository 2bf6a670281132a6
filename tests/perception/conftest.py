"""Fixtures of the perception tests: rendered scenes are built once per session."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from optgrasp.perception.synthetic import make_scene, place

REPO = Path(__file__).resolve().parents[2]
SHARED_DATA = REPO.parent / "shared" / "data"
MOSD = SHARED_DATA / "mosd" / "learn"


def yaw_error_deg(a: float, b: float, period: float = np.pi) -> float:
    """Smallest angle between two yaws defined modulo ``period``, degrees."""
    d = (a - b) % period
    return float(np.degrees(min(d, period - d)))


def corner_touching_pair(x: float = 0.6, y: float = 0.0):
    """Two juice boxes, the second turned 45 deg, touching the first at a corner."""
    a = place("juice box", x, y, 0.0)
    L, W = a.size[0], a.size[1]
    yaw = np.pi / 4
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    corner_a = np.array([x + L / 2, y + W / 2])
    centre_b = corner_a - R @ np.array([-L / 2, -W / 2])
    return a, place("juice box", centre_b[0], centre_b[1], yaw)


@pytest.fixture(scope="session")
def busy_scene():
    """Seven objects on the table, two of them touching at a corner."""
    a, b = corner_touching_pair()
    objects = [
        a, b,
        place("cereal box", 0.75, -0.25, 0.3),
        place("milk drink", 0.5, 0.25),
        place("book", 0.85, 0.3, 1.2),
        place("chocolate bar", 0.45, -0.2, 2.0),
        place("game controller", 1.0, -0.05, 0.5),
    ]
    return make_scene(objects, rng=1)


@pytest.fixture(scope="session")
def bare_table():
    return make_scene([], rng=2)


@pytest.fixture(scope="session")
def corner_pair_scene():
    return make_scene(list(corner_touching_pair()), rng=3)
