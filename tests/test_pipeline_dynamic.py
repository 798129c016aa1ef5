"""Dynamic-object removal scored against the simulator's per-point labels."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.pipeline import Pipeline, dynamic_removal_scores
from legofn.sim import simulate

FRAMES = 80  # 8 s of the demo orchard: people walk in the neighbouring aisles


@pytest.fixture(scope="module")
def demo_run():
    seq = simulate(scenario="demo", sensor="rs16", seed=0, frames=FRAMES)
    p = Pipeline({"loop": {"method": "none"}}, sensor="rs16")
    per_frame = []
    for i, scan in enumerate(seq.scans):
        p.process(scan[:, :3], seq.times[i], time=seq.point_times[i])
        per_frame.append(p.last_frame()["dynamic_points"])
    return seq, p, per_frame


def test_removed_points_are_the_moving_people(demo_run):
    seq, p, per_frame = demo_run
    assert sum(per_frame) == p.stats()["dynamic_points_removed"] > 0
    removed = p.removed_dynamic_points()
    assert {i for i, _ in removed} <= set(p.keyframe_scans())
    scores = dynamic_removal_scores(p, seq.labels, seq.scans)
    # Measured on seed 0: precision 0.99, recall 0.08, static share 4e-6. Recall counts every
    # labelled dynamic point of a keyframe scan; about 70% of them never reach the keyframe
    # (fragments behind tree rows are dropped by the segmentation, paper step 1), so 0.3 is
    # the ceiling here. The free-space test is what limits recall: seeds 1 and 2 remove
    # nothing in these 80 frames (people seen through a tree row are occluded in the previous
    # keyframe). The bounds check that what is removed is dynamic and static structure stays.
    assert scores["precision"] > 0.8, scores
    assert scores["recall"] > 0.03, scores
    assert scores["static_removed_share"] < 1e-3, scores
    assert scores["removed_points"] == p.stats()["dynamic_points_removed"]
    # Only keyframe scans are read: a dict of those gives the same scores.
    kf = p.keyframe_scans()
    subset = dynamic_removal_scores(
        p, {i: seq.labels[i] for i in kf}, {i: seq.scans[i] for i in kf}
    )
    assert subset == scores


def test_scores_check_their_input(demo_run):
    seq, p, _ = demo_run
    with pytest.raises(InputError, match="no points or labels"):
        dynamic_removal_scores(p, {}, seq.scans)
    bad = [np.zeros(3, dtype=np.uint32)] * len(seq.scans)
    with pytest.raises(InputError, match="labels for"):
        dynamic_removal_scores(p, bad, seq.scans)
