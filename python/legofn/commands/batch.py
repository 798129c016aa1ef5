"""`legofn batch PLAN.yaml`: every recording x variant of a plan, one Ray task per run."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from legofn.commands import add_command
from legofn.errors import InputError


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "batch",
        "run every recording x variant of a YAML plan on Ray (this machine or a cluster)",
        "legofn batch plan.yaml --out runs/weekly --address auto",
        description=textwrap.fill(
            "Reads the plan (recordings: paths or globs with sensor, gt, topic; variants: loop "
            "method and config overrides; see the README), runs each recording x variant as one "
            "Ray task that writes a normal run folder OUT/<recording>/<variant>/, skips runs "
            "already finished with the same configuration, and writes OUT/table.csv, "
            "OUT/table.md and OUT/index.html. Every worker must see the recordings and OUT at "
            "the same paths (a shared filesystem).",
            88,
        ),
    )
    p.add_argument("plan", help="plan file (YAML)")
    p.add_argument(
        "--address",
        help="Ray cluster to join: 'auto' (the one this machine is part of) or HOST:PORT; "
        "default: start a local Ray with this machine's cores",
    )
    p.add_argument("--out", help="output folder (default runs/batch-<plan name>)")
    p.add_argument(
        "--cpus-per-task",
        type=_positive,
        default=1.0,
        metavar="N",
        help="cores each run gets (default 1)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def main(args: argparse.Namespace) -> int:
    from legofn.batch import run_batch

    plan = Path(args.plan)
    if not plan.is_file():
        raise InputError(plan, "no such plan file")
    out = Path(args.out or f"runs/batch-{plan.stem}")
    rows, interrupted, paths = run_batch(
        plan,
        out,
        address=args.address,
        cpus_per_task=args.cpus_per_task,
        progress=not args.quiet,
    )
    print_outcome("legofn batch", rows, paths)
    if interrupted:
        return 130
    return 1 if any(r["error"] for r in rows) else 0


def print_outcome(prog: str, rows: list[dict], paths: dict) -> None:
    statuses = ("ok", "skipped", "failed", "interrupted")
    count = {s: sum(r["status"] == s for r in rows) for s in statuses}
    line = (
        f"{prog}: {len(rows)} runs: {count['ok']} ran, {count['skipped']} already finished, "
        f"{count['failed']} failed"
    )
    if count["interrupted"]:
        line += f", {count['interrupted']} interrupted (not run or not finished)"
    print(line)
    for r in rows:
        if r["status"] == "failed":
            print(f"  {r['recording']}/{r['variant']}: {r['error']}")
    print(f"tables: {paths['csv']}, {paths['md']}")
    print(f"index:  {paths['html']}")
    sys.stdout.flush()
