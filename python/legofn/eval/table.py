"""The paper's Table 1 (path length, time, CPU occupancy, ATE RMSE and STD) for several methods,
with the Sim(3) scale and the length error per 100 m beside it, printed, and written as CSV and
Markdown."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

ALGORITHM_NAMES = {
    "fn": "LeGO-LOAM-FN",
    "icp": "LeGO-LOAM (ICP loops)",
    "gicp": "LeGO-LOAM (GICP loops)",
    "none": "LeGO-LOAM (no loops)",
    "kiss-icp": "KISS-ICP",
    "kiss-slam": "KISS-SLAM",
}

COLUMNS = [
    ("algorithm", "Algorithm"),
    ("path_length_m", "Path Length (m)"),
    ("time_s", "Time Consumption (s)"),
    ("cpu_percent", "CPU Occupancy (%)"),
    ("rmse_m", "RMSE (m)"),
    ("std_m", "STD (m)"),
    ("scale", "Sim(3) Scale"),
    ("length_error_m_per_100m", "Length Error (m/100 m)"),
    ("frames", "Frames"),
    ("scans_per_s", "Scans/s"),
    ("status", "Status"),
]
DECIMALS = {
    "path_length_m": 3,
    "time_s": 3,
    "cpu_percent": 0,
    "rmse_m": 3,
    "std_m": 3,
    "scale": 4,
    "length_error_m_per_100m": 2,
}


@dataclass
class Row:
    method: str
    status: str  # "ok", "failed: ...", "skipped: ..."
    path_length_m: float | None = None
    time_s: float | None = None
    cpu_percent: float | None = None  # CPU time / wall time, in % of one core
    rmse_m: float | None = None
    std_m: float | None = None  # the paper's eq. 11
    scale: float | None = None  # Sim(3) scale of the estimate onto the ground truth
    length_error_m_per_100m: float | None = None  # path length error, negative: too short
    frames: int | None = None

    @property
    def algorithm(self) -> str:
        return ALGORITHM_NAMES.get(self.method, self.method)

    @property
    def scans_per_s(self) -> float | None:
        if self.frames is None or not self.time_s:
            return None
        return self.frames / self.time_s

    def cells(self) -> list[str]:
        return [_cell(getattr(self, key), DECIMALS.get(key, 1)) for key, _ in COLUMNS]


def _cell(value, decimals: int) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{decimals}f}"
    return str(value)


def format_text(rows: list[Row]) -> str:
    header = [title for _, title in COLUMNS]
    body = [r.cells() for r in rows]
    widths = [max(len(x) for x in col) for col in zip(header, *body, strict=True)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) for cells in body]
    return "\n".join(lines)


def format_markdown(rows: list[Row], title: str = "") -> str:
    header = [title for _, title in COLUMNS]
    lines = [f"**{title}**", ""] if title else []
    lines.append("| " + " | ".join(header) + " |")
    text_columns = {"algorithm", "status"}
    lines.append("|" + "|".join("---" if k in text_columns else "---:" for k, _ in COLUMNS) + "|")
    lines += ["| " + " | ".join(r.cells()) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_csv(rows: list[Row], path: Path) -> None:
    """Full-precision values; empty cells for missing ones."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method"] + [key for key, _ in COLUMNS])
        for r in rows:
            values = [getattr(r, key) for key, _ in COLUMNS]
            w.writerow([r.method] + ["" if v is None else v for v in values])
