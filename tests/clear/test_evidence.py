"""The looks of the clearing: is a footprint still occupied, did something arrive in the bin."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.clear.evidence import Seen, bin_look, footprint_look, lowest_in_cells
from optgrasp.grasp.place import PlaceRegion
from optgrasp.perception import PointCloud

TABLE = 0.75
PLANE = SimpleNamespace(signed_distance=lambda p: p[:, 2] - TABLE)
BIN = PlaceRegion((0.10, -0.60, 0.60), (0.28, 0.30), kind="bin", wall_height=0.10, name="bin")


def _frame(x, y, z, yaw=0.0):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def _seen_from_above(surface: float, boxes=(), hidden=None, area=((0.2, 0.6), (-0.5, 0.0))):
    """The first surface straight down on a 5 mm grid over ``area``: the top of each box
    (centre x, y, bottom z, size x, y, height), else ``surface``; NaN inside ``hidden``
    ((x0, x1), (y0, y1): the arm in the way)."""
    (x0, x1), (y0, y1) = area
    x, y = np.meshgrid(np.arange(x0, x1, 0.005), np.arange(y0, y1, 0.005))
    z = np.full(x.shape, surface)
    for cx, cy, bottom, sx, sy, h in boxes:
        inside = (np.abs(x - cx) <= sx / 2) & (np.abs(y - cy) <= sy / 2)
        z[inside] = np.maximum(z[inside], bottom + h)
    if hidden is not None:
        (hx0, hx1), (hy0, hy1) = hidden
        z[(x >= hx0) & (x <= hx1) & (y >= hy0) & (y <= hy1)] = np.nan
    pts = np.stack([x, y, z], axis=-1).astype(np.float32)
    pts[np.isnan(z)] = np.nan
    return PointCloud(pts, frame="base")


JUICE = SimpleNamespace(frame=_frame(0.4, -0.3, TABLE + 0.0675), extents=(0.095, 0.06, 0.135),
                        bottom=0.0, height=0.135)


def test_an_object_still_standing_occupies_its_footprint():
    cloud = _seen_from_above(TABLE, [(0.4, -0.3, TABLE, 0.095, 0.06, 0.135)])
    look = footprint_look(cloud, PLANE, JUICE)
    assert look.seen is Seen.OCCUPIED and look.occupied == look.cells and look.vacant == 0
    assert look.describe() == f"{look.cells} of {look.cells} cells occupied, 0 free"


def test_the_bare_table_where_it_stood_shows_it_gone():
    assert footprint_look(_seen_from_above(TABLE), PLANE, JUICE).seen is Seen.VACANT


def test_the_lifted_object_above_its_footprint_is_not_taken_for_it_standing():
    # held 10 cm up: its bottom is above the top of the band where it stood, its top too
    lifted = [(0.4, -0.3, TABLE + 0.10, 0.095, 0.06, 0.135)]
    look = footprint_look(_seen_from_above(TABLE, lifted), PLANE, JUICE)
    assert look.seen is Seen.UNKNOWN and look.occupied == 0 and look.vacant == 0


def test_a_view_mostly_hidden_by_the_arm_says_unknown():
    cloud = _seen_from_above(TABLE, hidden=((0.3, 0.5), (-0.4, -0.28)))
    look = footprint_look(cloud, PLANE, JUICE)
    assert look.seen is Seen.UNKNOWN and 0 < look.vacant < 0.4 * look.cells


def test_a_stacked_object_is_looked_for_above_its_support():
    # a juice box on a 3 cm book: gone, the book's top is seen where it stood
    on_book = SimpleNamespace(frame=_frame(0.4, -0.3, TABLE + 0.03 + 0.0675),
                              extents=(0.095, 0.06, 0.135), bottom=0.03, height=0.135)
    book = (0.4, -0.3, TABLE, 0.20, 0.075, 0.03)
    assert footprint_look(_seen_from_above(TABLE, [book]), PLANE, on_book).seen is Seen.VACANT
    still = _seen_from_above(TABLE, [book, (0.4, -0.3, TABLE + 0.03, 0.095, 0.06, 0.135)])
    assert footprint_look(still, PLANE, on_book).seen is Seen.OCCUPIED


BIN_AREA = ((-0.05, 0.25), (-0.76, -0.44))


def test_an_object_dropped_in_the_bin_is_seen_arriving():
    before = _seen_from_above(0.60, area=BIN_AREA)
    after = _seen_from_above(0.60, [(0.1, -0.6, 0.60, 0.095, 0.135, 0.06)], area=BIN_AREA)
    look = bin_look(before, after, BIN, (0.095, 0.06, 0.135))
    assert look.seen is Seen.OCCUPIED and look.occupied > 50
    assert bin_look(before, before, BIN, (0.095, 0.06, 0.135)).seen is Seen.VACANT


def test_an_object_on_another_in_the_bin_is_seen_arriving_and_a_bin_out_of_view_is_unknown():
    first = [(0.05, -0.6, 0.60, 0.10, 0.15, 0.03)]
    before = _seen_from_above(0.60, first, area=BIN_AREA)
    after = _seen_from_above(0.60, [*first, (0.05, -0.6, 0.63, 0.065, 0.065, 0.09)],
                             area=BIN_AREA)
    assert bin_look(before, after, BIN, (0.065, 0.065, 0.09)).seen is Seen.OCCUPIED
    # the table beside the bin, and the arm over it: no point of them is taken for its contents
    over = _seen_from_above(TABLE, area=((0.0, 0.2), (-0.7, -0.5)))
    elsewhere = _seen_from_above(TABLE, area=((0.25, 0.6), (-0.7, 0.0)))
    for cloud in (over, elsewhere):
        look = bin_look(cloud, cloud, BIN, (0.065, 0.065, 0.09))
        assert look.seen is Seen.UNKNOWN and look.vacant == 0


@settings(max_examples=30, deadline=None)
@given(st.floats(0.02, 0.3), st.floats(0.02, 0.3), st.floats(-3.0, 3.0))
def test_every_point_in_the_middle_of_the_rectangle_lands_in_a_cell(sx, sy, yaw):
    frame = _frame(0.3, -0.2, 0.0, yaw)
    rng = np.random.default_rng(0)
    u = rng.uniform(-0.24, 0.24, (200, 2)) * np.array([sx, sy])
    pts = frame[:3, 3] + u[:, :1] * frame[:3, 0] + u[:, 1:] * frame[:3, 1]
    low = lowest_in_cells(pts, frame, (sx, sy), np.full(len(pts), 0.5))
    assert low.size >= 1 and np.nanmin(low) == pytest.approx(0.5)
    assert np.isfinite(low).sum() <= min(low.size, len(pts))


def test_near_a_spot_only_what_arrived_there_counts():
    before = _seen_from_above(0.60, area=BIN_AREA)
    after = _seen_from_above(0.60, [(0.15, -0.52, 0.60, 0.065, 0.065, 0.09)], area=BIN_AREA)
    extents = (0.065, 0.065, 0.09)
    assert bin_look(before, after, BIN, extents, spot=(0.15, -0.52)).seen is Seen.OCCUPIED
    far = bin_look(before, after, BIN, extents, spot=(0.03, -0.68))
    assert far.seen is Seen.VACANT and far.occupied == 0 and 0 < far.cells < 702
