"""Runs several methods on the same recording, each in its own process, and measures them the
same way: wall time around the child, CPU time from the RUSAGE_CHILDREN delta of that child,
CPU occupancy = CPU time / wall time in % of one core (the paper's Table 1)."""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from legofn.errors import LegofnError
from legofn.eval.run import evaluate_run, load_run_estimate
from legofn.eval.table import Row
from legofn.trajectory import path_length_m

OUR_METHODS = ("fn", "icp", "gicp", "none")
# arguments of `legofn run` that a peer understands too (each takes one value)
PEER_RUN_ARGS = ("--start", "--max-frames", "--format", "--topic")

CommandFor = Callable[[str, str, Path, Sequence[str]], list[str]]


def default_command(method: str, data: str, out_dir: Path, run_args: Sequence[str]) -> list[str]:
    """The child process for one method: ours through `legofn run`, peers via legofn.peers."""
    if method in OUR_METHODS:
        return [sys.executable, "-m", "legofn", "run", data, "--loop", method,
                "--out", str(out_dir), "--no-report", "--quiet", *run_args]  # fmt: skip
    return [sys.executable, "-m", "legofn.peers", method, data, "--out", str(out_dir),
            *_peer_args(run_args)]  # fmt: skip


def _peer_args(run_args: Sequence[str]) -> list[str]:
    kept, i = [], 0
    while i < len(run_args):
        arg = run_args[i]
        name = arg.split("=", 1)[0]
        if name in PEER_RUN_ARGS:
            takes_next = "=" not in arg and i + 1 < len(run_args)
            kept += [arg, run_args[i + 1]] if takes_next else [arg]
            i += 2 if takes_next else 1
        else:
            i += 1
    return kept


@dataclass(frozen=True)
class Measurement:
    returncode: int
    wall_time_s: float
    cpu_time_s: float

    @property
    def cpu_percent(self) -> float:
        return 100.0 * self.cpu_time_s / self.wall_time_s if self.wall_time_s > 0 else 0.0


def measure(cmd: list[str], log_path: Path) -> Measurement:
    """Runs cmd to completion (output to log_path) and measures it. Children run one at a time,
    so the RUSAGE_CHILDREN delta is exactly this child's (and its own waited children's)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with log_path.open("w") as log:
        code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return Measurement(code.returncode, wall, cpu)


def benchmark_method(
    method: str,
    data: str,
    out_dir: Path,
    run_args: Sequence[str] = (),
    command_for: CommandFor = default_command,
    skip_reason: Callable[[str], str | None] | None = None,
) -> Row:
    """One Table 1 row without accuracy: runs the method and measures it and its path."""
    reason = skip_reason(method) if skip_reason else None
    if reason:
        return Row(method, f"skipped: {reason}")
    out_dir.mkdir(parents=True, exist_ok=True)
    log = out_dir.parent / f"{out_dir.name}.log"
    m = measure(command_for(method, data, out_dir, run_args), log)
    row = Row(method, "ok", time_s=m.wall_time_s, cpu_percent=m.cpu_percent)
    if m.returncode != 0:
        row.status = f"failed: exit {m.returncode}: {_last_line(log)}"
        return row
    try:
        est = load_run_estimate(out_dir, stamped=False)
        row.frames = len(est)
        row.path_length_m = path_length_m(est.positions_m)
    except LegofnError as e:
        row.status = f"failed: {e}"
    _record(out_dir, m, row)
    return row


def add_accuracy(row: Row, out_dir: Path, gt_path: str | Path, align: str = "se3") -> Row:
    """Fills the row's ATE RMSE and STD (eq. 10-11), Sim(3) scale and length error from the run
    folder against gt_path."""
    if row.status != "ok":
        return row
    try:
        ate = evaluate_run(out_dir, gt_path, align)
    except LegofnError as e:
        row.status = f"not evaluated: {e}"
        return row
    row.rmse_m, row.std_m = ate["rmse"], ate["std"]
    row.scale, row.length_error_m_per_100m = ate["sim3_scale"], ate["length_error_m_per_100m"]
    record_path = out_dir / "compare.json"
    if record_path.is_file():
        record = json.loads(record_path.read_text())
        record.update(rmse_m=row.rmse_m, std_m=row.std_m, scale=row.scale,
                      length_error_m_per_100m=row.length_error_m_per_100m,
                      gt_path=str(gt_path))  # fmt: skip
        record_path.write_text(json.dumps(record, indent=2) + "\n")
    return row


def _record(out_dir: Path, m: Measurement, row: Row) -> None:
    """Keeps the comparison's own measurement beside the run (the run's summary is its own)."""
    record = {
        "wall_time_s": m.wall_time_s,
        "cpu_time_s": m.cpu_time_s,
        "cpu_percent": m.cpu_percent,
        "frames": row.frames,
        "path_length_m": row.path_length_m,
        "status": row.status,
    }
    (out_dir / "compare.json").write_text(json.dumps(record, indent=2) + "\n")


def _last_line(log: Path) -> str:
    lines = [x.strip() for x in log.read_text(errors="replace").splitlines() if x.strip()]
    return lines[-1][:200] if lines else "no output"
