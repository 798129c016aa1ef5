"""benchmarks/dufomap_check.py: DUFOMap, fed as benchmarks/dynamic_removal.py feeds it, removes
a person walking towards the sensor, and cannot see a vehicle on a track parallel to the path
(with PyPI `dufomap` 1.1.1 installed; skipped without it)."""

from __future__ import annotations

import benchmark_module
import numpy as np
import pytest


def _check():
    return benchmark_module.load("dufomap_check")


def test_dufomap_fed_like_the_benchmark_removes_an_approaching_person():
    pytest.importorskip("dufomap")
    check = _check()
    scans, poses, labels = check.scene("person")
    assert sum(int(lab.sum()) for lab in labels) > 10000, "the person is not in view"
    harness = check.dufomap_labels(scans, poses, 0.1, 0.2, 1, check.FEEDS[0])
    sa, da = check.scores(labels, harness)
    # Measured: SA 100.00 %, DA 60.6 % (its recipe: 0.1 m, d_s 0.2, d_p 1).
    assert sa > 0.999 and da > 0.5, (sa, da)
    # The points moved to the world first, only the sensor's position given: the same labels,
    # so the harness's 4x4 T_world_lidar is read as DUFOMap means it (all but points on voxel
    # boundaries, which the two roundings of the transform can put either side, and DUFOMap's
    # threads do not always split alike: exact equality failed in 2 of 16 runs).
    world = check.dufomap_labels(scans, poses, 0.1, 0.2, 1, check.FEEDS[1])
    agree = np.mean(np.concatenate(harness) == np.concatenate(world))
    assert agree > 0.999, agree  # the inverted pose below: over 2 % of the points differ
    # An inverted pose (the wrong convention) loses static points.
    wrong = check.dufomap_labels(scans, poses, 0.1, 0.2, 1, check.FEEDS[2])
    assert check.scores(labels, wrong)[0] < 0.98


def test_dufomap_cannot_see_a_vehicle_on_a_parallel_track():
    pytest.importorskip("dufomap")
    check = _check()
    scans, poses, labels = check.scene("vehicle")
    assert sum(int(lab.sum()) for lab in labels) > 10000, "the vehicle is not in view"
    sa, da = check.scores(labels, check.dufomap_labels(scans, poses, 0.2, 0.2, 1, check.FEEDS[0]))
    # The beams cross the track at fixed heights; d_p 1 inflates the unknown between them.
    assert da < 0.05 and sa > 0.999, (sa, da)
    sa, da = check.scores(labels, check.dufomap_labels(scans, poses, 0.2, 0.2, 0, check.FEEDS[0]))
    assert da > 0.9 and sa < 0.6, (sa, da)  # without it the vehicle goes, with most static points
