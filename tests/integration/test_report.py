"""The per-run HTML report: written from a run folder, self-contained, plots visible."""

import base64
import csv
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from legofn.io import write_pcd, write_poses_kitti, write_poses_tum
from legofn.report import write_report

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
LOOP_HEADER = ["query", "match", "method", "fitness", "inliers", "accepted", "reason", "time_ms"]


def _yaw(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def orchard_drive(n: int = 600) -> np.ndarray:
    """(n, 4, 4) poses of a robot driving up one orchard row and back down the next."""
    s = np.linspace(0, 1, n)
    u = np.where(s < 0.45, s / 0.45, np.where(s < 0.55, 1.0, (1 - s) / 0.45))
    x = 60.0 * u
    turn = np.clip((s - 0.45) / 0.1, 0, 1)
    y = 4.0 * (1 - np.cos(np.pi * turn)) / 2
    heading = np.arctan2(np.gradient(y), np.gradient(x))
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3], T[:, 1, 3] = x, y
    T[:, :3, :3] = np.stack([_yaw(h) for h in heading])
    return T


def make_run(run_dir: Path, with_gt: bool = True, seed: int = 0) -> Path | None:
    """A run folder as `legofn run` writes it; returns the ground-truth file (TUM)."""
    rng = np.random.default_rng(seed)
    run_dir.mkdir(parents=True, exist_ok=True)
    T_gt = orchard_drive()
    n = len(T_gt)
    stamps = 1000.0 + 0.1 * np.arange(n)
    # the estimate: in the first scan's frame, with a slowly growing yaw drift
    T_est = np.linalg.inv(T_gt[0]) @ T_gt
    drift = np.stack([_yaw(a) for a in np.linspace(0, 0.03, n)])
    T_est[:, :3, 3] = np.einsum("nij,nj->ni", drift, T_est[:, :3, 3])
    T_est[:, :3, 3] += rng.normal(0, 0.02, (n, 3))
    write_poses_kitti(run_dir / "poses_kitti.txt", T_est)
    write_poses_tum(run_dir / "poses_tum.txt", stamps, T_est)
    # trees every 4 m along two rows, on flat ground
    trees = [(x, y) for x in np.arange(0, 64, 4.0) for y in (-2.0, 2.0, 6.0)]
    pts = [np.c_[rng.uniform(-5, 65, 20000), rng.uniform(-4, 8, 20000), rng.normal(0, 0.03, 20000)]]
    for tx, ty in trees:
        h = rng.uniform(0, 3.0, 400)
        r = 0.15 + 0.8 * (h > 1.0)
        a = rng.uniform(0, 2 * np.pi, 400)
        pts.append(np.c_[tx + r * np.cos(a), ty + r * np.sin(a), h])
    xyz = np.concatenate(pts).astype(np.float32)
    write_pcd(run_dir / "map.pcd", {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    with (run_dir / "loops.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LOOP_HEADER)
        for q, m, ok in [(560, 40, 1), (590, 10, 1), (500, 100, 0)]:
            w.writerow([q, m, "fn", 0.12, 900, ok, "" if ok else "fitness", 35.0])
    stages = ["projection", "segmentation", "features", "odometry", "mapping", "loop"]
    with (run_dir / "timing.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scan"] + [f"{s}_ms" for s in stages] + ["total_ms"])
        for i in range(n):
            t = rng.gamma(4.0, [0.5, 1.0, 1.5, 4.0, 8.0, 0.5])
            w.writerow([i, *np.round(t, 3), round(float(t.sum()), 3)])
    summary = {
        "method": "fn",
        "frames": n,
        "wall_time_s": 12.5,
        "cpu_time_s": 10.0,
        "cpu_percent": 80.0,
        "peak_rss_mb": 300.0,
        "scans_per_s": n / 12.5,
        "path_length_m": 124.0,
        "loops_tried": 3,
        "loops_accepted": 2,
        "degenerate_scans": 0,
    }
    (run_dir / "summary.json").write_text(json.dumps(summary))
    if not with_gt:
        return None
    gt = run_dir.parent / f"{run_dir.name}_gt.txt"
    write_poses_tum(gt, stamps, T_gt)
    return gt


def _images(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]


def test_report_is_self_contained_with_all_plots(tmp_path):
    gt = make_run(tmp_path / "run")
    page_path = write_report(tmp_path / "run", gt)
    assert page_path == tmp_path / "run" / "report.html"
    page = page_path.read_text()
    # no network: no external scripts, styles or images
    assert not re.search(r'(src|href)="(https?:)?//', page)
    images = _images(page)
    assert len(images) == 4  # trajectory with loops, error over distance, map, timing
    for name in ("trajectory", "error", "map", "timing"):
        png = (tmp_path / "run" / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and png in images
    assert "ATE (m)" in page and "RPE" in page and "KITTI drift" in page
    # the scale error beside the ATE, to the digits a 0.1 % error needs
    from legofn.eval import evaluate_run

    ev = evaluate_run(tmp_path / "run", gt)
    assert "Sim(3) scale" in page and f"<td>{ev['sim3_scale']:.5f}</td>" in page
    assert f"<td>{ev['length_error_m_per_100m']:+.3f}</td>" in page
    assert "2 of 3 candidates accepted" in page


def test_report_without_ground_truth_or_map(tmp_path):
    make_run(tmp_path / "run", with_gt=False)
    (tmp_path / "run" / "map.pcd").unlink()
    page = write_report(tmp_path / "run").read_text()
    assert "No ground truth given." in page and "map.pcd is missing." in page
    assert len(_images(page)) == 2  # trajectory and timing
    assert not (tmp_path / "run" / "error.png").exists()


def test_report_with_unusable_ground_truth_says_why(tmp_path):
    make_run(tmp_path / "run")
    (tmp_path / "run" / "map.pcd").unlink()
    gt = tmp_path / "short_gt.txt"
    write_poses_kitti(gt, orchard_drive()[:50])  # no stamps and 50 poses for 600 scans
    page = write_report(tmp_path / "run", gt).read_text()
    assert "Ground truth not used" in page and "counts must agree" in page
    assert len(_images(page)) == 2  # trajectory, timing


def _non_background_fraction(png: Path) -> float:
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return float(np.mean(np.abs(img - img[0, 0]).sum(axis=2) > 30))


def test_report_renders_in_headless_chromium(tmp_path):
    gt = make_run(tmp_path / "run")
    page = write_report(tmp_path / "run", gt)
    shot = tmp_path / "shot.png"
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=1200,4000",
        f"--screenshot={shot}",
        "--dump-dom",
        "--virtual-time-budget=5000",
        _probe(tmp_path, page).as_uri(),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert shot.is_file(), r.stderr[-2000:]
    # not blank: the plots and tables cover a good part of the page
    assert _non_background_fraction(shot) > 0.05
    sizes = re.findall(r"IMG (\d+)x(\d+) (\d+)x(\d+)", r.stdout)
    assert len(sizes) == 4, r.stdout[-2000:]
    for natural_w, natural_h, shown_w, shown_h in (map(int, s) for s in sizes):
        assert natural_w >= 400 and natural_h >= 200  # decoded
        assert shown_w >= 400 and shown_h >= 100  # laid out at a visible size


def _probe(tmp_path: Path, report: Path) -> Path:
    """A copy of the report that, once loaded, lists each image's decoded and displayed size
    (a file:// iframe could not be inspected: every file is its own origin)."""
    script = (
        "<script>window.addEventListener('load', function () {"
        "  const lines = [];"
        "  for (const im of document.images) lines.push('IMG ' + im.naturalWidth + 'x'"
        "    + im.naturalHeight + ' ' + im.width + 'x' + im.height);"
        "  const out = document.createElement('pre'); out.id = 'probe';"
        "  out.textContent = lines.join('\\n'); document.body.appendChild(out);"
        "});</script>"
    )
    probe = tmp_path / "probe.html"
    probe.write_text(report.read_text().replace("</body>", script + "</body>"))
    return probe


@pytest.fixture(autouse=True)
def _no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
