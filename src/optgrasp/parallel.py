"""Independent trials on local worker processes or a Ray cluster, results in trial order.

:func:`run_trials` calls ``fn(context, item)`` for every item and returns the
results in the items' order, whatever order the workers finish in, so a run
gives the same results on one process, on N local processes
(``workers=N``, started with ``spawn``) or on a Ray cluster
(``ray_address``). ``context`` is what every trial needs and does not change
(the robot, settings): it is sent once to each worker, which may keep caches
on it (a simulated scene per object, say). Each item must carry its own seed;
nothing random may depend on which worker runs it or what it ran before.
``fn``, ``context``, the items and the results must be picklable; on Ray the
cluster's workers must be able to import ``optgrasp`` (and ``fn``'s module).
Ray is optional (the ``ray`` extra); it is imported only when asked for.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any, TypeVar

from optgrasp.errors import InvalidInput

C = TypeVar("C")
T = TypeVar("T")
R = TypeVar("R")

#: the context of the trials a local worker process runs (set once by its initializer)
_WORKER_CONTEXT: Any = None


def check_workers(workers: int | None, ray_address: str | None) -> None:
    """InvalidInput for a worker count that is not a positive integer or a Ray address that
    is not a non-empty string (e.g. ``"auto"``, ``"ray://head:10001"``, ``"local"``)."""
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool)
                                or workers < 1):
        raise InvalidInput(f"workers must be a positive integer, got {workers!r}")
    if ray_address is not None and (not isinstance(ray_address, str) or not ray_address.strip()):
        raise InvalidInput(f"the Ray address must be a non-empty string, got {ray_address!r}")


def run_trials(fn: Callable[[C, T], R], items: Sequence[T], context: C = None, *,
               workers: int | None = None, ray_address: str | None = None,
               progress: bool = False, description: str = "trials") -> list[R]:
    """``[fn(context, item) for item in items]``, on ``workers`` local processes (None or 1:
    in this process) or, with ``ray_address``, on a Ray cluster (``"local"`` starts a Ray
    instance on this machine; ``workers`` then counts Ray actors, default one per CPU of
    the cluster; when Ray is already initialised in this process, that instance is used).
    ``progress`` shows a bar counting finished trials (on stderr). The first exception a
    trial raises is raised here once the trials already running have finished."""
    check_workers(workers, ray_address)
    items = list(items)
    with _progress(progress, description, len(items)) as advance:
        if ray_address is not None:
            return _run_ray(fn, items, context, workers, ray_address, advance)
        if workers is None or workers == 1 or len(items) <= 1:
            out = []
            for item in items:
                out.append(fn(context, item))
                advance()
            return out
        return _run_local(fn, items, context, min(workers, len(items)), advance)


@contextmanager
def _progress(show: bool, description: str, total: int) -> Iterator[Callable[[], None]]:
    if not show:
        yield lambda: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True),
                  transient=False) as bar:
        task = bar.add_task(description, total=total)
        yield lambda: bar.advance(task)


def _init_worker(context: Any) -> None:
    global _WORKER_CONTEXT
    _WORKER_CONTEXT = context


def _call_in_worker(fn: Callable[[Any, Any], Any], item: Any) -> Any:
    return fn(_WORKER_CONTEXT, item)


#: thread pools of the numerical libraries, one thread in each worker process (the workers
#: already share the cores), unless the environment sets them
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Processes spawned inside see one thread per numerical library (if not set already)."""
    unset = [v for v in _THREAD_VARIABLES if v not in os.environ]
    os.environ.update({v: "1" for v in unset})
    try:
        yield
    finally:
        for v in unset:
            os.environ.pop(v, None)


def _run_local(fn, items: list, context, workers: int, advance) -> list:
    """Each worker gets the context once; at most twice ``workers`` trials are queued at a
    time so that a failure stops the run soon."""
    ctx = multiprocessing.get_context("spawn")
    results: list[Any] = [None] * len(items)
    with _single_threaded_children(), \
            ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                initargs=(context,)) as pool:
        pending: dict[Future, int] = {}
        nxt = 0
        try:
            while nxt < len(items) or pending:
                while nxt < len(items) and len(pending) < 2 * workers:
                    pending[pool.submit(_call_in_worker, fn, items[nxt])] = nxt
                    nxt += 1
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    results[pending.pop(f)] = f.result()
                    advance()
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    return results


def _run_ray(fn, items: list, context, workers: int | None, address: str, advance) -> list:
    """One actor per worker holds the context; each gets its next item as it finishes one."""
    try:
        import ray
    except ImportError as exc:
        raise InvalidInput("running on Ray needs the 'ray' package: pip install "
                           "'optgrasp[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    pool: list = []
    try:
        n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        actor = ray.remote(num_cpus=1)(_RayWorker)
        ref = ray.put(context)
        pool = [actor.remote(ref) for _ in range(max(1, min(n, len(items))))]
        results: list[Any] = [None] * len(items)
        pending: dict[Any, tuple[int, Any]] = {}
        nxt = 0
        idle = list(pool)
        while nxt < len(items) or pending:
            while idle and nxt < len(items):
                a = idle.pop()
                pending[a.run.remote(fn, items[nxt])] = (nxt, a)
                nxt += 1
            done, _ = ray.wait(list(pending), num_returns=1)
            for r in done:
                i, a = pending.pop(r)
                results[i] = ray.get(r)
                idle.append(a)
                advance()
        return results
    finally:
        for a in pool:
            ray.kill(a)
        if started:
            ray.shutdown()


class _RayWorker:
    """A Ray actor: the context, unpickled once, and the trials it is given."""

    def __init__(self, context: Any) -> None:
        self.context = context

    def run(self, fn: Callable[[Any, Any], Any], item: Any) -> Any:
        return fn(self.context, item)
