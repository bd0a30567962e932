"""Where sweep points run: this process, a fork process pool, or a Dask cluster.

Each backend calls :func:`teleop_sim.apps.sweep_point.run_point` once per task (it never
raises: a failing point comes back as an ``error`` row) and hands every row to ``collect`` in the
parent process as it finishes. A worker that dies (segfault, killed) turns its point — and, for
the process pool, the points still queued behind it, since ``concurrent.futures`` marks the whole
pool broken — into ``error`` rows; the sweep still returns.

Ctrl-C: pool workers ignore SIGINT, so only the parent sees the KeyboardInterrupt; it then
cancels what is queued, terminates the pool's own worker processes (the ones it started, never
others) and re-raises, and :func:`teleop_sim.apps.sweep.run_sweep` keeps the rows already collected.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any

from teleop_sim.apps.sweep_point import PointTask, error_row, run_point
from teleop_sim.core.errors import ConfigError

Collect = Callable[[dict[str, Any]], None]


def describe(jobs: int, dask: Any) -> str:
    """A short name of the backend for the results file."""
    if dask is None:
        return "serial" if jobs == 1 else f"process-pool(fork, {jobs})"
    if isinstance(dask, str):
        return f"dask(local, {jobs})" if dask == "local" else f"dask({dask})"
    return f"dask({getattr(dask, 'scheduler_info', lambda: {})().get('address', 'client')})"


def execute(tasks: Sequence[PointTask], collect: Collect, *, jobs: int, dask: Any) -> str:
    """Run every task on the chosen backend; returns :func:`describe` of it."""
    if dask is not None:
        _run_dask(tasks, collect, jobs, dask)
    elif jobs == 1 or len(tasks) <= 1:
        for task in tasks:
            collect(run_point(task))
        return describe(1, None)
    else:
        _run_pool(tasks, collect, jobs)
    return describe(jobs, dask)


# --------------------------------------------------------------------------------------------
# local process pool


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _died(task: PointTask, exc: BaseException) -> dict[str, Any]:
    row = {"index": task.index, **dict(task.values)}
    return error_row(row, f"worker process failed: {type(exc).__name__}: {exc}",
                      time.perf_counter())


def _run_pool(tasks: Sequence[PointTask], collect: Collect, jobs: int) -> None:
    """A ProcessPoolExecutor with the fork context (workers inherit the imported modules)."""
    ctx = multiprocessing.get_context("fork")
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=ctx,
                               initializer=_ignore_sigint)
    futures: dict[Future, PointTask] = {}
    try:
        for task in tasks:
            futures[pool.submit(run_point, task)] = task
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # BrokenProcessPool: the worker died under this point
                row = _died(task, exc)
            collect(row)
    except BaseException:
        for fut in futures:
            fut.cancel()
        # with the fork context the pool starts all its workers at the first submit; these
        # are exactly the children that appeared since, so only our own workers are stopped
        for proc in set(multiprocessing.active_children()) - before:
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


# --------------------------------------------------------------------------------------------
# Dask


def _client(dask: Any, jobs: int) -> tuple[Any, list[Any]]:
    """(client, things to close) for ``dask``: an address, ``"local"`` or a Client."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise ConfigError("--dask needs Dask: pip install 'teleop-sim[distributed]' "
                          f"({exc})") from None
    if not isinstance(dask, str):
        if not hasattr(dask, "map") or not hasattr(dask, "submit"):
            raise ConfigError(f"dask = {dask!r}; expected an address, 'local' or a "
                              "distributed.Client")
        return dask, []
    if dask == "local":
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        return client, [client, cluster]
    try:
        client = Client(dask, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"cannot connect to the Dask scheduler at {dask!r}: {exc}; expected "
                          "a running scheduler such as tcp://host:8786, or 'local'") from None
    return client, [client]


def _run_dask(tasks: Sequence[PointTask], collect: Collect, jobs: int, dask: Any) -> None:
    from distributed import as_completed as dask_completed

    client, owned = _client(dask, jobs)
    futures: list[Any] = []
    try:
        futures = client.map(run_point, list(tasks), pure=False)
        task_of = {fut.key: task for fut, task in zip(futures, tasks, strict=True)}
        for fut in dask_completed(futures):
            task = task_of[fut.key]
            try:
                row = fut.result()
            except Exception as exc:  # KilledWorker, lost connection: this point failed
                row = _died(task, exc)
            collect(row)
    except BaseException:
        if futures:
            client.cancel(futures)
        raise
    finally:
        for obj in owned:
            obj.close()
