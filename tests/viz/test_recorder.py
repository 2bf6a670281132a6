"""SceneRecorder keeps what meshcat's server keeps, in replay order."""

from __future__ import annotations

import meshcat
import meshcat.animation as ma
import numpy as np
import pytest

from optgrasp.viz import shapes
from optgrasp.viz.recorder import SceneRecorder


@pytest.fixture()
def rec():
    r = SceneRecorder()
    return r, meshcat.Visualizer(window=r)


def test_last_object_wins_and_resets_properties(rec):
    r, vis = rec
    vis["a"].set_object(shapes.box([1, 1, 1], (1, 0, 0)))
    vis["a"].set_property("visible", False)
    vis["a"].set_object(shapes.box([2, 2, 2], (0, 1, 0)))
    node = r.decoded("/meshcat/a")
    assert node["properties"] == []
    assert node["object"]["object"]["geometries"][0]["width"] == 2


def test_transform_and_properties_are_kept(rec):
    r, vis = rec
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    vis["a"].set_transform(T)
    vis["a"].set_property("visible", True)
    vis["a"].set_property("visible", False)
    node = r.decoded("/meshcat/a")
    assert node["transform"]["matrix"][12:15] == [1.0, 2.0, 3.0]
    assert [p["value"] for p in node["properties"]] == [True, False]


def test_delete_removes_the_subtree_only(rec):
    r, vis = rec
    for p in ("a/b", "a/b/c", "a2"):
        vis[p].set_object(shapes.box([1, 1, 1], (1, 0, 0)))
    vis["a"].delete()
    assert r.paths() == ["/meshcat/a2"]


def test_animation_replays_last(rec):
    r, vis = rec
    anim = ma.Animation()
    with anim.at_frame(vis, 0) as f:
        f["z"].set_transform(np.eye(4))
    vis.set_animation(anim)
    vis["z"].set_object(shapes.box([1, 1, 1], (1, 0, 0)))
    kinds = [k for k, _, _ in r.packets()]
    assert kinds[-1] == "set_animation"
    assert kinds.count("set_object") == 1
    assert len(r) == 2


def test_unknown_command_is_rejected():
    class Odd:
        def lower(self):
            return {"type": "explode", "path": "/x"}

    with pytest.raises(ValueError, match="unknown meshcat command type 'explode'"):
        SceneRecorder().send(Odd())


def test_decoded_unknown_path():
    with pytest.raises(KeyError):
        SceneRecorder().decoded("/nowhere")
