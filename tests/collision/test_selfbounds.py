from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.collision.selfbounds import SPHERES, PairBounds, bound_function
from optgrasp.collision.selfcollision import self_collision
from optgrasp.robot import load_robot


@pytest.fixture(scope="module")
def sc():
    return self_collision(load_robot())


def _cylinder_near_box(x: float) -> tuple[PairBounds, np.ndarray]:
    """A moving cylinder (r 0.02 m, half length 0.05 m, axis z) at (x, 0, 0) beside a
    fixed 0.2 m cube at the origin."""
    fn = bound_function(["cylinder", "box"], [math.hypot(0.02, 0.05), math.sqrt(3) * 0.1],
                        [np.array([0.02, 0.05, 0.0]), np.full(3, 0.1)], [0], [1],
                        np.eye(4)[None], 1)
    T = np.eye(4)
    T[0, 3] = x
    return PairBounds(fn, 1), T[None, None]


def test_a_cylinder_beside_a_box_is_bounded_by_spheres_along_its_axis():
    bounds, P = _cylinder_near_box(0.3)
    b = float(bounds(P)[0, 0])
    exact = 0.3 - 0.1 - 0.02
    ball = math.hypot(0.02, 0.05 / SPHERES)
    assert b == pytest.approx(0.2 - ball, abs=1e-12)      # tighter than the spheres
    assert 0.3 - math.hypot(0.02, 0.05) - math.sqrt(3) * 0.1 < b <= exact


def test_a_penetrating_pair_has_a_negative_bound():
    bounds, P = _cylinder_near_box(0.05)
    assert bounds(P)[0, 0] < 0.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_every_bound_is_below_the_exact_distance(sc, u):
    q = sc.robot.lower + np.array(u) * (sc.robot.upper - sc.robot.lower)
    arm = sc.arm.poses(q[None])
    bound = sc.bounds(q)[0]
    P = sc.poses(q[None], arm)[0]
    exact = np.array([sc.pair_distance(P, k) for k in range(len(sc.pairs))])
    assert np.all(bound <= exact + 1e-9)
    c = P[:, :3, 3]
    radius = np.array([s.radius for s in sc.shapes])
    sphere = np.linalg.norm(c[sc._a] - c[sc._b], axis=1) - radius[sc._a] - radius[sc._b]
    assert np.all(bound >= sphere - 1e-12)


@pytest.mark.parametrize("n", [1, 3, 16, 17, 40])
def test_a_batch_gives_each_configuration_its_own_bounds(sc, n):
    Q = sc.robot.random_q(n, np.random.default_rng(n))
    batch = sc.bounds(Q)
    assert batch.shape == (n, len(sc.pairs))
    np.testing.assert_array_equal(batch, np.vstack([sc.bounds(q) for q in Q]))
