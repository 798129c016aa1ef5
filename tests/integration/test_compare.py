"""`legofn compare`: orchestration, timing, CPU occupancy and Table 1, with a fake method
runner (a small script that writes a known trajectory), plus the real `legofn run` end to end
once the pipeline is built."""

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from legofn.cli import build_parser
from legofn.commands import compare
from legofn.eval import error_stats
from legofn.io import read_poses, write_poses_kitti

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
SCANS = DATA / "kitti-raw-sfnd-seq"
BUSY_S, IDLE_S = 0.3, 0.3

FAKE_RUN = r'''
"""Fake `legofn run`: writes ground truth with z wobble of amplitude A (per method), or in
mode "short" shrunk by 1 %%."""
import json, sys, time
method, out, gt_path, mode = sys.argv[1:5]
amplitude = {"fn": 0.05, "icp": 0.2, "gicp": 0.1, "none": 0.3}[method]
if mode == "busy":
    t0 = time.process_time()
    while time.process_time() - t0 < %(busy)f:
        pass
elif mode == "idle":
    time.sleep(%(idle)f)
elif mode == "crash":
    print("registration diverged at scan 3", file=sys.stderr)
    sys.exit(1)
rows = [line.split() for line in open(gt_path)]
wobble = [1, -1, 2, -2]
with open(out + "/poses_kitti.txt", "w") as f:
    for i, r in enumerate(rows):
        if mode == "short":  # the ground truth 1 %% smaller, no wobble
            for k in (3, 7, 11):
                r[k] = repr(0.99 * float(r[k]))
        else:
            r[11] = repr(float(r[11]) + amplitude * wobble[i %% 4])
        f.write(" ".join(r) + "\n")
json.dump({"method": method, "frames": len(rows)}, open(out + "/summary.json", "w"))
'''


def _circle_gt(path: Path, n: int = 200) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3], T[:, 1, 3] = 20 * np.cos(a), 20 * np.sin(a)
    c, s = np.cos(a + np.pi / 2), np.sin(a + np.pi / 2)
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    write_poses_kitti(path, T)
    return T


def _fake_runner(tmp_path: Path, gt: Path, modes: dict[str, str]):
    script = tmp_path / "fake_run.py"
    script.write_text(FAKE_RUN % {"busy": BUSY_S, "idle": IDLE_S})

    def command_for(method, data, out_dir, run_args):
        return [sys.executable, "-S", str(script), method, str(out_dir), str(gt), modes[method]]

    return command_for


def _args(argv: list[str]):
    return build_parser().parse_args(["compare", *argv])


