"""The pipeline's result does not depend on its thread count: the parallel loops keep their
outputs in input order and the tasks run beside the scan loop compute what the loop would, so
one thread and two give the same poses to the last bit and remove the same dynamic points."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from legofn.sim import simulate, write_kitti

CASES = [
    # (scenario, sensor, seed, frames, stride): an orchard with people walking (dynamic removal
    # at work) and a dense 64-beam sensor (the benchmark's hdl64: full-size parallel loops),
    # every 4th sweep so that a few seconds of driving fit in a few scans.
    ("demo", "rs16", 0, 60, 1),
    ("demo", "hdl64", 1, 16, 4),
]


def _run(data, out, threads: int, loop: str) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    cmd = [sys.executable, "-m", "legofn", "run", str(data), "--loop", loop, "--out", str(out)]
    subprocess.run([*cmd, "--quiet", "--no-report"], check=True, env=env, capture_output=True)
    summary = json.loads((out / "summary.json").read_text())
    return {"poses": (out / "poses_kitti.txt").read_text(), "summary": summary}


@pytest.mark.parametrize(("scenario", "sensor", "seed", "frames", "stride"), CASES)
def test_one_thread_and_two_give_the_same_result(tmp_path, scenario, sensor, seed, frames, stride):
    seq = simulate(scenario=scenario, sensor=sensor, seed=seed, frames=frames, stride=stride)
    data = write_kitti(seq, tmp_path / "seq")
    loop = "icp" if sensor == "rs16" else "none"
    one = _run(data, tmp_path / "t1", 1, loop)
    two = _run(data, tmp_path / "t2", 2, loop)
    assert len(one["poses"].splitlines()) == frames
    assert one["poses"] == two["poses"]
    for key in ("keyframes", "dynamic_points_removed", "degenerate_scans", "loops_tried"):
        assert one["summary"][key] == two["summary"][key], key
    # Enough keyframes that the sub-map, support map and free-space views built beside the
    # scan loop are used (from the second keyframe on).
    assert one["summary"]["keyframes"] >= 4, one["summary"]
