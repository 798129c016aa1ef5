"""Running batch tasks on Ray: one Ray task per run, each writing its run folder on the shared
path; the driver gets back only the small result rows.

Finished runs (summary.json with the task's config hash) are not submitted again. A worker that
dies has its task retried once (Ray's max_retries); a run that fails is its row's error and the
others go on. Ctrl-C cancels what is still running and keeps every finished run.
"""

from __future__ import annotations

import logging
import os
import secrets
import socket
import sys
from collections.abc import Sequence

from legofn.batch.task import INTERRUPTED, Task, finished_summary, row_from, run_task
from legofn.errors import InputError

WAIT_S = 0.5  # how often the driver wakes up to notice Ctrl-C
PROBE_S = 10.0  # how long to wait for the cluster's address to answer


def connect(address: str | None):
    """Joins the cluster at address ('auto': the one this machine belongs to), or starts a
    local Ray with this machine's cores on 127.0.0.1. Returns whether this call started Ray
    (and so must shut it down)."""
    if not address:
        _local_only()
    ray = import_ray()
    if ray.is_initialized():
        return False
    if address and address != "auto":
        _probe(address)
    quiet = {"logging_level": logging.WARNING, "log_to_driver": False}
    try:
        if address:
            ray.init(address=address, **quiet)
        else:
            # address="local": a new Ray on this machine even if RAY_ADDRESS is set.
            ray.init(
                address="local",
                num_cpus=os.cpu_count() or 1,
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                **quiet,
            )
    except Exception as e:  # noqa: BLE001 - Ray raises many kinds; all mean the same here
        where = f"--address {address}" if address else "local Ray"
        raise InputError(None, f"{where}: cannot start or join Ray ({_one_line(e)})") from None
    return True


def _probe(address: str) -> None:
    """Fails at once when nothing listens at HOST:PORT (Ray itself would retry for minutes)."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise InputError(None, f"--address {address}: expected HOST:PORT or auto")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=PROBE_S):
            pass
    except OSError as e:
        raise InputError(
            None,
            f"--address {address}: no Ray cluster answers there ({e}); "
            "start one with `ray start --head`",
        ) from None


_LOCAL_ENV = ("RAY_AUTH_TOKEN", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")
_saved_env: list[dict] = []


def _restore_env() -> None:
    """Undoes _local_only's environment once its Ray is shut down."""
    while _saved_env:
        for key, value in _saved_env.pop().items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    constants = sys.modules.get("ray._private.ray_constants")
    if constants is not None and hasattr(constants, "ENABLE_RAY_CLUSTER"):
        value = os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")
        default = not getattr(constants, "IS_WINDOWS_OR_OSX", False)
        constants.ENABLE_RAY_CLUSTER = default if value is None else value.lower() in ("1", "true")


def _local_only() -> None:
    """A Ray of this machine alone. Ray turns 127.0.0.1 into the machine's outward address
    unless it is told that no other node will join (its switch for single-machine platforms),
    and a token (required by Ray's default token authentication) made for this Ray only, kept
    in the environment of the processes it starts rather than in a file."""
    saved = {k: os.environ.get(k) for k in _LOCAL_ENV}
    os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(32))
    os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    _saved_env.append(saved)
    constants = sys.modules.get("ray._private.ray_constants")
    if constants is not None and hasattr(constants, "ENABLE_RAY_CLUSTER"):
        constants.ENABLE_RAY_CLUSTER = False  # read when ray was imported


def import_ray():
    try:
        import ray
    except ImportError:
        raise InputError(
            None, "Ray is not installed: pip install 'lego-loam-fn[batch]' (or pip install ray)"
        ) from None
    return ray


def _check_cpus(cpus_per_task: float) -> None:
    import ray

    largest = max(
        (n.get("Resources", {}).get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")),
        default=0.0,
    )
    if cpus_per_task > largest:
        raise InputError(
            None,
            f"--cpus-per-task {cpus_per_task:g}: no node of the cluster has "
            f"that many CPUs (the largest has {largest:g})",
        )


def run_tasks(
    tasks: Sequence[Task],
    address: str | None = None,
    cpus_per_task: float = 1,
    progress: bool = True,
    task_fn=run_task,
) -> tuple[list[dict], bool]:
    """Runs the tasks not finished yet on Ray (task_fn: what a worker calls with a Task).
    Returns one row per task (in task order) and whether the batch was interrupted (rows of
    runs that did not finish say so)."""
    rows: list[dict | None] = [None] * len(tasks)
    todo = []
    for i, task in enumerate(tasks):
        summary = finished_summary(task)
        if summary is not None:
            rows[i] = row_from(task, summary, None, skipped=True)
        else:
            todo.append(i)
    interrupted = False
    if todo:
        interrupted = _submit_and_collect(
            tasks, todo, rows, address, cpus_per_task, progress, len(tasks) - len(todo), task_fn
        )
    for i, task in enumerate(tasks):
        if rows[i] is None:
            rows[i] = row_from(task, None, INTERRUPTED)
    return [r for r in rows if r is not None], interrupted


def _submit_and_collect(
    tasks, todo, rows, address, cpus_per_task, progress, skipped, task_fn
) -> bool:
    from tqdm import tqdm

    bar = None
    pending: dict = {}
    started = False
    try:
        if not address and cpus_per_task > (os.cpu_count() or 1):
            raise InputError(
                None, f"--cpus-per-task {cpus_per_task:g}: this machine has {os.cpu_count()} cores"
            )
        started = connect(address)
        import ray

        _check_cpus(cpus_per_task)
        remote = ray.remote(task_fn).options(
            num_cpus=cpus_per_task, max_retries=1, retry_exceptions=False, name="legofn-run"
        )
        pending = {remote.remote(tasks[i]): i for i in todo}
        bar = tqdm(
            total=len(tasks),
            initial=skipped,
            unit="run",
            disable=not progress,
            dynamic_ncols=True,
            file=sys.stderr,
            desc="legofn batch",
        )
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=WAIT_S)
            for ref in done:
                i = pending.pop(ref)
                rows[i] = _get(ref, tasks[i])
                bar.update(1)
                if rows[i]["error"]:
                    bar.write(
                        f"{tasks[i].recording}/{tasks[i].variant}: {rows[i]['error']}",
                        file=sys.stderr,
                    )
        return False
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        if bar is not None:
            bar.write(
                "interrupted: finished runs are kept; run the plan again to go on", file=sys.stderr
            )
        return True
    finally:
        if bar is not None:
            bar.close()
        if started:
            ray.shutdown()
        _restore_env()


def _get(ref, task: Task) -> dict:
    import ray
    from ray.exceptions import RayError

    try:
        return ray.get(ref)
    except RayError as e:  # the worker died twice, or the task could not run at all
        return row_from(task, None, f"worker failed: {_one_line(e)}")


def _one_line(e: BaseException) -> str:
    lines = [x.strip() for x in str(e).splitlines() if x.strip()]
    return (lines[0] if lines else type(e).__name__)[:300]
