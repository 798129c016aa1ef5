"""Many recordings x many variants on Ray: `legofn batch PLAN.yaml` and `legofn compare --ray`.

plan.py reads and checks the plan, task.py is one run (the code of `legofn run`, in whichever
process Ray gives it), engine.py submits the tasks and collects their rows, results.py writes
the tables and the index page."""

from __future__ import annotations

from pathlib import Path

from legofn.batch.plan import Plan, load_plan, parse_plan
from legofn.batch.task import Task, tasks_for_plan

__all__ = ["Plan", "Task", "load_plan", "parse_plan", "run_batch", "tasks_for_plan"]


def run_batch(
    plan_path: str | Path,
    out: str | Path,
    address: str | None = None,
    cpus_per_task: float = 1,
    progress: bool = True,
) -> tuple[list[dict], bool, dict[str, Path]]:
    """Runs a plan; returns the rows, whether it was interrupted, and the written tables."""
    from legofn.batch.engine import run_tasks
    from legofn.batch.results import write_results

    plan = load_plan(plan_path)
    out = Path(out).resolve()
    tasks = tasks_for_plan(plan, out)
    rows, interrupted = run_tasks(tasks, address, cpus_per_task, progress)
    paths = write_results(rows, out, title=f"legofn batch {Path(plan_path).name}")
    return rows, interrupted, paths
