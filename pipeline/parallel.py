"""Independent tasks in parallel, with a progress bar: one owner for the stages' fan-out.

`run_tasks(fn, jobs, ...)` runs `fn(*job, **shared)` for every job (a tuple of positional
arguments) and yields `(job, result)` as each finishes, so a caller can write results as
they come (a killed run keeps what it had). Two backends:

- `process`: a local pool of spawned processes (ingest, segment, train, evaluate: short
  jobs on this machine);
- `ray`: Ray tasks, on a local Ray by default or an existing cluster by address (the robot
  sweep: work that can outgrow one machine).

`workers` <= 1 (process) or 0 (ray) runs the jobs one after another in this process. On an
error, Ctrl-C or SIGTERM (the CLI turns it into SystemExit) the pool's workers are stopped
before the exception propagates: no orphaned workers.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import socket
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from tqdm import tqdm

from pipeline.errors import InputError


def progress_enabled(quiet: bool) -> bool:
    """Progress bars unless `quiet` or CI=true."""
    return not quiet and os.environ.get("CI", "").lower() not in ("1", "true")


def progress(total: int, desc: str, quiet: bool, unit: str = "it") -> tqdm:
    """A progress bar on stderr; a line every 10 s when stderr is not a terminal (as under
    `dvc repro`, which passes stderr through)."""
    interactive = sys.stderr.isatty()
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        disable=not progress_enabled(quiet),
        file=sys.stderr,
        mininterval=0.5 if interactive else 10.0,
        dynamic_ncols=interactive,
    )


def _worker_init() -> None:
    """A pool worker dies with the stage that started it, even by SIGKILL (Linux's
    PR_SET_PDEATHSIG), leaves Ctrl-C to the stage (which stops it: one message, not one
    traceback per worker), and uses one BLAS / OpenMP thread (workers share the cores).
    The worker was started with SIGINT blocked (`_process_pool`), so no Ctrl-C reaches it
    while it imports, before this runs."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the stage died before the call: nothing to work for
            os._exit(1)
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        pass


def run_tasks(
    fn: Callable[..., Any],
    jobs: Iterable[tuple],
    *,
    workers: int = 2,
    backend: str = "process",
    address: str | None = None,
    desc: str = "tasks",
    unit: str = "it",
    quiet: bool = False,
    shared: dict[str, Any] | None = None,
) -> Iterator[tuple[tuple, Any]]:
    """Run `fn(*job, **shared)` for every job; yield (job, result) as each finishes.

    Args:
        workers: jobs at once (and the CPUs of a local Ray).
        backend: 'process' or 'ray'.
        address: with 'ray', an existing cluster ('auto', 'ray://host:10001'); None starts
            a local one for the duration of the call.
        shared: keyword arguments every job receives (with Ray, sent to the cluster once).
    """
    jobs = [tuple(j) for j in jobs]
    shared = shared or {}
    if backend not in ("process", "ray"):
        raise ValueError(f"backend {backend!r}; valid: ['process', 'ray']")
    serial = workers <= (0 if backend == "ray" else 1) or (backend == "process" and len(jobs) <= 1)
    with progress(len(jobs), desc, quiet, unit) as bar:
        if serial:
            for job in jobs:
                result = fn(*job, **shared)
                bar.update()
                yield job, result
        elif backend == "process":
            yield from _process_pool(fn, jobs, workers, shared, bar)
        else:
            yield from _ray(fn, jobs, workers, address, shared, bar)


def _process_pool(fn, jobs, workers, shared, bar):
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init)
    try:
        # The workers start (at the first submits) with SIGINT blocked, a mask they inherit:
        # a Ctrl-C meanwhile waits for this process, which sees it once the mask is back.
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            futures = {pool.submit(fn, *job, **shared): job for job in jobs}
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for fut in cf.as_completed(futures):
            result = fut.result()
            bar.update()
            yield futures[fut], result
    except BaseException:
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def check_ray_address(address: str | None, timeout: float = 10.0) -> None:
    """InputError unless the Ray cluster at `address` (host:port or ray://host:port) takes
    a TCP connection within `timeout` s: an address that does not resolve or answer is
    refused at once, before any work, instead of Ray's own minutes of retrying. 'auto'
    and None are Ray's to find (or start)."""
    if address is None or address == "auto":
        return
    host, port = address.removeprefix("ray://").rsplit(":", 1)
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        reason = "does not resolve" if isinstance(exc, socket.gaierror) else "does not answer"
        raise InputError(
            f"Ray cluster at {address!r}: {host} {reason} ({exc.strerror or exc}); "
            "start one with `ray start --head --port PORT`, or give no address for a local Ray"
        ) from None


def _ray(fn, jobs, workers, address, shared, bar):
    import ray

    check_ray_address(address)

    started = not ray.is_initialized()
    if started:
        options = {"logging_level": "WARNING", "log_to_driver": False}
        # Ray's processes inherit an ignored SIGINT: Ctrl-C (sent to the whole foreground
        # group) reaches only this process, which then shuts Ray down cleanly. Ray replaces
        # the SIGTERM handler with its own (a stack dump, exit 1): the stage's is put back.
        term = signal.getsignal(signal.SIGTERM)
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            if address:
                try:
                    ray.init(address=address, **options)
                except ConnectionError as exc:  # 'auto' with no cluster on this machine
                    raise InputError(f"Ray cluster at {address!r}: {exc}") from None
            else:
                ray.init(
                    address="local",  # a Ray of its own, even beside a running cluster
                    num_cpus=workers,
                    include_dashboard=False,
                    object_store_memory=200 * 1024**2,
                    **options,
                )
        finally:
            signal.signal(signal.SIGINT, previous)
            signal.signal(signal.SIGTERM, term if term is not None else signal.SIG_DFL)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        refs = {k: ray.put(v) for k, v in shared.items()}
        pending, queue = {}, list(enumerate(jobs))
        while queue or pending:
            while queue and len(pending) < workers:
                i, job = queue.pop(0)
                pending[remote.remote(*job, **refs)] = i
            # a short timeout: a blocked ray.wait does not let Python see Ctrl-C
            done, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            for ref in done:
                i = pending.pop(ref)
                result = ray.get(ref)
                bar.update()
                yield jobs[i], result
    finally:
        if started:
            ray.shutdown()
