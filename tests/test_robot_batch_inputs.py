"""fk_batch refuses NaN or infinite configurations instead of returning NaN poses."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_fk_batch_refuses_non_finite_rows(robot, bad):
    Q = np.zeros((4, robot.nq))
    Q[2, 3] = bad
    with pytest.raises(InvalidInput, match=r"configurations have NaN or inf at row\(s\) \[2\]"):
        robot.fk_batch(Q)
    assert robot.fk_batch(np.zeros((2, robot.nq))).shape == (2, 4, 4)
