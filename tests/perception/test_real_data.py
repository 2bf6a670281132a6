"""Real Kinect clouds: the 45 mOSD learn scenes (table and object labels) and PCL's test clouds.

The data live beside the repository in ``../shared/data``; without them these
tests skip.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from optgrasp.perception import load_cloud, perceive

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
MOSD = DATA / "mosd" / "learn"
SCENES = [MOSD / f"learn{i}.pcd" for i in range(45)]

needs_mosd = pytest.mark.skipif(
    not all(p.is_file() for p in SCENES),
    reason=f"mOSD learn scenes not found in {MOSD} "
           "(the shared data directory beside the repository)",
)


@pytest.fixture(scope="module")
def mosd_results():
    """Per scene: table IoU, number of ground-truth objects matched (IoU >= 0.5), number of them,
    number of detections that match an object."""
    rows = []
    for path in SCENES:
        cloud = load_cloud(path)
        labels = cloud.labels
        scene = perceive(cloud)
        table = (labels >= 1) & (labels <= 9)
        inl = scene.plane.inliers
        table_iou = (table & inl).sum() / (table | inl).sum()
        masks = [o.mask(cloud.shape) for o in scene.objects]
        ids = np.unique(labels[labels >= 20] // 10)
        matched = 0
        good = np.zeros(len(masks), dtype=bool)
        for k in ids:
            gt = labels // 10 == k
            ious = np.array([(gt & m).sum() / (gt | m).sum() for m in masks])
            matched += bool(ious.size) and ious.max() >= 0.5
            good |= ious >= 0.5
        rows.append((path.name, table_iou, matched, ids.size, int(good.sum()), len(masks)))
    return rows


@needs_mosd
def test_table_iou_on_every_scene(mosd_results):
    ious = np.array([r[1] for r in mosd_results])
    assert ious.mean() >= 0.97, ious.mean()
    worst = min(mosd_results, key=lambda r: r[1])
    assert worst[1] >= 0.90, worst


@needs_mosd
def test_ground_truth_objects_are_matched(mosd_results):
    matched = sum(r[2] for r in mosd_results)
    total = sum(r[3] for r in mosd_results)
    assert total == 112
    assert matched / total >= 0.90, (matched, total)


@needs_mosd
def test_object_precision_recall_f1(mosd_results):
    matched, total = sum(r[2] for r in mosd_results), sum(r[3] for r in mosd_results)
    good, found = sum(r[4] for r in mosd_results), sum(r[5] for r in mosd_results)
    precision, recall = good / found, matched / total
    f1 = 2 * precision * recall / (precision + recall)
    assert f1 >= 0.9, (precision, recall, f1)


@needs_mosd
def test_stacked_boxes_are_separate_objects(mosd_results):
    # learn17-24: boxes standing on boxes; the top box is its own detection in most of them
    stacks = mosd_results[17:25]
    matched, total = sum(r[2] for r in stacks), sum(r[3] for r in stacks)
    assert matched / total >= 0.85, [(r[0], r[2], r[3]) for r in stacks]


@needs_mosd
def test_mosd_cloud_keeps_its_fields():
    cloud = load_cloud(SCENES[0])
    assert cloud.shape == (480, 640) and cloud.frame == "camera"
    assert set(cloud.fields) == {"label", "rgba"}
    assert cloud.colors.shape == (480, 640, 3)
    assert (cloud.labels[~cloud.valid] == 0).all()


PCL = sorted((DATA / "pcl").glob("*.pcd")) if (DATA / "pcl").is_dir() else []


@pytest.mark.skipif(not PCL, reason=f"PCL test clouds not found in {DATA / 'pcl'}")
@pytest.mark.parametrize("path", PCL, ids=lambda p: p.name)
def test_pcl_clouds_load_and_give_a_horizontal_support(path):
    cloud = load_cloud(path)
    assert cloud.organized and cloud.valid.sum() > 100_000
    scene = perceive(cloud)
    # a table or the floor seen from above: the camera is on the normal's side
    assert scene.plane.offset > 0
    assert scene.plane.inlier_count > 0.2 * cloud.valid.sum()
    assert len(scene.objects) >= 1
