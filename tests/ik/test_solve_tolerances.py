"""solve_ik refuses tolerances that are NaN, infinite, zero or negative."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.ik.batch import solve_ik_batch
from optgrasp.ik.solve import solve_ik


@pytest.mark.parametrize("name", ["position_tolerance", "orientation_tolerance"])
@pytest.mark.parametrize("value", [float("nan"), -1e-3, 0.0, float("inf"), "1e-3", True])
def test_bad_tolerances_are_refused(justina, name, value):
    with pytest.raises(InvalidInput, match=rf"{name} must be a finite number > 0, got "):
        solve_ik(justina, np.eye(4), **{name: value})


def test_numpy_tolerances_are_accepted(justina):
    q = np.array([0.1, 0.2, 0.0, 1.2, 0.1, 0.4, 0.0])
    res = solve_ik(justina, justina.fk(q), position_tolerance=np.float32(1e-4))
    assert res.success


@pytest.mark.parametrize("name", ["position_tolerance", "orientation_tolerance"])
@pytest.mark.parametrize("value", [float("nan"), -1e-3, 0.0])
def test_bad_tolerances_are_refused_by_the_batch(justina, name, value):
    with pytest.raises(InvalidInput, match=rf"{name} must be a finite number > 0, got "):
        solve_ik_batch(justina, np.eye(4)[None], **{name: value})
