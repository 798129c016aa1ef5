"""`legofn compare DATA --methods ... --ray`: the comparison's runs as batch tasks on Ray, one
recording x the methods (ours and the peers), into the same OUT/<method>/ folders as without
--ray."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from legofn.batch.plan import LOOP_METHODS, Recording, Variant
from legofn.batch.task import make_task, row_from
from legofn.errors import InputError, LegofnError
from legofn.peers import missing_reason


def compare_on_ray(args: argparse.Namespace, methods: list[str], run_args: list[str]) -> int:
    from legofn.batch.engine import run_tasks
    from legofn.batch.results import write_results
    from legofn.commands.batch import print_outcome

    data = Path(args.data)
    if not data.exists():
        raise InputError(data, "no such file or folder")
    gt = None
    if args.gt:
        if not Path(args.gt).is_file():
            raise InputError(args.gt, "no such ground-truth file")
        gt = str(Path(args.gt).resolve())
    out = Path(args.out or f"runs/compare-{data.stem}").resolve()
    name = data.resolve().name
    rec = Recording(name=name, path=str(data.resolve()), group=name, gt=gt)
    tasks, skipped = [], []
    for m in methods:
        peer = None if m in LOOP_METHODS else m
        variant = Variant(name=m, loop="none" if peer else m, peer=peer)
        task = make_task(rec, variant, out / m, report=args.reports, extra_run_args=tuple(run_args))
        reason = missing_reason(peer) if peer else None
        if reason:  # as without --ray: a peer that is not installed is skipped, not failed
            skipped.append({**row_from(task, None, reason), "status": "skipped"})
        else:
            tasks.append(task)
    rows, interrupted = run_tasks(tasks, os.environ.get("RAY_ADDRESS") or None)
    if args.align != "se3":
        for task, row in zip(tasks, rows, strict=True):
            _realign(task, row, gt, args.align)
    rows += skipped
    paths = write_results(rows, out, title=f"legofn compare {name}")
    print(paths["md"].read_text())
    print_outcome("legofn compare", rows, paths)
    print(f"legofn compare: done on Ray ({len(tasks)} runs)", file=sys.stderr)
    if interrupted:
        return 130
    return 1 if any(r["status"] == "failed" for r in rows) else 0


def _realign(task, row: dict, gt: str | None, align: str) -> None:
    """ATE with compare's --align instead of the run's default SE(3) alignment."""
    from legofn.eval import evaluate_run

    run_dir = Path(task.out_dir)
    gt_path = gt or run_dir / "gt_poses_kitti.txt"
    if row["error"] or not Path(gt_path).is_file():
        return
    try:
        ate = evaluate_run(run_dir, gt_path, align)
    except LegofnError as e:
        row["error"] = f"not evaluated: {e}"
        return
    row["rmse_m"], row["std_m"] = ate["rmse"], ate["std"]
