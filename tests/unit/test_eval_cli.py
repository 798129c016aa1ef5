"""`legofn eval` on real files: numbers, output, and one-line errors for bad input."""

import io
import json
import zipfile
from pathlib import Path

import pytest
from legofn.cli import main

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "evo-trajectories"
GT, ORB = DATA / "KITTI_00_gt.txt", DATA / "KITTI_00_ORB.txt"


def _evo_ate_rmse() -> float:
    with zipfile.ZipFile(DATA / "orb_ape.zip") as z:
        return json.load(io.BytesIO(z.read("stats.json")))["rmse"]


def test_eval_json_matches_evo(capsys):
    assert main(["eval", "--gt", str(GT), "--est", str(ORB), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ate"]["rmse"] == pytest.approx(_evo_ate_rmse(), abs=1e-6)
    assert set(out["rpe"]) == {"1m", "10m", "100m"}
    assert out["poses_matched"] == 4541 and out["drift"]["segments"] > 1000
    assert out["path_length_m"] == pytest.approx(out["gt_path_length_m"], rel=0.02)


def test_eval_text_report_lists_every_metric(capsys):
    assert main(["eval", "--gt", str(GT), "--est", str(ORB), "--align", "sim3"]) == 0
    out = capsys.readouterr().out
    for label in ("ATE (m)", "rmse", "median", "std", "max", "RPE 1m", "RPE 10m", "RPE 100m",
                  "drift", "deg/100 m", "path length", "scale"):  # fmt: skip
        assert label in out, label


def test_eval_tum_pair_by_timestamp(capsys):
    gt, est = DATA / "freiburg1_xyz-groundtruth.txt", DATA / "freiburg1_xyz-rgbdslam.txt"
    assert main(["eval", "--gt", str(gt), "--est", str(est), "--format", "tum", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["poses_matched"] < out["poses_est"] < out["poses_gt"]
    assert 0.005 < out["ate"]["rmse"] < 0.05  # RGBD-SLAM on fr1/xyz: about 1.3 cm


def _one_line_error(capsys, argv: list[str], *expected: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("legofn eval: error:"), err
    for text in expected:
        assert text in err, err


def test_eval_bad_inputs_are_one_line_errors(tmp_path, capsys):
    missing = tmp_path / "missing.txt"
    _one_line_error(capsys, ["eval", "--gt", str(missing), "--est", str(ORB)], str(missing))
    bad = tmp_path / "bad.txt"
    bad.write_text(GT.read_text().splitlines()[0] + "\n1 2 3 oops 5 6 7 8 9 10 11 12\n")
    _one_line_error(capsys, ["eval", "--gt", str(GT), "--est", str(bad)], str(bad), "line 2")
    short = tmp_path / "short.txt"
    short.write_text("\n".join(GT.read_text().splitlines()[:100]) + "\n")
    argv = ["eval", "--gt", str(GT), "--est", str(short)]
    _one_line_error(capsys, argv, str(short), "counts must agree")
