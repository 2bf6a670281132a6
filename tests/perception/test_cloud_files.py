"""Cloud files that disagree with themselves are refused with a clear message."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud, load_cloud, save_npz


def ascii_pcd(path, rows, fields="x y z", width=None, height=1, points=None, types=None):
    n = len(rows)
    names = fields.split()
    header = [
        "VERSION .7", f"FIELDS {fields}", "SIZE " + " ".join("4" for _ in names),
        "TYPE " + " ".join(types or ["F"] * len(names)), "COUNT " + " ".join("1" for _ in names),
        f"WIDTH {n if width is None else width}", f"HEIGHT {height}",
        "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {n if points is None else points}", "DATA ascii",
    ]
    path.write_text("\n".join(header + [" ".join(map(str, r)) for r in rows]) + "\n")
    return path


def test_a_pcd_whose_header_disagrees_with_its_points_is_refused(tmp_path):
    rows = [(0.1 * i, 0.2, 1.0) for i in range(6)]
    p = ascii_pcd(tmp_path / "c.pcd", rows, width=640, height=480, points=6)
    with pytest.raises(InvalidInput, match=r"WIDTH 640 x HEIGHT 480 = 307200 points and POINTS "
                                           r"6, but the file holds 6 points"):
        load_cloud(p)


def test_an_organized_pcd_keeps_its_grid(tmp_path):
    rows = [(0.1 * i, 0.2, 1.0) for i in range(6)]
    cloud = load_cloud(ascii_pcd(tmp_path / "c.pcd", rows, width=3, height=2))
    assert cloud.shape == (2, 3)


def test_a_one_point_ascii_pcd_loads(tmp_path):
    cloud = load_cloud(ascii_pcd(tmp_path / "one.pcd", [(1.0, 2.0, 3.0)]))
    np.testing.assert_allclose(cloud.points, [[1.0, 2.0, 3.0]])


def test_a_float_label_field_is_not_truncated(tmp_path):
    rows = [(0.0, 0.0, 1.0, 1.7), (0.0, 0.0, 1.0, 2.0)]
    p = ascii_pcd(tmp_path / "l.pcd", rows, fields="x y z label")
    with pytest.raises(InvalidInput, match=r"label of point 0 is .*1\.7.*must be whole numbers"):
        load_cloud(p)
    rows = [(0.0, 0.0, 1.0, 1.0), (0.0, 0.0, 1.0, 2.0)]
    cloud = load_cloud(ascii_pcd(tmp_path / "w.pcd", rows, fields="x y z label"))
    assert cloud.labels.tolist() == [1, 2]


def test_an_npz_with_an_object_array_is_refused(tmp_path):
    p = tmp_path / "o.npz"
    np.savez(p, points=np.zeros((4, 3), np.float32), junk=np.array([{"a": 1}], dtype=object))
    with pytest.raises(InvalidInput, match=r"member 'junk' cannot be read"):
        load_cloud(p)


def test_an_npz_with_a_corrupt_member_is_refused(tmp_path):
    p = tmp_path / "c.npz"
    save_npz(p, PointCloud(np.random.default_rng(0).random((50, 3), dtype=np.float32)))
    raw = bytearray(p.read_bytes())
    with zipfile.ZipFile(p) as z:
        info = z.getinfo("points.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    raw[start + 10:start + 40] = b"\x00" * 30          # inside the compressed data
    p.write_bytes(bytes(raw))
    with pytest.raises(InvalidInput, match=r"c\.npz"):
        load_cloud(p)


def test_npz_labels_must_be_whole_numbers(tmp_path):
    p = tmp_path / "l.npz"
    np.savez(p, points=np.zeros((2, 3), np.float32), labels=np.array([0.5, 1.0]))
    with pytest.raises(InvalidInput, match=r"label of point 0 is .*0\.5"):
        load_cloud(p)


def test_fields_must_be_a_mapping():
    with pytest.raises(InvalidInput, match=r"fields must be a mapping of name -> array, got "
                                           r"NoneType"):
        PointCloud(np.zeros((2, 3), np.float32), fields=None)
