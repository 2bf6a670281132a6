import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.workspace import (
    KINDS,
    THESIS_PRISM,
    TrapezoidPrism,
    Workspace,
    build_workspace,
    prism_coverage,
)


@pytest.fixture(scope="module")
def ws(robot):
    return build_workspace(robot, n_samples=200_000, voxel=0.03, seed=7)


def test_every_sampled_tool_position_is_reachable(robot, ws):
    Q = robot.random_q(2000, np.random.default_rng(7))  # the first chunk's samples
    P = robot.fk_batch(Q)[:, :3, 3]
    assert ws.is_reachable(P).all()


def test_points_beyond_the_arm_are_unreachable(robot, ws):
    shoulder = robot.dh_base_pose[:3, 3]
    far = shoulder + np.array([[0.9, 0, 0], [0, -0.9, 0], [0, 0, 0.9], [0, 0, -0.9]])
    assert not ws.is_reachable(far).any()
    assert ws.is_reachable(np.array([10.0, 0, 0])) is False
    assert ws.is_reachable(np.array([np.nan, 0, 1])) is False
    assert not ws.is_reachable(np.array([[np.inf, 0, 1], [0.3, -0.2, np.nan]])).any()


def test_grasp_maps_are_subsets_of_the_full_map(ws):
    for kind in ("top_down", "side"):
        m = ws.maps[kind]
        assert m.any()
        assert not (m & ~ws.maps["any"]).any()
        assert ws.volume(kind) < ws.volume("any")


def test_top_down_map_holds_only_downward_approaches(robot):
    ws = build_workspace(robot, n_samples=20_000, cone_deg=10.0, seed=3)
    Q = robot.random_q(20_000, np.random.default_rng(3))
    T = robot.fk_batch(Q)
    up = T[:, 2, 2] > 0.5  # approach pointing up, far outside the 10 deg cone
    only_up = ws.is_reachable(T[up, :3, 3], "top_down")
    # any top_down voxel holding an upward sample must also have held a downward one
    down = T[:, 2, 2] <= -np.cos(np.radians(10.0))
    down_voxels = {tuple(v) for v in np.floor((T[down, :3, 3] - ws.origin) / ws.voxel).astype(int)}
    for p in T[up][only_up, :3, 3]:
        assert tuple(np.floor((p - ws.origin) / ws.voxel).astype(int)) in down_voxels


def test_volume_and_prism_coverage(ws):
    # the real workspace is about ten times the thesis' prism and covers it
    assert 0.6 < ws.volume() < 1.2
    assert prism_coverage(ws) > 0.95
    assert ws.volume() / THESIS_PRISM.volume > 7


def test_prism_volume_close_to_the_quoted_one():
    p = THESIS_PRISM
    assert p.volume == pytest.approx(p.quoted_volume, rel=0.01)
    # the grid estimate of the volume agrees with the closed form
    assert len(p.grid(0.01)) * 1e-6 == pytest.approx(p.volume, rel=0.02)


@settings(max_examples=100, deadline=None)
@given(st.floats(1e-6, 1 - 1e-6), st.floats(1e-6, 1 - 1e-6), st.floats(1e-6, 1 - 1e-6))
def test_prism_contains_its_interior(a, b, c):
    p = TrapezoidPrism()
    z = p.z_low + c * (p.z_high - p.z_low)
    x_max = p.x_max_low + c * (p.x_max_high - p.x_max_low)
    pt = np.array([p.x_min + a * (x_max - p.x_min), p.y_min + b * (p.y_max - p.y_min), z])
    assert p.contains(pt)
    assert not p.contains(pt + [x_max - pt[0] + 1e-6, 0, 0])


def test_dilated_map_is_a_superset(ws):
    d = ws.dilated(1)
    for k in KINDS:
        assert not (ws.maps[k] & ~d.maps[k]).any()
    assert d.volume() > ws.volume()
    assert ws.dilated(0) is ws


def test_save_and_load_round_trip(ws, tmp_path):
    path = tmp_path / "ws.npz"
    ws.save(path)
    back = Workspace.load(path)
    for k in KINDS:
        np.testing.assert_array_equal(back.maps[k], ws.maps[k])
    assert back.voxel == ws.voxel and back.seed == ws.seed and back.robot == "justina"
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InvalidInput, match="is not a workspace map"):
        Workspace.load(bad)


def test_sampling_is_deterministic(robot):
    a = build_workspace(robot, n_samples=5000, seed=11)
    b = build_workspace(robot, n_samples=5000, seed=11)
    np.testing.assert_array_equal(a.maps["any"], b.maps["any"])


def test_progress_is_reported(robot):
    seen = []
    build_workspace(robot, n_samples=2500, chunk=1000, progress=lambda d, t: seen.append((d, t)))
    assert seen == [(1000, 2500), (2000, 2500), (2500, 2500)]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_samples": 0}, r"n_samples must be an integer in \[1, 100,000,000\], got 0"),
        ({"n_samples": 1.5}, r"n_samples must be an integer in \[1, 100,000,000\], got 1.5"),
        ({"n_samples": 10**9}, r"n_samples must be an integer in \[1, 100,000,000\]"),
        ({"voxel": -0.1}, r"voxel must be a length in \[0.005, 1\] m, got -0.1"),
        ({"voxel": float("nan")}, r"voxel must be a length in \[0.005, 1\] m, got nan"),
        ({"voxel": 1e-4}, r"voxel must be a length in \[0.005, 1\] m, got 0.0001"),
        ({"seed": -1}, r"seed must be an integer >= 0 or None, got -1"),
        ({"cone_deg": 120}, r"cone_deg must be in \(0, 90\], got 120"),
    ],
)
def test_bad_settings(robot, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        build_workspace(robot, **kwargs)


def test_bad_queries(ws):
    with pytest.raises(InvalidInput, match="unknown workspace kind 'sideways'"):
        ws.is_reachable([0.3, -0.2, 0.9], "sideways")
    with pytest.raises(InvalidInput, match=r"points must have shape \(..., 3\), got \(2,\)"):
        ws.is_reachable([0.3, 0.2])
