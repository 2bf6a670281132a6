import glob
import site

import numpy as np
import pytest

from optgrasp.robot import load_robot


def panda_urdf() -> str | None:
    for root in site.getsitepackages():
        hits = glob.glob(f"{root}/cmeel.prefix/share/example-robot-data/robots/"
                         "panda_description/urdf/panda.urdf")
        if hits:
            return hits[0]
    return None


@pytest.fixture(scope="session", autouse=True)
def compile_cache(tmp_path_factory):
    """Compiled solvers go to a fresh folder, never the user's cache."""
    import os
    path = tmp_path_factory.mktemp("optgrasp_cache")
    old = os.environ.get("OPTGRASP_CACHE")
    os.environ["OPTGRASP_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("OPTGRASP_CACHE", None)
    else:
        os.environ["OPTGRASP_CACHE"] = old


@pytest.fixture(scope="session")
def justina():
    return load_robot()


@pytest.fixture(scope="session")
def justina_left():
    return load_robot(arm="left")


@pytest.fixture(scope="session")
def panda():
    urdf = panda_urdf()
    if urdf is None:
        pytest.skip("example-robot-data's Panda is not installed")
    return load_robot(urdf=urdf, tip="panda_hand_tcp",
                      locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})


def _in_limits(robot, q, tol=0.0) -> bool:
    return bool(np.all(q >= robot.lower - tol) and np.all(q <= robot.upper + tol))


def _unsolvable_justina_target(robot, q1: float = 0.3, q2: float = 0.5) -> np.ndarray:
    """Tool pose (base frame) whose wrist centre is at the arm's full stretch along the upper
    arm of (q1, q2) while the approach axis points back at the shoulder: reaching it needs
    q4 = 0 and q6 = pi, outside q6's limits [-1.35, 1.50]."""
    from optgrasp import dh
    a, reach = dh.JUSTINA_ARM.rows[0].a, dh.JUSTINA_ARM.rows[2].d + dh.JUSTINA_ARM.rows[4].d
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    u = np.array([c1 * c2, s1 * c2, s2])
    wrist = a * np.array([c1, s1, 0.0]) + reach * u
    z = -u
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, np.cross(z, x), z
    T[:3, 3] = wrist + dh.JUSTINA_ARM.rows[6].d * z
    return robot.dh_base_pose @ T


@pytest.fixture(scope="session")
def in_limits():
    """``in_limits(robot, q, tol=0.0)``: q within the robot's joint limits."""
    return _in_limits


@pytest.fixture(scope="session")
def unsolvable_target():
    """``unsolvable_target(robot)``: a Justina pose with no in-limit solution."""
    return _unsolvable_justina_target
