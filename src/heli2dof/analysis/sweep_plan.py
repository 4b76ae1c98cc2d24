"""A sweep's plan as a function of the run index, its size and its cost, checked before any work.

Nothing here holds the list of planned runs: :func:`pending` walks ``range(n_runs)`` and skips
the runs already stored (a sorted array of their indices), so the memory of planning and of
resuming does not grow with the number of planned runs; :func:`batches` groups that stream into
the tasks the workers take (runs of one controller), holding at most one batch per controller. Before the first run
:func:`estimate` times a short probe of each controller in this process and
:func:`check_plan` refuses a session above :data:`heli2dof.limits.MAX_SWEEP_RUNS` runs or
:data:`heli2dof.limits.MAX_SWEEP_SECONDS` of estimated work unless ``--max-runs`` allows it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from typing import Collection, Iterable, Iterator

import numpy as np

from ..errors import SweepError
from ..sim.limits import MAX_SWEEP_INDEX, MAX_SWEEP_RUNS, MAX_SWEEP_SECONDS

#: Simulated seconds of the timed probe of each controller (a longer run is scaled by its duration).
PROBE_DURATION = 0.5


def pending(n_runs: int, done: np.ndarray, limit: int | None = None) -> Iterator[int]:
    """The run indices in ``range(n_runs)`` not in the sorted array ``done``, in order, at most
    ``limit`` of them; lazily (constant memory whatever ``n_runs``)."""
    def walk():
        j, m = 0, int(done.size)
        for r in range(n_runs):
            while j < m and done[j] < r:
                j += 1
            if j < m and done[j] == r:
                continue
            yield r
    it = walk()
    return it if limit is None else itertools.islice(it, min(limit, n_runs))  # islice stops at sys.maxsize


#: A session is cut into at least this many tasks per worker (when it has the runs), so that
#: the workers finish together and the progress bar and the store move while they work.
TASKS_PER_WORKER = 4


def task_size(batch: int, n_todo: int, workers: int) -> int:
    """Runs per task: ``batch``, but no more than a :data:`TASKS_PER_WORKER`-th of a worker's share
    of the ``n_todo`` runs (so a small sweep still keeps every worker busy to the end)."""
    return max(1, min(batch, -(-n_todo // (TASKS_PER_WORKER * max(1, workers)))))


def batches(todo: Iterable[int], n_controllers: int, size: int, alone: Collection[int] = ()) -> Iterator[list[int]]:
    """The runs of ``todo`` as tasks of at most ``size`` runs of one controller, lazily.

    Run ``r`` is of controller ``r % n_controllers`` (:meth:`~heli2dof.analysis.sweep_spec.Spec.split`),
    so a controller's runs are every ``n_controllers``-th of the plan: they are gathered per
    controller and a task leaves as soon as it is full, the partly filled ones at the end. The
    runs of the controllers in ``alone`` (Python controllers, laws that are not compiled) are
    tasks of one run. Memory: at most ``size`` runs per controller, whatever the plan's length.
    """
    if size < 1:
        raise ValueError(f"batches: size {size}: expected an integer >= 1")
    open_: dict[int, list[int]] = {}
    for run in todo:
        ci = run % n_controllers
        if size == 1 or ci in alone:
            yield [run]
            continue
        b = open_.setdefault(ci, [])
        b.append(run)
        if len(b) == size:
            del open_[ci]
            yield b
    yield from (b for _, b in sorted(open_.items()))


def done_indices(table) -> np.ndarray:
    """The sorted distinct run indices of a sweep table (None: an empty array)."""
    if table is None or table.num_rows == 0:
        return np.zeros(0, dtype=np.int64)
    return np.unique(table.column("run").to_numpy())


@dataclasses.dataclass(frozen=True)
class Plan:
    """What a session of a sweep will do, and how long that should take."""

    n_runs: int           # planned by the spec
    n_done: int           # already stored
    n_todo: int           # to run in this session
    workers: int
    seconds_per_run: float | None  # from the probe (None: nothing to run)
    probe_seconds: float  # wall time the probe took

    @property
    def estimate_s(self) -> float | None:
        """Estimated wall seconds of the session: ``n_todo * seconds_per_run / workers`` (None: nothing to run)."""
        return None if self.seconds_per_run is None else self.n_todo * self.seconds_per_run / self.workers

    def line(self, name: str) -> str:
        """One line for the log: runs planned, already stored and to run now for sweep ``name``, with
        the estimated duration on the workers when there is something to run."""
        est = ("" if self.estimate_s is None else
               f"; estimated {duration_text(self.estimate_s)} on {self.workers} worker{'s' * (self.workers != 1)} "
               f"({self.seconds_per_run:.3g} s a run, from a {PROBE_DURATION:g} s probe of each controller)")
        return (f"sweep {name}: {self.n_runs} runs planned, {self.n_done} already stored, {self.n_todo} to run now"
                + est)


def duration_text(s: float) -> str:
    """``42 s``, ``3.5 min``, ``7.2 h``, ``12 days`` (``> 1e9 years`` beyond)."""
    if not math.isfinite(s) or s > 3.15e16:
        return "more than 1e9 years"
    for unit, size in (("day", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if s >= size:
            v = f"{s / size:.3g}"
            return f"{v} {unit}" + ("s" if unit == "day" and v != "1" else "")
    return f"{s:.3g} s"


def estimate(spec, run_probe, n_done: int, n_todo: int, workers: int) -> Plan:
    """The :class:`Plan` of a session; ``run_probe(controller_index)`` runs a probe and returns
    its wall time in seconds for the scenario's duration (already scaled)."""
    t0 = time.perf_counter()
    spr = None
    if n_todo:
        times = [run_probe(ci) for ci in range(len(spec.controllers))]
        spr = float(np.mean(times))
    return Plan(spec.n_runs, n_done, n_todo, workers, spr, time.perf_counter() - t0)


def check_size(spec, where: str) -> None:
    """Refuse a spec whose run index would not fit the table's 64-bit ``run`` column."""
    if spec.n_runs > MAX_SWEEP_INDEX:
        raise SweepError(f"{where}: {spec.n_runs:.3g} runs (grid points x samples x controllers) exceed the "
                         f"largest run index a sweep table holds ({MAX_SWEEP_INDEX:.3g}); reduce samples or the grids")


def check_plan(plan: Plan, where: str, max_runs: int | None) -> None:
    """Refuse a session above the limits unless ``--max-runs`` was given (README, Limits)."""
    if max_runs is not None:
        return
    est = plan.estimate_s
    if plan.n_todo > MAX_SWEEP_RUNS or (est is not None and est > MAX_SWEEP_SECONDS):
        what = (f"{plan.n_todo} runs" + ("" if est is None else f", estimated {duration_text(est)} on "
                                         f"{plan.workers} worker{'s' * (plan.workers != 1)},"))
        raise SweepError(f"{where}: {what} exceed the limit of {MAX_SWEEP_RUNS:,} runs or "
                         f"{duration_text(MAX_SWEEP_SECONDS)} of estimated work for one session (README, Limits); "
                         "give --max-runs N to run N of them now (run the same command again to resume)")