def _wobble_stats(amplitude: float, n: int) -> dict:
    return error_stats(amplitude * np.abs(np.array([1, -1, 2, -2] * (n // 4))))


def test_compare_measures_each_method_and_writes_table_1(tmp_path, capsys, monkeypatch):
    gt = tmp_path / "gt.txt"
    _circle_gt(gt)
    monkeypatch.setattr(compare, "skip_reason", lambda m: None)
    runner = _fake_runner(tmp_path, gt, {"fn": "busy", "icp": "idle", "gicp": "fast"})
    out = tmp_path / "cmp"
    args = _args([str(SCANS), "--methods", "fn,icp,gicp", "--gt", str(gt), "--out", str(out)])
    assert compare.main(args, command_for=runner) == 0
    printed = capsys.readouterr().out
    assert "Path Length (m)" in printed and "LeGO-LOAM-FN" in printed

    with (out / "table.csv").open() as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert list(rows) == ["fn", "icp", "gicp"]
    for method, amplitude in (("fn", 0.05), ("icp", 0.2), ("gicp", 0.1)):
        r = rows[method]
        expected = _wobble_stats(amplitude, 200)
        assert float(r["rmse_m"]) == pytest.approx(expected["rmse"], rel=1e-3)
        assert float(r["std_m"]) == pytest.approx(expected["std"], rel=1e-2)
        assert float(r["path_length_m"]) > 2 * np.pi * 20 * 0.99
        assert int(r["frames"]) == 200 and r["status"] == "ok"
    # the child's own CPU time is measured (not ours, not the wall clock): a CPU-bound child
    # used at least BUSY_S, a sleeping one little (the machine may be shared, so occupancy
    # itself can be anything up to one core for the busy child)
    busy = json.loads((out / "fn" / "compare.json").read_text())
    idle = json.loads((out / "icp" / "compare.json").read_text())
    assert BUSY_S <= busy["cpu_time_s"] < BUSY_S + 1.0 and idle["cpu_time_s"] < 0.4
    assert idle["wall_time_s"] >= IDLE_S and float(rows["icp"]["time_s"]) >= IDLE_S
    for method, record in (("fn", busy), ("icp", idle)):
        occupancy = 100 * record["cpu_time_s"] / record["wall_time_s"]
        assert float(rows[method]["cpu_percent"]) == pytest.approx(occupancy)
        assert occupancy <= 105.0  # one single-threaded process: at most one core
    assert float(rows["icp"]["cpu_percent"]) < float(rows["fn"]["cpu_percent"])
    assert float(rows["fn"]["scans_per_s"]) == pytest.approx(200 / float(rows["fn"]["time_s"]))
    md = (out / "table.md").read_text()
    assert md.count("\n|") == 5 and "| RMSE (m) |" in md and "LeGO-LOAM (ICP loops)" in md


def test_compare_gives_scale_and_length_error(tmp_path, capsys, monkeypatch):
    gt = tmp_path / "gt.txt"
    _circle_gt(gt)
    monkeypatch.setattr(compare, "skip_reason", lambda m: None)
    runner = _fake_runner(tmp_path, gt, {"fn": "short", "none": "fast"})
    out = tmp_path / "cmp"
    argv = [str(SCANS), "--methods", "fn,none", "--gt", str(gt), "--out", str(out), "--no-report"]
    assert compare.main(_args(argv), command_for=runner) == 0
    printed = capsys.readouterr().out
    assert "Sim(3) Scale" in printed and "Length Error (m/100 m)" in printed
    with (out / "table.csv").open() as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    # 1 % short: enlarged by 1 / 0.99 to fit, 1 m short per 100 m
    assert float(rows["fn"]["scale"]) == pytest.approx(1 / 0.99, abs=1e-6)
    assert float(rows["fn"]["length_error_m_per_100m"]) == pytest.approx(-1.0, abs=1e-6)
    assert f"{1 / 0.99:.4f}" in printed and "-1.00" in printed
    # a z wobble of decimetres from pose to pose: the scale is right, the path longer
    assert float(rows["none"]["scale"]) == pytest.approx(1.0, abs=1e-3)
    assert float(rows["none"]["length_error_m_per_100m"]) > 1.0
    record = json.loads((out / "fn" / "compare.json").read_text())
    assert record["scale"] == pytest.approx(1 / 0.99, abs=1e-6)
    md = (out / "table.md").read_text()
    assert "| Sim(3) Scale | Length Error (m/100 m) |" in md and f"| {1 / 0.99:.4f} |" in md
    assert not (out / "report.html").exists()  # --no-report


def test_compare_reports_failed_and_skipped_methods(tmp_path, capsys, monkeypatch):
    gt = tmp_path / "gt.txt"
    _circle_gt(gt)
    monkeypatch.setattr(
        compare, "skip_reason", lambda m: "kiss-slam is not installed" if m == "kiss-slam" else None
    )
    runner = _fake_runner(tmp_path, gt, {"fn": "fast", "icp": "crash"})
    out = tmp_path / "cmp"
    args = _args([str(SCANS), "--methods", "fn,icp,kiss-slam", "--gt", str(gt), "--out", str(out)])
    assert compare.main(args, command_for=runner) == 1  # a method failed
    with (out / "table.csv").open() as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert rows["fn"]["status"] == "ok"
    assert rows["icp"]["status"].startswith("failed: exit 1")
    assert "registration diverged" in rows["icp"]["status"]
    assert rows["kiss-slam"]["status"] == "skipped: kiss-slam is not installed"
    assert rows["kiss-slam"]["rmse_m"] == "" and not (out / "kiss-slam").exists()


def test_compare_rejects_unknown_methods_and_missing_data(tmp_path):
    with pytest.raises(compare.InputError, match="unknown method"):
        compare.main(_args([str(SCANS), "--methods", "fn,loam", "--out", str(tmp_path)]))
    with pytest.raises(compare.InputError, match="no such"):
        compare.main(_args([str(tmp_path / "nothing"), "--out", str(tmp_path)]))


def test_options_after_data_and_run_arguments_after_double_dash():
    args = _args([str(SCANS), "--methods", "fn", "--out", "o", "--", "--max-frames", "5"])
    assert compare.split_run_args(args) == ["--max-frames", "5"]
    assert (args.methods, args.out) == ("fn", "o")
    from legofn.eval.benchmark import default_command

    peer = default_command("kiss-icp", "d", Path("o"), ["--max-frames", "5", "--sensor", "x"])
    assert peer[-2:] == ["--max-frames", "5"] and "--sensor" not in peer
    ours = default_command("gicp", "d", Path("o"), ["--sensor", "x"])
    assert ours[1:6] == ["-m", "legofn", "run", "d", "--loop"] and ours[-2:] == ["--sensor", "x"]


def _run_command_is_built() -> bool:
    """`legofn run` works once the pipeline has landed (its --help works before that)."""
    r = subprocess.run([sys.executable, "-m", "legofn", "run", "--help"], capture_output=True)
    return r.returncode == 0 and importlib.util.find_spec("legofn.pipeline") is not None


def test_compare_end_to_end(tmp_path, capsys):
    """With the real `legofn run` when it is built, else with the fake runner."""
    out = tmp_path / "cmp"
    argv = [str(SCANS), "--methods", "fn,none", "--out", str(out), "--", "--max-frames", "4"]
    if _run_command_is_built():
        assert compare.main(_args(argv)) == 0
    else:
        gt = tmp_path / "gt.txt"
        _circle_gt(gt)
        runner = _fake_runner(tmp_path, gt, {"fn": "fast", "none": "fast"})
        assert compare.main(_args(argv), command_for=runner) == 0
    for method in ("fn", "none"):
        poses = read_poses(out / method / "poses_kitti.txt").poses
        assert len(poses) >= 1 and np.all(np.isfinite(poses))
    assert (out / "table.md").is_file() and "LeGO-LOAM (no loops)" in capsys.readouterr().out
