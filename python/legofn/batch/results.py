"""The batch's results: OUT/table.csv (one row per run, full precision, an `error` column empty
for runs that worked), OUT/table.md (the paper's Table 1 per recording, then mean +- std over
seeds) and OUT/index.html (every run, linking its report)."""

from __future__ import annotations

import csv
import html
import math
import os
from collections import defaultdict
from pathlib import Path

from legofn.eval.table import ALGORITHM_NAMES
from legofn.runner import atomic_write_text

# (key, Table 1 title, decimals)
METRICS = [
    ("path_length_m", "Path Length (m)", 3),
    ("time_s", "Time Consumption (s)", 3),
    ("cpu_percent", "CPU Occupancy (%)", 0),
    ("rmse_m", "RMSE (m)", 3),
    ("std_m", "STD (m)", 3),
    ("frames", "Frames", 0),
    ("scans_per_s", "Scans/s", 1),
    ("loops_accepted", "Loops", 0),
]
CSV_COLUMNS = [
    "recording",
    "variant",
    "method",
    "seed",
    *[k for k, _, _ in METRICS],
    "status",
    "error",
    "out_dir",
]


def write_results(rows: list[dict], out: Path, title: str = "") -> dict[str, Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "table.csv", "md": out / "table.md", "html": out / "index.html"}
    write_csv(rows, paths["csv"])
    atomic_write_text(paths["md"], format_markdown(rows, title))
    atomic_write_text(paths["html"], format_index(rows, out, title))
    return paths


def write_csv(rows: list[dict], path: Path) -> None:
    lines: list[list] = [CSV_COLUMNS]
    for r in rows:
        lines.append(["" if r.get(k) is None else r.get(k) for k in CSV_COLUMNS])
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        csv.writer(f).writerows(lines)
    os.replace(tmp, path)


def _cell(value, decimals: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float | int) and not isinstance(value, bool):
        return f"{float(value):.{decimals}f}"
    return str(value)


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _algorithm(row: dict) -> str:
    name = ALGORITHM_NAMES.get(row["method"], row["method"])
    return name if row["variant"] == row["method"] else f"{name} [{row['variant']}]"


def format_markdown(rows: list[dict], title: str = "") -> str:
    header = ["Algorithm", *[t for _, t, _ in METRICS], "Status", "error"]
    align = "|---|" + "---:|" * len(METRICS) + "---|---|"
    lines = [f"# {title}", ""] if title else []
    by_recording: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_recording[r["recording"]].append(r)
    for recording, group in by_recording.items():
        lines += [f"**{recording}**", "", "| " + " | ".join(header) + " |", align]
        for r in group:
            cells = [_cell(r.get(k), d) for k, _, d in METRICS]
            lines.append(
                "| " + " | ".join([_md(_algorithm(r)), *cells, r["status"], _md(r["error"])]) + " |"
            )
        lines.append("")
    seeded = seed_statistics(rows)
    if seeded:
        lines += ["**Mean +- std over seeds**", ""]
        lines.append(
            "| Recordings | Algorithm | Seeds | "
            + " | ".join(t for _, t, _ in METRICS)
            + " | Failed |"
        )
        lines.append("|---|---|---:|" + "---:|" * len(METRICS) + "---:|")
        for s in seeded:
            cells = [_mean_std(s["stats"].get(k), d) for k, _, d in METRICS]
            lines.append(
                f"| {_md(s['group'])} | {_md(_algorithm(s))} | {s['seeds']} | "
                + " | ".join(cells)
                + f" | {s['failed']} |"
            )
        lines.append("")
    return "\n".join(lines)


def _mean_std(stat: tuple[float, float] | None, decimals: int) -> str:
    if stat is None:
        return "-"
    mean, std = stat
    return f"{mean:.{decimals}f} +- {std:.{decimals}f}"


def seed_statistics(rows: list[dict]) -> list[dict]:
    """Per (recording group, variant) over its seeds: mean and population std of each metric
    over the runs that worked; only groups that have seeds."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        if r.get("seed") is not None:
            groups[(r["group"], r["variant"])].append(r)
    out = []
    for (group, variant), members in groups.items():
        good = [r for r in members if not r["error"]]
        stats = {}
        for key, _, _ in METRICS:
            values = [float(r[key]) for r in good if r.get(key) is not None]
            if values:
                mean = sum(values) / len(values)
                var = sum((v - mean) ** 2 for v in values) / len(values)
                stats[key] = (mean, math.sqrt(var))
        out.append(
            {
                "group": group,
                "variant": variant,
                "method": members[0]["method"],
                "seeds": len(good),
                "failed": len(members) - len(good),
                "stats": stats,
            }
        )
    return out


def format_index(rows: list[dict], out: Path, title: str = "") -> str:
    """One page linking every run's report (or its folder when it has none)."""
    title = title or "legofn batch"
    head = "".join(
        f"<th>{html.escape(t)}</th>"
        for t in ["Recording", "Variant", *[t for _, t, _ in METRICS], "Status", "Error"]
    )
    body = []
    for r in rows:
        run_dir = Path(r["out_dir"])
        target = Path(r["report"]) if r.get("report") else run_dir
        link = _relative(target, out)
        cells = [
            html.escape(r["recording"]),
            f'<a href="{html.escape(link)}">{html.escape(r["variant"])}</a>',
            *[html.escape(_cell(r.get(k), d)) for k, _, d in METRICS],
            html.escape(r["status"]),
            html.escape(r["error"]),
        ]
        cls = ' class="failed"' if r["error"] else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    style = (
        "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "td:nth-child(-n+2),td:nth-last-child(-n+2){text-align:left}"
        "tr.failed{background:#fdd}"
    )
    return (
        '<!DOCTYPE html>\n<html><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{style}</style></head><body>\n"
        f"<h1>{html.escape(title)}</h1>\n<p>{len(rows)} runs; tables: "
        '<a href="table.md">table.md</a>, <a href="table.csv">table.csv</a></p>\n'
        f"<table><tr>{head}</tr>\n" + "\n".join(body) + "\n</table></body></html>\n"
    )


def _relative(target: Path, out: Path) -> str:
    try:
        return Path(os.path.relpath(target, out)).as_posix()
    except ValueError:
        return target.as_uri()
