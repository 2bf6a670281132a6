"""The image-grid tests take a grid (H, W, 3) or its x, y, z planes alike; normals of a tilted
plane are its normal, toward the camera."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.perception.grid import (
    colour_edge_pixels,
    crease_pixels,
    grid_normals,
    jump_pixels,
    work_segments,
)


def _scene(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 40 x 50 grid (camera frame, z forward): a slanted floor with a box on it, noise, holes."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:40, 0:50].astype(np.float32)
    z = 1.0 + 0.004 * v
    z[10:25, 15:30] -= 0.08 + 0.02 * rng.random()
    z += rng.normal(0, 0.001, z.shape).astype(np.float32)
    pts = np.stack([(u - 25) * z / 525, (v - 20) * z / 525, z], axis=-1).astype(np.float32)
    valid = rng.random(z.shape) > 0.05
    pts[~valid] = np.nan
    colors = rng.integers(0, 255, pts.shape).astype(np.uint8)
    return pts, valid, colors


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_planes_and_grids_give_the_same_pixels(seed):
    pts, valid, colors = _scene(seed)
    planes = [np.ascontiguousarray(pts[..., c]) for c in range(3)]
    normals = grid_normals(pts, valid, 5, 1)
    n_planes = [np.ascontiguousarray(normals[..., c]) for c in range(3)]
    assert np.array_equal(jump_pixels(pts, valid, 4.0, 0.01),
                          jump_pixels(planes, valid, 4.0, 0.01))
    assert np.array_equal(crease_pixels(pts, normals, 2, 20.0),
                          crease_pixels(planes, n_planes, 2, 20.0))
    assert np.array_equal(colour_edge_pixels(colors, normals, 40.0, 10.0),
                          colour_edge_pixels(colors, n_planes, 40.0, 10.0))
    assert jump_pixels(pts, valid, 4.0, 0.01)[9:11, 16:29].any()  # the box's top edge


def test_the_normals_of_a_tilted_plane_face_the_camera():
    v, u = np.mgrid[0:30, 0:30].astype(np.float32)
    pts = np.stack([u * 0.01, v * 0.01, 1.0 + 0.5 * u * 0.01], axis=-1).astype(np.float32)
    n = grid_normals(pts, np.ones((30, 30), bool), 5, 1)[5:-5, 5:-5].reshape(-1, 3)
    expected = np.array([0.5, 0.0, -1.0]) / np.hypot(0.5, 1.0)
    np.testing.assert_allclose(n, np.broadcast_to(expected, n.shape), atol=1e-5)


def test_work_segments_label_the_box_apart_from_the_floor():
    pts, valid, colors = _scene(3)
    m = valid.copy()
    labels, n = work_segments(pts, m, None, step=1)
    assert n >= 2
    assert labels[17, 22] != labels[35, 5] and labels[17, 22] > 0 and labels[35, 5] > 0
    assert (labels[~m] == 0).all()
    empty, none = work_segments(pts, np.zeros_like(m), None, step=1)
    assert none == 0 and not empty.any()
