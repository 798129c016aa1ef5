"""loops_poses.csv (the registered pose and factor sigmas of every loops.csv row) and
benchmarks/loop_errors.py, which compares accepted loops with ground truth."""

from __future__ import annotations

import csv

import benchmark_module
import numpy as np
from legofn.io import write_poses_kitti
from legofn.runner import LOOP_FIELDS, write_loop_poses_csv, write_loops_csv


def _loop_errors():
    return benchmark_module.load("loop_errors")


def _pose(yaw: float, t) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = t
    return T


def test_loop_errors_recover_the_registration_error_written_to_loops_poses(tmp_path):
    # Ground truth: 10 scans on a line; scan 9 revisits scan 1 (0.3 m away, turned 0.1 rad).
    gt = np.stack([_pose(0.0, [float(i), 0.0, 0.0]) for i in range(10)])
    gt[9] = _pose(0.1, [1.3, 0.0, 0.0])
    rel = np.linalg.inv(gt[1]) @ gt[9]
    # The registered loop is off by 0.05 m and 0.01 rad; a rejected one by 3 m.
    off = _pose(0.01, [0.0, 0.05, 0.0])
    info = np.diag([1e4, 1e4, 1e4, 400.0, 400.0, 400.0])  # sigmas 0.01 rad, 0.05 m
    events = [
        {"query": 9, "match": 1, "method": "fn", "fitness": 0.05, "inliers": 900,
         "accepted": True, "reason": "ok, accepted", "time_ms": 40.0,
         "T_match_query": rel @ off, "information": info},
        {"query": 9, "match": 4, "method": "fn", "fitness": 0.4, "inliers": 100,
         "accepted": False, "reason": "fitness", "time_ms": 30.0,
         "T_match_query": _pose(0.0, [3.0, 0.0, 0.0]), "information": np.zeros((6, 6))},
    ]  # fmt: skip
    write_loops_csv(tmp_path / "loops.csv", events)
    write_loop_poses_csv(tmp_path / "loops_poses.csv", events)
    # loops.csv keeps its documented header exactly; the poses go to the companion file.
    with (tmp_path / "loops.csv").open() as f:
        assert next(csv.reader(f)) == LOOP_FIELDS
    # The optimised trajectory puts scan 9 exactly where the loop says.
    est = gt.copy()
    est[9] = gt[1] @ rel @ off
    write_poses_kitti(tmp_path / "poses_kitti.txt", est)

    le = _loop_errors()
    rows = le.loop_errors(tmp_path, gt)
    assert len(rows) == 1  # only the accepted loop
    r = rows[0]
    assert abs(r["reg_m"] - 0.05) < 1e-6
    assert abs(r["reg_rad"] - 0.01) < 1e-6
    assert abs(r["opt_m"] - 0.05) < 1e-6 and r["pull_m"] < 1e-6  # the graph enforced it
    assert abs(r["sigma_m"] - 0.05) < 1e-6 and abs(r["sigma_rad"] - 0.01) < 1e-6
    every = le.loop_errors(tmp_path, gt, every=True)
    assert [e["accepted"] for e in every] == [True, False]
    # Registered 3 m ahead of scan 4, truly 2.7 m behind it: 5.7 m off.
    assert abs(every[1]["reg_m"] - 5.7) < 1e-6
    assert "accepted" in le.report("run", rows)


def test_loops_poses_names_the_rule_of_every_candidate(tmp_path):
    from legofn.runner import write_loop_poses_csv

    events = [
        {"query": 9, "match": 1, "accepted": True, "rule": "accepted", "T_match_query": np.eye(4)},
        {"query": 12, "match": 2, "accepted": False, "rule": "fitness"},
    ]
    path = tmp_path / "loops_poses.csv"
    write_loop_poses_csv(path, events)
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert [r["rule"] for r in rows] == ["accepted", "fitness"]
