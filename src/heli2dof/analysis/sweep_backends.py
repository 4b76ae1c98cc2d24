"""Where a sweep's runs run: a local pool of spawned processes, or a Dask cluster.

Both backends take tasks (lists of runs of one controller: :func:`heli2dof.analysis.sweep_plan.batches`)
and yield the rows of each task as it finishes (tasks in any order: the store sorts the rows), with a
bounded window of submitted tasks, so the plan is never held in memory. A task of several runs is
one batch (:func:`heli2dof.analysis.sweep_run.run_batch`), a task of one run the one-run path.
"""

from __future__ import annotations

import itertools
import os
import sys
from typing import Iterable, Iterator

from ..errors import SweepError
from .sweep_run import _batch_task, _local_batch_task, _worker_init


def default_workers() -> int:
    """The number of CPUs this process may run on (its affinity mask; ``os.cpu_count()`` where
    that is not available, at least 1): the local backend's default ``--workers``."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


#: Most worker processes the local backend starts (each is ~170 MB of imported libraries).
MAX_LOCAL_WORKERS = max(64, 8 * (os.cpu_count() or 1))
#: How often the local backend replaces a pool whose worker process died before it gives up.
POOL_RESTARTS = 3


def _local_runner(payload: dict, tasks: Iterable[list[int]], workers: int) -> Iterable[dict]:
    """Rows of the runs of ``tasks`` as their tasks finish, from a pool of ``workers`` spawned
    processes (or this one).

    A worker that dies (killed, out of memory) breaks the pool: the tasks it had not returned
    are resubmitted to a new pool, up to :data:`POOL_RESTARTS` times.
    """
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    if workers == 1:  # same code path as a worker, in this process
        _worker_init(payload)
        for task in tasks:
            yield from _local_batch_task(task)
        return
    source: Iterator[list[int]] = iter(tasks)
    restarts = 0
    while True:
        ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_init, initargs=(payload,))
        pending: dict = {}
        taken: list[list[int]] = []  # a task taken from the plan whose submission has not returned yet

        def submit(task: list[int]) -> None:
            taken.append(task)
            pending[ex.submit(_local_batch_task, task)] = task
            taken.clear()
        try:
            for task in itertools.islice(source, 8 * workers):
                submit(task)
            while pending:
                finished, _ = wait(set(pending), return_when=FIRST_COMPLETED)
                for f in finished:
                    rows = f.result()
                    del pending[f]
                    yield from rows
                    nxt = next(source, None)
                    if nxt is not None:
                        submit(nxt)
            return
        except BrokenProcessPool:
            restarts += 1
            if restarts > POOL_RESTARTS:
                raise
            print(f"heli2dof: a worker process died; restarting the pool ({restarts}/{POOL_RESTARTS})",
                  file=sys.stderr, flush=True)
            # the tasks the pool had not returned go first, then the rest of the plan (still lazy)
            source = itertools.chain(sorted([*pending.values(), *taken]), source)
        finally:
            ex.shutdown(wait=True, cancel_futures=True)


def connect_dask(scheduler: str | None, workers: int, timeout: float = 5.0):
    """A ``distributed.Client``: to ``scheduler``, or to a new LocalCluster of ``workers`` processes.

    Returns ``(client, cluster or None)``; an unreachable scheduler is a :class:`SweepError`.
    """
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot reach the Dask scheduler within {timeout:g} s "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
        return client, None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           scheduler_port=0, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _dask_runner(client, payload: dict, tasks: Iterable[list[int]]) -> Iterable[dict]:
    """Rows of the runs of ``tasks``, one Dask task per task (a batch: the scheduler's ~1 ms per
    task is paid once for its runs), at most 8 per worker in flight."""
    from distributed import as_completed

    nworkers = max(1, len(client.scheduler_info().get("workers", {})))
    window = 8 * nworkers
    it = iter(tasks)
    # every future in flight, so that an interrupt cancels all of them, not only the first window
    pending = {client.submit(_batch_task, payload, task, pure=False) for task in itertools.islice(it, window)}
    ac = as_completed(list(pending))
    try:
        for f in ac:
            rows = f.result()
            pending.discard(f)
            f.release()
            yield from rows
            nxt = next(it, None)
            if nxt is not None:
                g = client.submit(_batch_task, payload, nxt, pure=False)
                pending.add(g)
                ac.add(g)
    finally:
        for f in pending:
            f.cancel()
