from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from optgrasp.ik.mapped import map_rows


def _fn() -> ca.Function:
    x, c = ca.SX.sym("x", 2), ca.SX.sym("c", 1)
    return ca.Function("scaled", [x, c], [x * c, ca.sumsqr(x)])


@pytest.mark.parametrize("n", [1, 5, 16, 17, 40])
def test_every_row_is_evaluated_once_in_blocks(n):
    fn, calls = _fn(), {}
    X = np.arange(2 * n, dtype=float).reshape(n, 2)
    scaled, squares = map_rows(fn, calls, [X, np.array([3.0])], chunk=16)
    np.testing.assert_array_equal(scaled, 3.0 * X)
    np.testing.assert_array_equal(squares[:, 0], (X * X).sum(axis=1))
    sizes = ({16} if n >= 16 else set()) | ({n % 16} if n % 16 else set())
    assert set(calls) == {(k, 1) for k in sizes}


def test_per_row_inputs_and_the_cache_of_block_sizes():
    fn, calls = _fn(), {}
    X = np.ones((20, 2))
    c = np.arange(20, dtype=float)[:, None]
    first = map_rows(fn, calls, [X, c], chunk=8)[0]
    np.testing.assert_array_equal(first, X * c)
    again = map_rows(fn, calls, [2 * X, c], chunk=8)[0]   # the same calls, new inputs
    np.testing.assert_array_equal(again, 2 * X * c)
    assert sorted(calls) == [(4, 1), (8, 1)]


@pytest.mark.parametrize("arm", ["right", "left"])
@pytest.mark.parametrize("threads", [1, 2])
def test_the_compiled_fk_is_the_chains(arm, threads):
    from optgrasp.ik.mapped import fk_rows
    from optgrasp.robot import load_robot

    robot = load_robot(arm=arm)
    Q = robot.random_q(300, np.random.default_rng(3))     # more than one mapped call
    np.testing.assert_allclose(fk_rows(robot, Q, threads), robot.fk_batch(Q), atol=1e-12)
    np.testing.assert_allclose(fk_rows(robot, Q[:1])[0], robot.fk(Q[0]), atol=1e-12)
