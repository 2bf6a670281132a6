"""Fuzzing the cloud loaders: any file content gives a PointCloud or InvalidInput."""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud, load_cloud

#: OPTGRASP_FUZZ_SCALE=k runs k times the examples, drawn at random instead of the fixed set
SCALE = int(os.environ.get("OPTGRASP_FUZZ_SCALE", "1"))
EXAMPLES = 150 * SCALE
_DIR = Path(tempfile.mkdtemp(prefix="og-cloud-fuzz-"))


def _load(name: str, data: bytes):
    path = _DIR / name
    path.write_bytes(data)
    try:
        return load_cloud(path)
    except InvalidInput:
        return None


@st.composite
def pcd_text(draw):
    n = draw(st.integers(0, 6))
    fields = draw(st.sampled_from(["x y z", "x y z label", "x y z rgb", "x z"]))
    k = len(fields.split())
    width = draw(st.one_of(st.just(n), st.integers(0, 700)))
    height = draw(st.one_of(st.just(1), st.integers(0, 500)))
    points = draw(st.one_of(st.just(n), st.integers(0, 10)))
    typ = draw(st.sampled_from(["F", "I", "U"]))
    num = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32),
                    st.integers(-5, 5))
    rows = [" ".join(str(draw(num)) for _ in range(k)) for _ in range(n)]
    head = [f"FIELDS {fields}", "SIZE " + " ".join(["4"] * k), "TYPE " + " ".join([typ] * k),
            "COUNT " + " ".join(["1"] * k), f"WIDTH {width}", f"HEIGHT {height}",
            "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {points}", "DATA ascii"]
    return ("\n".join(["VERSION .7", *head, *rows]) + "\n").encode()


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1,
          suppress_health_check=[HealthCheck.too_slow])
@given(pcd_text())
def test_ascii_pcds(data):
    cloud = _load("f.pcd", data)
    assert cloud is None or isinstance(cloud, PointCloud)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.binary(max_size=400), st.sampled_from(["f.pcd", "f.ply", "f.npz"]))
def test_random_bytes(data, name):
    cloud = _load(name, data)
    assert cloud is None or isinstance(cloud, PointCloud)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.integers(0, 5), st.sampled_from(["f4", "f8", "i4", "u1", "c8", "U3", "?", "O"]),
       st.sampled_from([None, "f4", "i8", "f8"]), st.booleans(), st.integers(0, 200))
def test_npz_archives(n, dtype, label_dtype, truncate, cut):
    buf = io.BytesIO()
    arrays = {"points": np.ones((n, 3), dtype=dtype)}
    if label_dtype:
        arrays["labels"] = (np.arange(n) * 0.5).astype(label_dtype)
    np.savez(buf, **arrays)
    data = buf.getvalue()
    cloud = _load("f.npz", data[:cut] if truncate else data)
    assert cloud is None or isinstance(cloud, PointCloud)
