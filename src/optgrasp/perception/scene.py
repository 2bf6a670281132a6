"""``perceive``: table plane, objects on it and their features, in one call."""

from __future__ import annotations

import functools
import inspect
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.objects import (
    DetectedObject,
    detect_objects,
    segment_objects,
    thesis_object,
)
from optgrasp.perception.plane import Plane, ransac_table, thesis_ransac
from optgrasp.perception.table import TablePrior, robot_table_prior


@dataclass(frozen=True, eq=False)
class Scene:
    """What perception found: the table plane and the objects on it (cloud frame).

    Timings in seconds: ``time_plane``, ``time_objects`` (segmentation and
    features), ``time_total``.
    """

    plane: Plane
    objects: tuple[DetectedObject, ...]
    frame: str
    time_plane: float
    time_objects: float
    time_total: float
    settings: dict[str, Any] = field(default_factory=dict)


def perceive(
    cloud: PointCloud,
    *,
    plane_method: str = "ransac",
    object_method: str = "clusters",
    plane_options: dict[str, Any] | None = None,
    object_options: dict[str, Any] | None = None,
    table_prior: TablePrior | str | None = "robot",
    table_choice: str | None = None,
) -> Scene:
    """Find the table and every object on it.

    ``plane_method`` "ransac" (table prior) or "thesis" (Algorithm 1);
    ``object_method`` "clusters" (all objects) or "thesis" (the single nearest
    one); options go to :func:`~optgrasp.perception.plane.ransac_table` /
    :func:`~optgrasp.perception.plane.thesis_ransac` and
    :func:`~optgrasp.perception.objects.segment_objects`. Raises NoTableFound
    when no plane satisfies the table prior; a bare table gives no objects.

    A cloud in the base frame is searched with a robot table prior
    (:mod:`optgrasp.perception.table`): ``table_prior="robot"`` (default)
    derives it from Justina's right arm, a :class:`TablePrior` (e.g.
    ``robot_table_prior(robot)``) gives it, None turns it off; an explicit
    ``plane_options["height_range"]`` overrides it; ``table_choice``
    ("nearest", "highest", "largest") picks among several plausible tables.
    """
    if not isinstance(cloud, PointCloud):
        raise InvalidInput(f"cloud must be a PointCloud, got {type(cloud).__name__}")
    t0 = time.perf_counter()
    popts = dict(plane_options or {})
    oopts = dict(object_options or {})
    _check_options(popts, ransac_table if plane_method == "ransac" else thesis_ransac, "plane")
    _check_options(oopts, segment_objects if object_method == "clusters" else thesis_object,
                   "object")
    if plane_method == "ransac":
        prior = resolve_prior(table_prior, table_choice) if cloud.frame == "base" else None
        if prior is not None and "table_prior" not in popts:
            popts["table_prior"] = prior
        plane, signed = ransac_table(cloud, **popts)
    elif plane_method == "thesis":
        plane, signed = thesis_ransac(cloud, **popts), None
    else:
        raise InvalidInput(f"unknown plane method {plane_method!r} (use 'ransac' or 'thesis')")
    t1 = time.perf_counter()
    objects = detect_objects(cloud, plane, signed, method=object_method, **oopts)
    t2 = time.perf_counter()
    return Scene(
        plane=plane,
        objects=tuple(objects),
        frame=cloud.frame,
        time_plane=t1 - t0,
        time_objects=t2 - t1,
        time_total=t2 - t0,
        settings={"plane_method": plane_method, "object_method": object_method,
                  "plane_options": popts, "object_options": oopts},
    )


@functools.lru_cache(maxsize=1)
def _robot_prior() -> TablePrior:
    return robot_table_prior()


def resolve_prior(table_prior: TablePrior | str | None, choice: str | None) -> TablePrior | None:
    """The table prior ``perceive`` uses for ``table_prior`` and ``table_choice``."""
    if isinstance(table_prior, str):
        if table_prior != "robot":
            raise InvalidInput(
                f"table_prior must be 'robot', a TablePrior or None, got {table_prior!r}")
        table_prior = _robot_prior()
    elif table_prior is not None and not isinstance(table_prior, TablePrior):
        raise InvalidInput("table_prior must be 'robot', a TablePrior or None, "
                           f"got {type(table_prior).__name__}")
    if choice is not None:
        if table_prior is None:
            raise InvalidInput("table_choice needs a table prior (table_prior is None)")
        table_prior = table_prior.with_choice(choice)
    return table_prior


@functools.lru_cache(maxsize=8)
def _keyword_options(func: Any) -> frozenset[str]:
    return frozenset(n for n, p in inspect.signature(func).parameters.items()
                     if p.kind is p.KEYWORD_ONLY)


def _check_options(options: dict[str, Any], func: Any, what: str) -> None:
    allowed = _keyword_options(func)
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise InvalidInput(f"unknown {what} option(s) {unknown} for {func.__name__} "
                           f"(known: {sorted(allowed)})")


SELECTIONS = ("nearest", "largest")


def rank_objects(objects, how: str = "nearest", reference=None) -> list[int]:
    """Indices of ``objects`` (detected objects, one frame) in order of preference:
    ``"nearest"`` first by the horizontal distance (x, y) of the box centre from
    ``reference`` (a point in the objects' frame, default its origin), ``"largest"`` first
    by box volume (m^3; unlike a point count, independent of the distance to the camera).
    Ties keep the detection order."""
    if how not in SELECTIONS:
        raise InvalidInput(f"object selection must be an index or one of {SELECTIONS}, "
                           f"got {how!r}")
    if how == "largest":
        key = [-float(np.prod(o.extents)) for o in objects]
    else:
        ref = np.zeros(3) if reference is None else np.asarray(reference, float)
        key = [float(np.hypot(*(o.box_centre[:2] - ref[:2]))) for o in objects]
    return sorted(range(len(key)), key=key.__getitem__)
