"""horizontal_planes with a missing pixel amid the table (its normal comes from neighbours)."""

from __future__ import annotations

import numpy as np

from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.table import horizontal_planes, robot_table_prior
from optgrasp.robot import load_robot


def test_a_missing_pixel_amid_a_horizontal_plane_is_not_a_point():
    H, W = 240, 320
    x, y = np.meshgrid(np.linspace(0.3, 1.0, W), np.linspace(0.5, -0.5, H))
    p = np.stack([x, y, np.full_like(x, 0.75)], -1).astype(np.float32)
    p[40, 40] = np.nan  # on the subsampled grid, every neighbour valid
    planes = horizontal_planes(PointCloud(points=p, frame="base"),
                               robot_table_prior(load_robot()))
    assert len(planes) == 1 and abs(planes[0].height - 0.75) < 0.01
