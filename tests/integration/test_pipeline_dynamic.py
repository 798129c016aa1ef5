"""Dynamic-object removal scored against the simulator's per-point labels and moving boxes."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.eval.dynamic import dynamic_removal_scores, ghost_points, map_scores
from legofn.pipeline import Pipeline
from legofn.sim import simulate

FRAMES = 150  # 15 s of the demo orchard: people walk in the neighbouring aisles, a car drives by


def _run(seq, dynamic_removal: bool, **options) -> Pipeline:
    p = Pipeline(
        {"loop": {"method": "none"}, "dynamic_removal": {"enabled": dynamic_removal, **options}},
        sensor="rs16",
    )
    for i, scan in enumerate(seq.scans):
        p.process(scan[:, :3], seq.times[i], time=seq.point_times[i])
    p.finish()
    return p


@pytest.fixture(scope="module")
def demo_run():
    seq = simulate(scenario="demo", sensor="rs16", seed=0, frames=FRAMES)
    return seq, _run(seq, True), _run(seq, False)


def test_removed_points_are_the_moving_people(demo_run):
    seq, p, _ = demo_run
    removed = p.removed_dynamic_points()
    assert sum(len(pts) for _, pts in removed) == p.stats()["dynamic_points_removed"] > 0
    assert {i for i, _ in removed} <= set(p.keyframe_scans())
    scores = dynamic_removal_scores(p, seq.labels, seq.scans)
    # Measured with the scans between keyframes in the final pass and its vote (150 frames;
    # seeds 0 / 1 / 2): precision 0.75 / 0.74 / 0.74, recall 0.54 / 0.37 / 0.47, static share
    # 2.6e-4 / 2.5e-4 / 2.7e-4. Before the free-space voxels and the final pass:
    # precision 0.81 / 0.81 / 0.75, recall 0.49 / 0.33 / 0.41, static share 8e-5 / 8e-5 / 1e-4
    # (with them, seed 0 before the supported-cluster rule used voxels only: 0.73, 0.49, 4e-4;
    # before the no-return free-space test and 10 views:
    # 0.93, 0.05, 2e-5 on seed 0; seeds 1 and 2 removed nearly nothing). Recall is still bounded
    # by occlusion and segmentation: people beyond a tree row are seen through gaps, some only
    # in clusters too small to be kept. Bounds: the lowest of the three seeds with a margin.
    # Precision counts removed points near no labelled input point (de-skewed vs raw) as wrong,
    # so it sits below 1 - static share.
    assert scores["precision"] > 0.65, scores
    assert scores["recall"] > 0.25, scores
    assert scores["static_removed_share"] < 5e-4, scores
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
    trail = ghost_points(with_removal.map(), seq.boxes, kf)
    trail_without = ghost_points(without.map(), seq.boxes, kf)
    assert trail_without > 20, "the scene has no moving objects in view"
    # Measured (seeds 0 / 1 / 2, keyframes every 0.5 m): 24 of 344, 357 of 605, 62 of 558 points
    # stay (keyframes every 1 m, the simulator before the ride: 40 of 350, 199 of 468, 40 of 332;
    # before the voxel free space and the final pass, an older simulator: 52 of 333, 180 of 413,
    # 47 of 341). Seed 1's vehicle beyond the last row is mostly missed (README).
    assert trail <= 0.10 * trail_without, (trail, trail_without)
    # The static map is the same: removal only takes out what moved. Measured before the voxels
    # and the final pass: 1.6 / 1.3 / 1.8 % fewer map voxels (with them: 2.0 / 1.6 / 1.8 %), the
    # trails and the features within feature_radius_m of removed points; now 2.2 / 1.8 / 2.1 %.
    assert len(with_removal.map()) >= 0.97 * len(without.map())


def test_scores_check_their_input(demo_run):
    seq, p, _ = demo_run
    with pytest.raises(InputError, match="no points or labels"):
        dynamic_removal_scores(p, {}, seq.scans)
    bad = [np.zeros(3, dtype=np.uint32)] * len(seq.scans)
    with pytest.raises(InputError, match="labels for"):
        dynamic_removal_scores(p, bad, seq.scans)


def test_map_keeps_the_static_points_and_loses_the_moving_ones(demo_run):
    seq, with_removal, without = demo_run
    on = map_scores(with_removal, seq.labels, seq.scans, seq.boxes)
    off = map_scores(without, seq.labels, seq.scans, seq.boxes)
    # Without removal nothing is removed: every static point kept, no dynamic one removed.
    assert off["SA"] == 1.0 and off["DA"] == 0.0, off
    assert off["dynamic_points_scored"] > 100, "the map holds no moving objects"
    # Measured (150 frames; seeds 0 / 1 / 2, keyframes every 0.5 m): SA 0.994 / 0.997 / 0.986,
    # DA 0.875 / 0.532 / 0.888 (seed 1: a vehicle on the track beyond the last row, seen through
    # few gaps; with keyframes every 1 m SA 0.996 / 0.994, DA 0.65 / 0.84 on seeds 1 / 2).
    assert on["SA"] >= 0.99, on
    assert on["DA"] >= 0.85, on
    assert on["ghost_points"] == ghost_points(
        with_removal.map(), seq.boxes, with_removal.keyframe_scans()
    )
