"""`legofn compare DATA --methods ...`: the paper's Table 1 for several methods on one recording."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from legofn.commands import add_command
from legofn.errors import InputError, LegofnError
from legofn.eval import ALIGNMENTS
from legofn.eval.benchmark import OUR_METHODS, add_accuracy, benchmark_method
from legofn.eval.table import Row, format_markdown, format_text, write_csv

DEFAULT_METHODS = "fn,icp,gicp,none"
RUN_GT_NAME = "gt_poses_kitti.txt"  # what `legofn run` writes when the data has ground truth


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "compare",
        "run several loop-closure methods and peers on one recording: the paper's Table 1",
        "legofn compare ../shared/data/kitti-raw-sfnd-seq --methods fn,icp,kiss-icp "
        "--out runs/cmp -- --max-frames 50",
        description=textwrap.fill(
            "Runs each method in its own process (`legofn run --loop M`, peers through "
            "`python -m legofn.peers`), measures wall time and CPU time the same way for all, and "
            "prints path length, time, CPU occupancy (% of one core), ATE RMSE and STD, the "
            "Sim(3) scale and the length error per 100 m. Writes table.csv, table.md and "
            "report.html (Table 1 and every method's trajectory, error over distance and loops) "
            "into --out. Arguments after `--` go to every `legofn run`.",
            88,
        ),
    )
    p.add_argument("data", help="recording, as for `legofn run`")
    _add_options(p)
    # everything after DATA; split in main() into our options and the arguments for `run`
    p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    return p


def _add_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--methods",
        default=DEFAULT_METHODS,
        help=f"comma-separated: {', '.join(OUR_METHODS)}, kiss-icp, kiss-slam "
        f"(default {DEFAULT_METHODS})",
    )
    p.add_argument("--gt", help="ground truth (default: the one `legofn run` finds in the data)")
    p.add_argument("--ray", action="store_true",
                   help="run the methods as Ray tasks, as `legofn batch` does (the cluster in "
                   "RAY_ADDRESS, else a local Ray)")  # fmt: skip
    p.add_argument("--out", help="folder for the runs and tables (default runs/compare-<data>)")
    p.add_argument("--align", choices=ALIGNMENTS, default="se3", help="ATE alignment")
    p.add_argument("--reports", action="store_true", help="write an HTML report per method")
    p.add_argument(
        "--no-report", action="store_true", help="do not write the comparison's report.html"
    )


def split_run_args(args: argparse.Namespace) -> list[str]:
    """Reads our options that followed DATA into args; returns the arguments for `legofn run`
    (those after `--`, and any option compare does not know)."""
    rest = list(getattr(args, "rest", None) or [])
    pre, post = (
        (rest[: rest.index("--")], rest[rest.index("--") + 1 :]) if "--" in rest else (rest, [])
    )
    options = argparse.ArgumentParser(add_help=False, prog="legofn compare")
    _add_options(options)
    options.set_defaults(
        **{k: getattr(args, k) for k in ("methods", "gt", "out", "align", "reports", "no_report")}
    )
    _, unknown = options.parse_known_args(pre, namespace=args)
    return unknown + post


def parse_methods(text: str) -> list[str]:
    from legofn.peers import PEERS

    methods = [m.strip() for m in text.split(",") if m.strip()]
    known = (*OUR_METHODS, *PEERS)
    unknown = [m for m in methods if m not in known]
    if unknown or not methods:
        raise InputError(None, f"unknown method(s) {', '.join(unknown) or '(none)'}; "
                         f"choose from {', '.join(known)}")  # fmt: skip
    return list(dict.fromkeys(methods))


def skip_reason(method: str) -> str | None:
    if method in OUR_METHODS:
        return None
    from legofn.peers import missing_reason

    return missing_reason(method)


def main(args: argparse.Namespace, command_for=None) -> int:
    run_args = split_run_args(args)
    methods = parse_methods(args.methods)
    if args.ray:
        from legofn.batch.compare import compare_on_ray

        return compare_on_ray(args, methods, run_args)
    data = str(args.data)
    if not Path(data).exists():
        raise InputError(data, "no such file or folder")
    if args.gt and not Path(args.gt).is_file():
        raise InputError(args.gt, "no such ground-truth file")
    out = Path(args.out or f"runs/compare-{Path(data).stem}")
    out.mkdir(parents=True, exist_ok=True)
    extra = {"command_for": command_for} if command_for else {}

    rows: list[Row] = []
    for method in methods:
        print(f"legofn compare: {method} ...", file=sys.stderr, flush=True)
        row = benchmark_method(method, data, out / method, run_args, skip_reason=skip_reason,
                               **extra)  # fmt: skip
        print(f"legofn compare: {method}: {row.status}", file=sys.stderr, flush=True)
        rows.append(row)

    gt = args.gt or _ground_truth_of_runs(out, methods)
    if gt:
        for row in rows:
            add_accuracy(row, out / row.method, gt, args.align)
    if args.reports:
        from legofn.report import write_report

        for row in rows:
            if row.status == "ok":
                write_report(out / row.method, gt)

    title = f"{Path(data).name}" + (f" (ground truth {Path(gt).name})" if gt else "")
    write_csv(rows, out / "table.csv")
    (out / "table.md").write_text(format_markdown(rows, title))
    print(format_text(rows))
    print(f"tables: {out / 'table.csv'}, {out / 'table.md'}")
    if not args.no_report:
        from legofn.report import write_comparison_report

        try:  # the tables are written: a report that fails loses nothing
            report = write_comparison_report(out, rows, gt, title, args.align)
            print(f"report: {report}")
        except LegofnError as e:
            print(f"legofn compare: warning: no report: {e}", file=sys.stderr)
    return 1 if any(r.status.startswith("failed") for r in rows) else 0


def _ground_truth_of_runs(out: Path, methods: list[str]) -> str | None:
    for method in methods:
        candidate = out / method / RUN_GT_NAME
        if candidate.is_file():
            return str(candidate)
    return None
