"""The comparison report of `legofn compare`: one self-contained page with Table 1 and every
method's trajectory, error over distance and loops; rendered in headless Chromium."""

import base64
import re
import shutil
import subprocess

import pytest
from legofn.cli import build_parser
from legofn.commands import compare
from legofn.eval.benchmark import add_accuracy
from legofn.eval.table import ALGORITHM_NAMES, Row
from legofn.report import write_comparison_report
from test_report import _non_background_fraction, make_run

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def _images(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]


def _table_rows(page: str) -> list[list[str]]:
    rows = re.findall(r"<tr>(.*?)</tr>", page)
    return [re.findall(r"<td>(.*?)</td>", r) for r in rows if "<td>" in r]


def test_report_has_table_1_and_all_figures(tmp_path):
    out = tmp_path / "cmp"
    gt = make_run(out / "fn", seed=0)
    make_run(out / "icp", seed=1)
    make_run(out / "kiss-icp", seed=2)
    (out / "kiss-icp" / "loops.csv").unlink()  # a peer writes no loop list
    rows = [Row(m, "ok", frames=600) for m in ("fn", "icp", "kiss-icp")]
    rows.append(Row("kiss-slam", "skipped: not installed"))
    for row in rows:
        add_accuracy(row, out / row.method, gt)
    page = write_comparison_report(out, rows, gt, "orchard").read_text()
    assert page == (out / "report.html").read_text()
    assert not re.search(r'(src|href)="(https?:)?//', page)  # opens offline
    table = _table_rows(page)
    assert [r[0] for r in table] == [ALGORITHM_NAMES[r.method] for r in rows]
    header = re.findall(r"<th>(.*?)</th>", page)
    for title in ("Path Length (m)", "Time Consumption (s)", "CPU Occupancy (%)", "RMSE (m)",
                  "STD (m)", "Sim(3) Scale", "Length Error (m/100 m)"):  # fmt: skip
        assert title in header, title
    fn = table[0]
    assert fn[header.index("RMSE (m)")] == f"{rows[0].rmse_m:.3f}"
    assert fn[header.index("Sim(3) Scale")] == f"{rows[0].scale:.4f}"
    assert table[3][header.index("Status")] == "skipped: not installed"
    images = _images(page)
    assert len(images) == 3  # trajectories, errors, loops: one figure each, every method in it
    for name in ("report_trajectories", "report_errors", "report_loops"):
        png = (out / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and png in images
    for section in ("Table 1", "Trajectories", "Error over distance", "Loops"):
        assert f"<h2>{section}</h2>" in page


def test_report_without_ground_truth(tmp_path):
    out = tmp_path / "cmp"
    make_run(out / "none", with_gt=False)
    rows = [Row("none", "ok", frames=600), Row("icp", "failed: exit 1: diverged")]
    page = write_comparison_report(out, rows, None, "orchard").read_text()
    assert [r[0] for r in _table_rows(page)] == ["LeGO-LOAM (no loops)", "LeGO-LOAM (ICP loops)"]
    assert "No ground truth: no errors." in page
    assert len(_images(page)) == 2  # trajectories and loops


def test_unreadable_method_folder_is_named_not_fatal(tmp_path):
    out = tmp_path / "cmp"
    gt = make_run(out / "fn")
    (out / "icp").mkdir()  # ran, but left no trajectory
    rows = [Row("fn", "ok", frames=600), Row("icp", "ok", frames=600)]
    page = write_comparison_report(out, rows, gt, "orchard").read_text()
    assert "LeGO-LOAM (ICP loops): not drawn:" in page and "no poses_kitti.txt" in page
    assert len(_images(page)) == 3


@pytest.fixture(scope="module")
def tiny_recording(tmp_path_factory):
    """A few scans of a simulated orchard drive with ground truth, as a KITTI folder."""
    from legofn.sim import simulate, write_kitti

    out = tmp_path_factory.mktemp("sim") / "demo"
    write_kitti(simulate(scenario="demo", sensor="rs16", seed=5, frames=20), out)
    return out


def test_compare_report_renders_in_headless_chromium(tiny_recording, tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", str(tiny_recording), "--methods", "none,icp", "--out", str(out),
            "--", "--sensor", "rs16"]  # fmt: skip
    assert compare.main(build_parser().parse_args(argv)) == 0
    printed = capsys.readouterr().out
    assert f"report: {out / 'report.html'}" in printed
    page = (out / "report.html").read_text()
    names = [r[0] for r in _table_rows(page)]
    assert names == ["LeGO-LOAM (no loops)", "LeGO-LOAM (ICP loops)"]
    header = re.findall(r"<th>(.*?)</th>", page)
    for row in _table_rows(page):
        assert row[header.index("Status")] == "ok"
        assert float(row[header.index("RMSE (m)")]) < 0.5  # 20 scans: centimetres
        assert abs(float(row[header.index("Sim(3) Scale")]) - 1.0) < 0.05
    assert len(_images(page)) == 3

    shot = tmp_path / "shot.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
           "--window-size=1200,3000", f"--screenshot={shot}", "--virtual-time-budget=5000",
           (out / "report.html").as_uri()]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert shot.is_file(), r.stderr[-2000:]
    assert _non_background_fraction(shot) > 0.05  # table and figures, not a blank page


@pytest.fixture(autouse=True)
def _no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
