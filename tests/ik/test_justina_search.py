import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp import dh
from optgrasp.ik.geometric import C4_MIN, reach_intervals
from optgrasp.ik.justina_branches import wrist_centre
from optgrasp.ik.justina_search import INFEASIBLE, LIMIT_SLACK, grid_function, search_function

LO, HI = np.asarray(dh.JUSTINA_ARM.lower), np.asarray(dh.JUSTINA_ARM.upper)
unit = st.floats(1e-3, 1.0 - 1e-3)
configs = st.tuples(*[unit] * 7).map(lambda u: LO + np.asarray(u) * (HI - LO))


@pytest.fixture(scope="module")
def grid():
    return grid_function(9)


@pytest.fixture(scope="module")
def search():
    return search_function(16, 2, 6)        # CasADi's virtual machine: no compiler needed


@settings(max_examples=60, deadline=None)
@given(configs, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_grid_spreads_over_the_reach_intervals(grid, q, dx, dz):
    T = dh.JUSTINA_ARM.fk(q)
    T[0, 3] += dx
    T[2, 3] += dz
    intervals = reach_intervals(wrist_centre(T))
    x, length = grid(T[:3, :4], LO[0], HI[0], C4_MIN)
    x, length = np.asarray(x).ravel(), float(length)
    assert length == pytest.approx(sum(b - a for a, b in intervals), abs=1e-9)
    if not intervals:
        return
    assert all(any(a - 1e-9 <= v <= b + 1e-9 for a, b in intervals) for v in x)
    assert x[0] == pytest.approx(intervals[0][0], abs=1e-12)
    assert x[-1] == pytest.approx(intervals[-1][1], abs=1e-12)
    assert np.all(np.diff(x) >= -1e-12)


def test_grid_of_an_unreachable_wrist_is_empty(grid):
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.0, 0.0)
    assert float(grid(T[:3, :4], LO[0], HI[0], C4_MIN)[1]) == 0.0


@settings(max_examples=25, deadline=None)
@given(configs)
def test_search_answer_reproduces_the_target_within_limits(search, q):
    T = dh.JUSTINA_ARM.fk(q)
    w, r = 0.5 * np.ones(7), np.zeros(7)
    qs, score, length, cost = search(T[:3, :4], LO, HI, w, r, np.zeros(7), 0.0, C4_MIN)
    qs, score = np.asarray(qs).ravel(), float(score)
    assert float(length) > 0.0
    assert np.all(qs >= LO) and np.all(qs <= HI)             # clipped
    assert float(cost) == pytest.approx(float(np.abs(qs) @ w), abs=1e-12)
    if score < INFEASIBLE:
        np.testing.assert_allclose(dh.JUSTINA_ARM.fk(qs), T, atol=1e-9)
        assert score == pytest.approx(float(np.abs(qs) @ w), abs=LIMIT_SLACK)


def test_search_finds_most_in_limit_targets(search):
    rng = np.random.default_rng(31)
    found = []
    for q in rng.uniform(LO, HI, size=(20, 7)):
        T = dh.JUSTINA_ARM.fk(q)
        score = float(search(T[:3, :4], LO, HI, 0.5 * np.ones(7), np.zeros(7), np.zeros(7), 0.0,
                             C4_MIN)[1])
        found.append(score < INFEASIBLE)
    assert np.mean(found) >= 0.8


def test_more_golden_steps_never_raise_the_score(search):
    longer = search_function(16, 2, 9)
    rng = np.random.default_rng(5)
    args = (LO, HI, 0.5 * np.ones(7), np.zeros(7), np.zeros(7), 0.0, C4_MIN)
    for q in rng.uniform(LO, HI, size=(15, 7)):
        T = dh.JUSTINA_ARM.fk(q)[:3, :4]
        assert float(longer(T, *args)[1]) <= float(search(T, *args)[1]) + 1e-9


def test_an_unreachable_wrist_skips_the_search(search):
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.0, 0.0)
    q, score, length, cost = search(T[:3, :4], LO, HI, 0.5 * np.ones(7), np.zeros(7),
                                    np.zeros(7), 0.0, C4_MIN)
    assert float(length) == 0.0 and float(score) > INFEASIBLE
