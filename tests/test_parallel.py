import operator
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.parallel import check_workers, run_trials


def _draw(scale: float, seed: int) -> float:
    """A seeded trial: its result depends on its own seed only."""
    return scale * float(np.random.default_rng(seed).normal())


@settings(max_examples=10, deadline=None)
@given(st.lists(st.integers(-1000, 1000), max_size=6), st.integers(-5, 5))
def test_serial_trials_are_the_plain_loop(items, factor):
    assert run_trials(operator.mul, items, factor) == [factor * i for i in items]


def test_two_processes_give_the_serial_results_in_item_order():
    items = list(range(9))
    serial = run_trials(operator.pow, items, 3)
    assert run_trials(operator.pow, items, 3, workers=2, progress=True) == serial
    assert serial == [3 ** i for i in items]


def test_a_failing_trial_raises_its_error():
    with pytest.raises(ZeroDivisionError):
        run_trials(operator.truediv, [1, 0, 2], 1.0, workers=2)
    with pytest.raises(ZeroDivisionError):
        run_trials(operator.truediv, [1, 0, 2], 1.0)


@pytest.mark.parametrize("workers", [0, -2, 1.5, True, "2"])
def test_bad_worker_counts_are_named(workers):
    with pytest.raises(InvalidInput, match="workers must be a positive integer, got"):
        run_trials(operator.mul, [1], 1, workers=workers)


@pytest.mark.parametrize("address", ["", "  ", 5])
def test_bad_ray_addresses_are_named(address):
    with pytest.raises(InvalidInput, match="the Ray address must be a non-empty string"):
        check_workers(None, address)


def test_a_local_ray_instance_with_two_workers_gives_the_serial_results():
    ray = pytest.importorskip("ray")
    seeds = [11, 3, 7, 42, 5]
    serial = run_trials(_draw, seeds, 2.0)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = run_trials(_draw, seeds, 2.0, workers=2, ray_address="local")
        # the Ray instance this process started is used, and kept running
        assert ray.is_initialized()
        with pytest.raises(ZeroDivisionError):
            run_trials(operator.truediv, [1, 0, 2], 1.0, ray_address="local")
    finally:
        ray.shutdown()
    assert on_ray == serial
    assert serial == [_draw(2.0, s) for s in seeds]


def test_ray_without_the_package_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)       # "import ray" raises ImportError
    with pytest.raises(InvalidInput,
                       match=r"needs the 'ray' package: pip install 'optgrasp\[ray\]'"):
        run_trials(operator.mul, [1, 2], 3, ray_address="local")
