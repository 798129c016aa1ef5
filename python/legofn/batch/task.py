"""One batch task: one recording with one variant, run by the same code as `legofn run` into a
normal run folder. This module has no Ray in it: a Ray worker calls run_task, and so can a test.

What a task gets and gives back is small (paths, a few numbers): the recording is read from the
path every worker sees, and the run folder is written there too.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import socket
import sys
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from legofn.batch.plan import Plan, Recording, Variant, config_api

SUMMARY = "summary.json"
OVERRIDE = "batch_config.yaml"  # the variant's config overrides, given to `run --config`
LOG = "batch.log"  # what the run printed
INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Task:
    recording: str  # the recording's name (first folder level)
    variant: str  # the variant's name (second level)
    out_dir: str
    run_args: list[str]  # `legofn run` arguments after DATA, without --out and --config
    data: str
    config: dict = field(default_factory=dict)
    group: str = ""
    seed: int | None = None
    peer: str | None = None  # run this peer (legofn.peers) instead of `legofn run`
    config_hash: str = ""


def tasks_for_plan(plan: Plan, out: Path, extra_run_args: tuple[str, ...] = ()) -> list[Task]:
    """Every recording x variant, in plan order, each with its run folder and config hash."""
    out = Path(out).resolve()
    return [
        make_task(rec, var, out / rec.name / var.name, plan.report, extra_run_args)
        for rec in plan.recordings
        for var in plan.variants
    ]


def make_task(
    rec: Recording,
    var: Variant,
    out_dir: Path,
    report: bool = True,
    extra_run_args: tuple[str, ...] = (),
) -> Task:
    args = ["--loop", var.loop, "--quiet"]
    if rec.sensor:
        args += ["--sensor", rec.sensor]
    if rec.gt:
        args += ["--gt", rec.gt]
    if rec.topic:
        args += ["--topic", rec.topic]
    if rec.format:
        args += ["--format", rec.format]
    if rec.start:
        args += ["--start", str(rec.start)]
    if rec.max_frames is not None:
        args += ["--max-frames", str(rec.max_frames)]
    if var.loop_candidates:
        args += ["--loop-candidates", var.loop_candidates]
    if not var.dynamic_removal:
        args += ["--no-dynamic-removal"]
    if not report:
        args += ["--no-report"]
    args += list(extra_run_args)
    task = Task(
        recording=rec.name,
        variant=var.name,
        out_dir=str(out_dir),
        run_args=args,
        data=rec.path,
        config=dict(var.config),
        group=rec.group,
        seed=rec.seed,
        peer=var.peer,
    )
    return _with_hash(task)


def _with_hash(task: Task) -> Task:
    from dataclasses import replace

    return replace(task, config_hash=config_hash(task))


def config_hash(task: Task) -> str:
    """What decides a run's result: the data, the `run` arguments, the effective configuration
    (the defaults with the variant's overrides, so a changed default is a new run) and the
    package version."""
    import legofn

    default_config, merge_config = config_api()
    effective = merge_config(default_config(), task.config) if task.config else default_config()
    key = {
        "data": task.data,
        "run_args": task.run_args,
        "config": effective,
        "version": legofn.__version__,
        "peer": task.peer,
    }
    text = json.dumps(key, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def finished_summary(task: Task) -> dict | None:
    """The summary of a run already done with this task's config hash (not interrupted)."""
    path = Path(task.out_dir) / SUMMARY
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("config_hash") != task.config_hash:
        return None
    return None if summary.get("interrupted") else summary


def run_argv(task: Task) -> list[str]:
    argv = ["run", task.data, *task.run_args, "--out", task.out_dir]
    if task.config:
        argv += ["--config", str(Path(task.out_dir) / OVERRIDE)]
    return argv


def run_task(task: Task) -> dict:
    """Runs `legofn run` for the task in this process; returns the result row (small)."""
    out = Path(task.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # A summary left by an earlier run (another hash, or interrupted) must not pass for this one.
    (out / SUMMARY).unlink(missing_ok=True)
    if task.config:
        (out / OVERRIDE).write_text(yaml.safe_dump(task.config, sort_keys=False))
    error = None
    with (
        (out / LOG).open("w") as log,
        contextlib.redirect_stdout(log),
        contextlib.redirect_stderr(log),
    ):
        try:
            code = _run_peer(task) if task.peer else _run_command(run_argv(task))
            if code != 0:
                error = INTERRUPTED if code == 130 else f"legofn run exited {code}"
        except KeyboardInterrupt:
            error = INTERRUPTED
        except SystemExit as e:  # argparse rejected an argument: its message is in the log
            error = f"legofn run: bad arguments (exit {e.code}): {_last_line(out / LOG)}"
        except Exception as e:  # noqa: BLE001 - any failure is this recording's row, not the batch's
            error = _one_line(e)
            traceback.print_exc(file=log)
    return result_row(task, error=error)


def _parse_run_args(argv: list[str]) -> argparse.Namespace:
    from legofn.commands import run

    parser = argparse.ArgumentParser(prog="legofn")
    sub = parser.add_subparsers(dest="command")
    run.add_parser(sub)
    return parser.parse_args(argv)


def _run_command(argv: list[str]) -> int:
    from legofn.commands import run

    return int(run.main(_parse_run_args(argv)) or 0)


def _run_peer(task: Task) -> int:
    """A peer over the recording, with the `run` arguments it understands, then its ATE
    against the ground truth `legofn run` would use (the plan's gt, else the recording's)."""
    from legofn.commands.run import ground_truth_for_run
    from legofn.datasets import open_dataset
    from legofn.errors import LegofnError
    from legofn.eval import evaluate_run, load_trajectory
    from legofn.peers import run_peer_on_dataset
    from legofn.runner import write_summary

    args = _parse_run_args(run_argv(task))
    out = Path(task.out_dir)
    gt_traj = load_trajectory(args.gt) if args.gt else None
    summary = run_peer_on_dataset(
        task.peer, args.data, out, args.start, args.max_frames, format=args.format, topic=args.topic
    )
    summary["interrupted"] = False
    dataset = open_dataset(args.data, format=args.format, topic=args.topic)
    gt = ground_truth_for_run(args, dataset, gt_traj, out, summary["frames"])
    if gt:
        try:
            summary["ate"] = evaluate_run(out, gt)["ate"]
        except LegofnError as e:  # the run stays; only its accuracy is missing
            print(f"not evaluated: {e}")
    write_summary(out, summary)
    print(f"{task.peer}: {summary['frames']} scans in {summary['wall_time_s']:.1f} s")
    return 0


def result_row(task: Task, error: str | None = None, skipped: bool = False) -> dict:
    """The table's row for the task, read from its run folder; stamps the config hash into a
    successful run's summary.json (what makes it count as finished next time)."""
    from legofn.runner import write_summary

    out = Path(task.out_dir)
    summary = None
    if error is None:
        try:
            summary = json.loads((out / SUMMARY).read_text())
        except (OSError, ValueError) as e:
            error = f"no summary.json after the run ({e})"
    if summary is not None and summary.get("interrupted"):
        error = INTERRUPTED
    if summary is not None and error is None and not skipped:
        summary["config_hash"] = task.config_hash
        summary["batch_node"] = _node()
        write_summary(out, summary)
    return row_from(task, summary if error is None else None, error, skipped)


def row_from(task: Task, summary: dict | None, error: str | None, skipped: bool = False) -> dict:
    row = {
        "recording": task.recording,
        "variant": task.variant,
        "group": task.group or task.recording,
        "seed": task.seed,
        "method": _loop_of(task),
        "out_dir": task.out_dir,
        "status": _status(error, skipped),
        "error": error or "",
    }
    if summary:
        ate = summary.get("ate") or {}
        row.update(
            path_length_m=summary.get("path_length_m"),
            time_s=summary.get("wall_time_s"),
            cpu_percent=summary.get("cpu_percent"),
            rmse_m=ate.get("rmse"),
            std_m=ate.get("std"),
            frames=summary.get("frames"),
            scans_per_s=summary.get("scans_per_s"),
            loops_accepted=summary.get("loops_accepted"),
        )
    report = Path(task.out_dir) / "report.html"
    row["report"] = str(report) if summary and report.is_file() else ""
    return row


def _status(error: str | None, skipped: bool) -> str:
    if error == INTERRUPTED:
        return "interrupted"
    if error:
        return "failed"
    return "skipped" if skipped else "ok"


def _node() -> str:
    """The Ray node that ran the task (the host name outside Ray)."""
    ray = sys.modules.get("ray")
    try:
        if ray is not None and ray.is_initialized():
            return ray.get_runtime_context().get_node_id()
    except Exception:  # noqa: BLE001 - only a label
        pass
    return socket.gethostname()


def _loop_of(task: Task) -> str:
    if task.peer:
        return task.peer
    args = task.run_args
    return args[args.index("--loop") + 1] if "--loop" in args else "fn"


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    from legofn.errors import LegofnError

    return text if isinstance(e, LegofnError) else f"{type(e).__name__}: {text}"


def _last_line(path: Path) -> str:
    try:
        lines = [x.strip() for x in path.read_text(errors="replace").splitlines() if x.strip()]
    except OSError:
        return ""
    return lines[-1][:200] if lines else ""


def task_dict(task: Task) -> dict:
    return asdict(task)
