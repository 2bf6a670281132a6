import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.chain import PRISMATIC, REVOLUTE, SerialChain
from optgrasp.ik.symbolic import fk_function

unit = st.tuples(*[st.floats(0.0, 1.0)] * 7)


@pytest.fixture(scope="module", params=["justina", "panda"])
def robot_and_fk(request):
    robot = request.getfixturevalue(request.param)
    return robot, fk_function(robot.chain)


@settings(max_examples=40, deadline=None)
@given(unit)
def test_symbolic_fk_matches_pinocchio(robot_and_fk, u):
    robot, fk = robot_and_fk
    q = robot.lower + np.asarray(u) * (robot.upper - robot.lower)
    np.testing.assert_allclose(fk(q).full(), robot.fk(q), atol=1e-10)


def test_symbolic_jacobian_matches_pinocchio(justina):
    q = np.array([0.1, 0.5, -0.2, 1.0, 0.3, -0.4, 0.2])
    qs = ca.SX.sym("q", 7)
    T = fk_function(justina.chain)(qs)
    Jp = ca.Function("J", [qs], [ca.jacobian(T[:3, 3], qs)])(q).full()
    np.testing.assert_allclose(Jp, justina.jacobian(q)[:3], atol=1e-10)


def test_prismatic_joint_moves_along_its_axis():
    axis = np.array([0.0, 0.6, 0.8])
    chain = SerialChain(np.stack([np.eye(4)] * 3), np.array([[0.0, 0.0, 1.0], axis]),
                        (REVOLUTE, PRISMATIC), ("r", "p"))
    q = np.array([0.7, 0.25])
    np.testing.assert_allclose(fk_function(chain)(q).full(), chain.fk(q), atol=1e-12)
