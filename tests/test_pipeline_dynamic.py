"""Dynamic-object removal scored against the simulator's per-point labels and moving boxes."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.pipeline import Pipeline, dynamic_removal_scores
from legofn.sim import simulate

FRAMES = 150  # 15 s of the demo orchard: people walk in the neighbouring aisles, a car drives by
BOX_MARGIN_M = 0.2  # around each moving box: de-skew and pose errors
GROUND_CLEARANCE_M = 0.3  # map points this close to a box's bottom are ground, not the object


def _run(seq, dynamic_removal: bool) -> Pipeline:
    p = Pipeline(
        {"loop": {"method": "none"}, "dynamic_removal": {"enabled": dynamic_removal}},
        sensor="rs16",
    )
    for i, scan in enumerate(seq.scans):
        p.process(scan[:, :3], seq.times[i], time=seq.point_times[i])
    return p


@pytest.fixture(scope="module")
def demo_run():
    seq = simulate(scenario="demo", sensor="rs16", seed=0, frames=FRAMES)
    return seq, _run(seq, True), _run(seq, False)


def points_in_swept_boxes(points: np.ndarray, boxes_per_scan, scans) -> int:
    """Map points (world = first scan frame) inside a moving object's box at one of the given
    scans: the volume the objects swept while those scans were taken."""
    inside = np.zeros(len(points), dtype=bool)
    for i in scans:
        for b in boxes_per_scan[i]:
            T = np.asarray(b["T_ref_box"])
            q = (points - T[:3, 3]) @ T[:3, :3]
            half = 0.5 * np.asarray(b["size"])
            inside |= np.all(np.abs(q) <= half + BOX_MARGIN_M, axis=1) & (
                q[:, 2] > -half[2] + GROUND_CLEARANCE_M
            )
    return int(inside.sum())


def test_removed_points_are_the_moving_people(demo_run):
    seq, p, _ = demo_run
    removed = p.removed_dynamic_points()
    assert sum(len(pts) for _, pts in removed) == p.stats()["dynamic_points_removed"] > 0
    assert {i for i, _ in removed} <= set(p.keyframe_scans())
    scores = dynamic_removal_scores(p, seq.labels, seq.scans)
    # Measured (seed 0, 150 frames): precision 0.93, recall 0.05, static share 2e-5 (80 frames:
    # recall 0.19, 0.08 with the previous keyframe alone). Recall is bounded by occlusion: the
    # people walk in aisles beyond a tree row and are seen through gaps the earlier keyframes'
    # beams mostly hit, so the free-space test has no evidence; seeds 1 and 2 remove nothing.
    assert scores["precision"] > 0.85, scores
    assert scores["recall"] > 0.03, scores
    assert scores["static_removed_share"] < 1e-3, scores
    assert scores["removed_points"] == p.stats()["dynamic_points_removed"]
    # Only keyframe scans are read: a dict of those gives the same scores.
    kf = p.keyframe_scans()
    subset = dynamic_removal_scores(
        p, {i: seq.labels[i] for i in kf}, {i: seq.scans[i] for i in kf}
    )
    assert subset == scores


def test_the_map_keeps_fewer_trails_of_people_and_vehicles(demo_run):
    seq, with_removal, without = demo_run
    kf = with_removal.keyframe_scans()
    assert kf == without.keyframe_scans()
    trail = points_in_swept_boxes(with_removal.map(), seq.boxes, kf)
    trail_without = points_in_swept_boxes(without.map(), seq.boxes, kf)
    assert trail_without > 20, "the scene has no moving objects in view"
    # Measured (seed 0): 260 of 287 points stay (recall is occlusion-limited, see above).
    assert trail <= 0.95 * trail_without, (trail, trail_without)
    # The static map is the same: removal only takes out what moved.
    assert len(with_removal.map()) >= 0.99 * len(without.map())


def test_scores_check_their_input(demo_run):
    seq, p, _ = demo_run
    with pytest.raises(InputError, match="no points or labels"):
        dynamic_removal_scores(p, {}, seq.scans)
    bad = [np.zeros(3, dtype=np.uint32)] * len(seq.scans)
    with pytest.raises(InputError, match="labels for"):
        dynamic_removal_scores(p, bad, seq.scans)
