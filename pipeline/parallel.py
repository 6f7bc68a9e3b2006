"""Independent tasks on Ray, with a progress bar: local Ray on this machine by default, an
existing cluster by address.

`run_tasks(fn, tasks, ...)` runs `fn(task)` for every task and yields `(task, result)` as
each finishes, so a caller can write results as they come (a killed run keeps what it had).
`workers=0` runs the tasks one after another in this process, without Ray (for debugging).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from tqdm import tqdm

T = TypeVar("T")
R = TypeVar("R")


def progress(total: int, desc: str, quiet: bool) -> tqdm:
    """A progress bar on stderr, off under `quiet` or CI=true; a line every few seconds when
    stderr is not a terminal (as under `dvc repro`)."""
    interactive = sys.stderr.isatty()
    return tqdm(
        total=total,
        desc=desc,
        disable=quiet or os.environ.get("CI") == "true",
        file=sys.stderr,
        mininterval=0.5 if interactive else 10.0,
        dynamic_ncols=interactive,
    )


def run_tasks(
    fn: Callable[[T], R],
    tasks: Iterable[T],
    *,
    workers: int = 2,
    address: str | None = None,
    desc: str = "tasks",
    quiet: bool = False,
    shared: dict[str, Any] | None = None,
) -> Iterator[tuple[T, R]]:
    """Run `fn(task, **shared)` for every task; yield (task, result) as each finishes.

    Args:
        workers: tasks at once (and the CPUs of a local cluster); 0: in this process, one
            after another.
        address: an existing Ray cluster ('ray://host:10001' or 'auto'); None starts a
            local one for the duration of the call.
        shared: keyword arguments every task receives, sent to the cluster once.
    """
    tasks = list(tasks)
    shared = shared or {}
    with progress(len(tasks), desc, quiet) as bar:
        if workers == 0:
            for task in tasks:
                result = fn(task, **shared)
                bar.update()
                yield task, result
            return
        import ray

        started = not ray.is_initialized()
        if started:
            if address:
                ray.init(address=address, logging_level="WARNING", log_to_driver=False)
            else:
                ray.init(
                    num_cpus=workers,
                    include_dashboard=False,
                    logging_level="WARNING",
                    log_to_driver=False,
                    object_store_memory=200 * 1024**2,
                )
        try:
            remote = ray.remote(num_cpus=1, max_retries=0)(fn)
            refs = {k: ray.put(v) for k, v in shared.items()}
            pending, flight = {}, max(1, workers)
            queue = list(enumerate(tasks))
            while queue or pending:
                while queue and len(pending) < flight:
                    i, task = queue.pop(0)
                    pending[remote.remote(task, **refs)] = i
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i = pending.pop(ref)
                    bar.update()
                    yield tasks[i], ray.get(ref)
        finally:
            if started:
                ray.shutdown()
