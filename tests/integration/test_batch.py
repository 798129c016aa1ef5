"""`legofn batch` end to end on a two-node Ray cluster on 127.0.0.1 that the test starts and
stops: the same poses, bit for bit, as serial `legofn run`, an error row for a corrupt recording
while the others finish, and a second run of the plan that runs nothing again. Plan checking,
which needs no Ray, is tested in tests/unit/test_batch_plan.py."""

from __future__ import annotations

import csv
import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import yaml
from legofn.cli import main as cli_main

FRAMES = 45  # scans per simulated recording: small, but enough for the loop variants to run


# ------------------------------------------------------- two-node cluster on 127.0.0.1 ----

RAY = Path(sys.executable).with_name("ray")
# Ray turns 127.0.0.1 and localhost into the machine's outward address (so that other machines
# can join); another loopback address it leaves alone. The head is on 127.0.0.2, the second node
# finds 127.0.0.1 as its own address from there: every connection stays on the loopback range.
HEAD_IP = "127.0.0.2"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_env() -> dict:
    # Ray's token authentication: a token made for this cluster, given to its processes and to
    # the batch driver through the environment (no file in the home folder).
    return {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_TOKEN": _TOKEN}


_TOKEN = secrets.token_hex(32)


def _ray(*args: str, timeout: float = 120) -> None:
    result = subprocess.run(
        [str(RAY), *args],
        env=_ray_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    assert result.returncode == 0, f"ray {' '.join(args)}:\n{result.stdout}\n{result.stderr}"


@pytest.fixture(scope="module")
def cluster():
    """Head and a second node, one CPU each, on the loopback; stopped whatever happens."""
    pytest.importorskip("ray")
    if not RAY.is_file():
        pytest.skip(f"no ray command beside {sys.executable}")
    port = _free_port()
    temp = Path(tempfile.mkdtemp(prefix="rb", dir="/tmp"))  # short: Ray's socket paths
    try:
        _ray(
            "start",
            "--head",
            f"--port={port}",
            f"--node-ip-address={HEAD_IP}",
            "--num-cpus=1",
            "--include-dashboard=false",
            "--disable-usage-stats",
            f"--temp-dir={temp / 'h'}",
        )
        _ray(
            "start",
            f"--address={HEAD_IP}:{port}",
            "--num-cpus=1",
            "--disable-usage-stats",
            f"--temp-dir={temp / 'n'}",
        )
        yield f"{HEAD_IP}:{port}"
    finally:
        subprocess.run([str(RAY), "stop", "--force"], capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """Three small simulated recordings and a corrupt copy of one (a truncated scan)."""
    root = tmp_path_factory.mktemp("rec")
    for seed in range(3):
        code = cli_main(
            [
                "simulate",
                "--scenario",
                "demo",
                "--seed",
                str(seed),
                "--frames",
                str(FRAMES),
                "--out",
                str(root / f"demo-seed{seed}"),
            ]
        )
        assert code == 0
    bad = root / "corrupt"
    shutil.copytree(root / "demo-seed0", bad)
    scan = sorted((bad / "velodyne").glob("*.bin"))[FRAMES // 2]
    scan.write_bytes(scan.read_bytes()[:1001])  # not a whole number of points
    return root


def _batch(plan: Path, out: Path, address: str) -> tuple[int, list[dict]]:
    cmd = [
        sys.executable,
        "-m",
        "legofn",
        "batch",
        str(plan),
        "--out",
        str(out),
        "--address",
        address,
        "--quiet",
    ]
    result = subprocess.run(
        cmd, env=_ray_env(), capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL
    )
    assert result.returncode in (0, 1), result.stderr[-3000:]
    with (out / "table.csv").open() as f:
        return result.returncode, list(csv.DictReader(f))


def test_batch_on_two_nodes_matches_serial_runs_and_resumes(cluster, recordings, tmp_path):
    plan = tmp_path / "plan.yaml"
    plan.write_text(
        yaml.safe_dump(
            {
                "recordings": [
                    {
                        "path": str(recordings / "demo-seed{seed}"),
                        "seeds": [0, 1, 2],
                        "sensor": "rs16",
                    },
                    {"path": str(recordings / "corrupt"), "sensor": "rs16"},
                ],
                "variants": [{"loop": "none"}, {"loop": "icp"}],
                "report": False,
            }
        )
    )
    out = tmp_path / "out"
    code, rows = _batch(plan, out, cluster)
    assert code == 1  # one recording failed
    by_run = {(r["recording"], r["variant"]): r for r in rows}
    assert len(rows) == 8
    for method in ("none", "icp"):
        bad = by_run[("corrupt", method)]
        assert bad["status"] == "failed"
        assert ".bin" in bad["error"] and "multiple of 16" in bad["error"]
    good = [r for r in rows if r["recording"] != "corrupt"]
    assert all(r["status"] == "ok" and r["error"] == "" for r in good), good
    assert all(int(r["frames"]) == FRAMES for r in good)
    nodes = {
        json.loads((Path(r["out_dir"]) / "summary.json").read_text())["batch_node"] for r in good
    }
    assert len(nodes) == 2, "the runs should spread over both nodes"

    # serial `legofn run`, same arguments: the same poses, byte for byte
    for r in good:
        serial = tmp_path / "serial" / r["recording"] / r["variant"]
        argv = [
            "run",
            str(recordings / r["recording"]),
            "--sensor",
            "rs16",
            "--loop",
            r["variant"],
            "--out",
            str(serial),
            "--quiet",
            "--no-report",
        ]
        assert cli_main(argv) == 0
        for name in ("poses_kitti.txt", "poses_tum.txt"):
            batch_bytes = (Path(r["out_dir"]) / name).read_bytes()
            assert batch_bytes == (serial / name).read_bytes(), (r["out_dir"], name)

    md = (out / "table.md").read_text()
    assert "**Mean +- std over seeds**" in md and "demo-seed*" in md
    index = (out / "index.html").read_text()
    assert all(f'href="{r["recording"]}/{r["variant"]}"' in index for r in rows)

    # the same plan again: every finished run is skipped, untouched; the corrupt one fails again
    stamps = {
        r["out_dir"]: (Path(r["out_dir"]) / "poses_kitti.txt").stat().st_mtime_ns for r in good
    }
    code, again = _batch(plan, out, cluster)
    assert code == 1
    statuses = {(r["recording"], r["variant"]): r["status"] for r in again}
    assert [s for k, s in statuses.items() if k[0] != "corrupt"] == ["skipped"] * 6
    assert statuses[("corrupt", "none")] == statuses[("corrupt", "icp")] == "failed"
    for r in again:
        if r["status"] == "skipped":
            assert (Path(r["out_dir"]) / "poses_kitti.txt").stat().st_mtime_ns == stamps[
                r["out_dir"]
            ]
            assert r["path_length_m"] == by_run[(r["recording"], r["variant"])]["path_length_m"]


def _dies(marker_dir: Path, deaths: int):
    """A task function that kills its worker process on its first `deaths` attempts."""

    def run(task):
        import os
        from pathlib import Path

        from legofn.batch.task import run_task

        marker = Path(marker_dir) / f"{Path(task.out_dir).name}.attempts"
        attempt = int(marker.read_text()) if marker.exists() else 0
        marker.write_text(str(attempt + 1))
        if attempt < deaths:
            os._exit(1)
        return run_task(task)

    return run


def test_a_dead_worker_is_retried_once(cluster, recordings, tmp_path, monkeypatch):
    from legofn.batch.engine import run_tasks
    from legofn.batch.plan import Recording, Variant
    from legofn.batch.task import make_task

    monkeypatch.setenv("RAY_AUTH_TOKEN", _TOKEN)
    rec = Recording(
        name="r", path=str(recordings / "demo-seed1"), group="r", sensor="rs16", max_frames=20
    )
    tasks = [
        make_task(rec, Variant(name=name), tmp_path / name, report=False)
        for name in ("once", "twice")
    ]
    marks = tmp_path / "marks"
    marks.mkdir()
    (marks / "twice.attempts").write_text("-1")  # dies on its first two attempts
    rows, interrupted = run_tasks(tasks, cluster, progress=False, task_fn=_dies(marks, 1))
    assert not interrupted
    once, twice = rows
    assert once["status"] == "ok" and once["frames"] == 20
    assert (marks / "once.attempts").read_text() == "2"
    assert twice["status"] == "failed" and twice["error"].startswith("worker failed")
    assert (marks / "twice.attempts").read_text() == "1"  # two attempts, no third


def test_compare_ray_uses_the_batch_tasks(cluster, recordings, tmp_path):
    out = tmp_path / "cmp"
    cmd = [
        sys.executable,
        "-m",
        "legofn",
        "compare",
        str(recordings / "demo-seed2"),
        "--ray",
        "--methods",
        "none,icp,kiss-icp",
        "--out",
        str(out),
        "--",
        "--max-frames",
        "25",
        "--sensor",
        "rs16",
    ]
    env = {**_ray_env(), "RAY_ADDRESS": cluster}
    result = subprocess.run(
        cmd, env=env, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL
    )
    assert result.returncode == 0, result.stderr[-3000:]
    with (out / "table.csv").open() as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert rows["none"]["status"] == rows["icp"]["status"] == "ok"
    assert rows["none"]["frames"] == "25" and float(rows["none"]["rmse_m"]) >= 0
    from legofn.peers import missing_reason

    reason = missing_reason("kiss-icp")
    if reason:  # as without --ray, a peer that is not installed is skipped with the reason
        assert rows["kiss-icp"]["status"] == "skipped" and rows["kiss-icp"]["error"] == reason
    else:
        assert rows["kiss-icp"]["status"] == "ok" and rows["kiss-icp"]["frames"] == "25"
    assert len((out / "icp" / "poses_kitti.txt").read_text().splitlines()) == 25


def test_a_peer_variant_runs_the_peer_or_names_what_is_missing(recordings, tmp_path):
    from legofn.batch.plan import Recording, Variant
    from legofn.batch.task import make_task, run_task
    from legofn.peers import missing_reason

    rec = Recording(name="r", path=str(recordings / "demo-seed0"), group="r", max_frames=15)
    task = make_task(rec, Variant(name="kiss", peer="kiss-icp"), tmp_path / "kiss", report=False)
    row = run_task(task)  # in this process: the task itself, without Ray
    reason = missing_reason("kiss-icp")
    if reason:
        assert row["status"] == "failed" and row["error"] == reason
    else:
        assert row["status"] == "ok" and row["frames"] == 15 and row["rmse_m"] is not None
