"""Fixtures shared by the hardware tests: a simulated Justina chain and a bus on it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.servo_map import ServoMap, load_servo_map
from optgrasp.hardware.sim import SimulatedChain

# Generous so that a loaded test machine never turns a good reply into a timeout.
TEST_LATENCY_S = 0.03
LATE_S = 0.3


@pytest.fixture(scope="session")
def servo_map() -> ServoMap:
    return load_servo_map()


@pytest.fixture
def chain(servo_map: ServoMap) -> Iterator[SimulatedChain]:
    with SimulatedChain(servo_map, late_s=LATE_S) as sim:
        yield sim


@pytest.fixture
def bus(chain: SimulatedChain) -> Iterator[DynamixelBus]:
    with DynamixelBus(chain.port, 1_000_000, latency_s=TEST_LATENCY_S, retries=2) as b:
        yield b
