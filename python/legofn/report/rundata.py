"""What a report reads from a run folder: trajectory, loops, timing, summary, map."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.eval.run import load_run_estimate
from legofn.trajectory import Trajectory

LOOP_FIELDS = ("query", "match", "method", "fitness", "inliers", "accepted", "reason", "time_ms")


@dataclass
class RunData:
    run_dir: Path
    trajectory: Trajectory
    summary: dict = field(default_factory=dict)
    loops: list[dict] = field(default_factory=list)
    timing: dict[str, np.ndarray] = field(default_factory=dict)  # column -> per-scan values

    def accepted_rows(self) -> list[dict]:
        return [r for r in self.loops if _truthy(r["accepted"])]

    def accepted_loops(self) -> list[tuple[int, int]]:
        """(query, match) scan indices of the accepted loops."""
        return [(int(r["query"]), int(r["match"])) for r in self.accepted_rows()]


def read_run(run_dir: str | Path) -> RunData:
    run_dir = Path(run_dir)
    return RunData(
        run_dir=run_dir,
        trajectory=load_run_estimate(run_dir, stamped=False),
        summary=_read_summary(run_dir / "summary.json"),
        loops=_read_loops(run_dir / "loops.csv"),
        timing=_read_timing(run_dir / "timing.csv"),
    )


def _read_summary(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise InputError(path, f"not valid JSON (line {e.lineno})") from None


def _read_loops(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [k for k in ("query", "match", "accepted") if k not in (reader.fieldnames or [])]
        if missing:
            raise InputError(path, f"missing column(s) {', '.join(missing)}")
        return list(reader)


def _read_timing(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        return {}
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header:
            return {}
        rows = []
        for line_no, row in enumerate(reader, start=2):
            try:
                rows.append([float(v) if v != "" else np.nan for v in row])
            except ValueError:
                raise InputError(path, f"line {line_no}: not a number") from None
            if len(row) != len(header):
                raise InputError(path, f"line {line_no}: {len(row)} values for {len(header)}")
    values = np.asarray(rows, dtype=float).reshape(-1, len(header))
    return {name: values[:, i] for i, name in enumerate(header)}


def _truthy(value: str) -> bool:
    return str(value).strip().lower() in ("1", "true", "yes")
