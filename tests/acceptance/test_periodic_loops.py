"""Loop closure in an exactly periodic orchard accepts no alias. A block of cloned trees on a
perfect grid (no jitter, no gaps, no bend, every tree the same shape): every stretch of an aisle
looks like the one a tree spacing (2.5 m) further, and the next aisle (4.5 m over) like this one.
The drive goes out in aisle 2, back in aisle 3 and out in aisle 2 again, so loop candidates
come from the same aisle (true revisits) and from the next one (aliases a row over), and drift
gives candidates one tree off. A loop is wrong when its registered relative pose is more than
0.5 m or 2 deg off the truth (issue #20), whatever the robust loss makes of it later."""

from __future__ import annotations

import numpy as np
import pytest
from legofn import Pipeline
from legofn.geometry import rotation_angle_rad
from legofn.sim import scenarios, simulate
from legofn.sim.orchard import Block, tree_prims
from legofn.sim.paths import join

WRONG_M = 0.5
WRONG_RAD = np.radians(2.0)
STRIDE = 3  # 0.3 m between scans at 1 m/s: a third of the sweeps, the same drive


def _periodic() -> scenarios.Plan:
    b = Block(6, 30.0, jitter_m=0.0, missing_prob=0.0, bend_m=0.0, clones=True)
    path = join(
        [
            b.aisle(2, True, x_from=1.0),
            b.headland_turn(2, 3, True),
            b.aisle(3, False),
            b.headland_turn(3, 2, False),
            b.aisle(2, True, x_to=26.0),
        ]
    )
    return scenarios.Plan([b], path, 1.0, people=0)


@pytest.fixture(scope="module")
def periodic_run():
    mp = pytest.MonkeyPatch()
    mp.setitem(scenarios.SCENARIOS, "periodic_loops_test", _periodic)
    try:
        seq = simulate("periodic_loops_test", sensor="rs16", seed=0, stride=STRIDE)
    finally:
        mp.undo()
    pipeline = Pipeline({"loop": {"method": "fn"}}, sensor="rs16")
    for points, t_s, point_times in zip(seq.scans, seq.times, seq.point_times, strict=True):
        pipeline.process(points[:, :3], float(t_s), time=point_times)
    return seq, pipeline.loop_events()


def test_the_trees_are_clones_on_a_grid():
    rng = np.random.default_rng(0)
    b = _periodic().blocks[0]
    xy = b.trees(rng)
    assert np.allclose(np.diff(np.sort(np.unique(np.round(xy[:, 0], 6)))), 2.5)
    trunks, crowns = tree_prims(rng, xy[:3], np.zeros(3), np.zeros(3), clones=True)
    assert np.allclose(crowns.center[4:8] - crowns.center[:4], [*(xy[1] - xy[0]), 0.0])
    assert np.allclose(crowns.size[4:8], crowns.size[:4]) and np.allclose(
        trunks.size[1], trunks.size[0]
    )


def test_fn_accepts_no_alias_in_a_periodic_orchard(periodic_run):
    """Measured (seed 0): 23 loops accepted, at most 0.06 m off; 21 candidates from the next
    aisle rejected as not a revisit (registered over max_loop_distance_m, 3 m), 5 that did not
    converge, 3 over the fitness gate. With max_loop_distance_m 10 m the next aisle's loops are
    accepted too, one of them 0.69 m off: this test then fails."""
    seq, loops = periodic_run
    gt = np.asarray(seq.poses)
    assert len(loops) > 5, "the drive gave no loop candidates"
    wrong = []
    for e in (e for e in loops if e["accepted"]):
        q, m = e["query"], e["match"]
        error = np.linalg.inv(np.linalg.inv(gt[m]) @ gt[q]) @ np.asarray(e["T_match_query"])
        error_m = float(np.linalg.norm(error[:3, 3]))
        error_rad = float(rotation_angle_rad(error[:3, :3]))
        if error_m > WRONG_M or error_rad > WRONG_RAD:
            wrong.append((q, m, round(error_m, 2), round(np.degrees(error_rad), 1)))
    assert not wrong, f"wrong loops (query, match, m, deg): {wrong}"


def test_every_rejection_names_its_rule(periodic_run):
    _, loops = periodic_run
    rejected = [e for e in loops if not e["accepted"]]
    assert rejected, "nothing was rejected: the aliases a row over were not even candidates"
    assert all(e.get("rule") and e["rule"] != "accepted" for e in rejected)
