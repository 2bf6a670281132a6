"""ChainedMotion: trajectories one after the other, as one animation."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.motion.trajectory import plan_motion
from optgrasp.viz.scene import build_view
from optgrasp.viz.sequence import ChainedMotion


def test_parts_play_one_after_the_other(robot):
    q0, q1 = np.zeros(robot.nq), np.full(robot.nq, 0.2)
    a = plan_motion(robot, q0, [q1])
    b = plan_motion(robot, q1, [q0])
    chain = ChainedMotion((a, b))
    assert chain.duration == pytest.approx(a.duration + b.duration)
    t, q, _ = chain.sample(0.05)
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(chain.duration)
    np.testing.assert_allclose(q[0], q0, atol=1e-9)
    np.testing.assert_allclose(q[-1], q0, atol=1e-9)
    k = int(np.argmin(np.abs(t - a.duration)))
    np.testing.assert_allclose(q[k], q1, atol=1e-6)
    view = build_view(robot, trajectory=chain)
    assert view.duration == pytest.approx(chain.duration)


def test_no_parts():
    with pytest.raises(InvalidInput, match="at least one trajectory"):
        ChainedMotion(())
