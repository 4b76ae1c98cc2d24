"""The runs of a sweep, in whichever process runs them: the worker's context and the table rows.

:func:`run_one` simulates run ``run`` of a :class:`~heli2dof.analysis.sweep_spec.Spec` and returns
its row (the columns of :func:`heli2dof.analysis.sweep_store.schema`); :func:`run_batch` does the
same for a batch of runs of one controller through :func:`heli2dof.sim.ensemble.simulate_batch`,
each row equal to :func:`run_one`'s but for ``wall_time``. Both build a run's scenario and its row
with the same helpers (:func:`_row_start`, :func:`_failed`, :func:`_finished`), so the two paths
cannot drift apart. :func:`_worker_init`, :func:`_task`, :func:`_batch_task` and
:func:`_local_batch_task` are what the backends (:mod:`heli2dof.analysis.sweep_backends`) send to
their worker processes (picklable by name).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

from ..errors import ScenarioError
from ..codes import AXES
from .sweep_spec import Spec, parse_spec
from .sweep_store import CLAIMS, PAIR_METRICS


class _Context:
    """What a worker needs, built once per process: the spec and the configured base scenarios."""

    def __init__(self, payload: dict):
        from .named_controllers import configure

        from ..controllers.user import load_controller

        self.spec = parse_spec(payload["path"], payload["text"])
        self.bases = {c: self.spec.base if ":" in c else configure(self.spec.base, c) for c in self.spec.controllers}
        self.factories = {c: load_controller(self.spec.resolved(c))[0] for c in self.spec.controllers if ":" in c}
        self.out = payload.get("out")
        self.keep = payload.get("keep", 0)


_CONTEXTS: dict[str, _Context] = {}


def _context(payload: dict) -> _Context:
    key = f"{payload['sha']} {payload.get('out')} {payload.get('keep', 0)}"
    if key not in _CONTEXTS:
        _CONTEXTS.clear()
        _CONTEXTS[key] = _Context(payload)
    return _CONTEXTS[key]


def _row_start(spec: Spec, run: int) -> tuple[dict, dict]:
    """The row of run ``run`` as far as its parameters go, and the scenario overrides it runs with."""
    point, sample, ci = spec.split(run)
    scales, over = spec.parameters(point, sample)
    row: dict[str, Any] = {"run": run, "point": point, "sample": sample, "controller": spec.controllers[ci]}
    if spec.controller_paths:
        row["controller_path"] = spec.controller_paths.get(spec.controllers[ci])
    for col, src, idx, _ in spec.param_columns:
        v = scales[col] if src == "scale" else over[src]
        row[col] = v[idx] if idx is not None else v
    return row, over


def _failed(row: dict, exc: Exception, wall: float) -> dict:
    """``row`` of a run that raised ``exc`` before it could be simulated or judged."""
    from ..errors import InfeasibleInitialCondition, exception_text

    row["status"] = ("invalid_parameters" if isinstance(exc, ScenarioError) else
                     "infeasible_initial_condition" if isinstance(exc, InfeasibleInitialCondition) else "error")
    row["message"] = str(exc) if row["status"] != "error" else exception_text(exc)
    row["wall_time"] = wall
    return row


def _judged(res, acc) -> tuple[dict, dict]:
    """The metrics and claims C1-C3 of the result ``res`` whose rows ``acc`` accumulated."""
    from . import rules

    m = acc.result(res)
    return m, rules.basic_claims(res, m)


def _finished(row: dict, res, m: dict, cl: dict) -> dict:
    """``row`` completed with the status, metrics and verdicts of a simulated run (no ``wall_time`` yet)."""
    wv = m["worst_violation"]
    row.update(status=res.status, message=res.message, end_time=m["end_time"], event_time=m["event_time"],
               constraint_met=m["constraint_met"], first_violation_time=m["first_violation_time"],
               worst_violation=None if wv is None else float(max(wv)), violation_steps=m["violation_steps"])
    for name in PAIR_METRICS:
        v = m[name]
        for i, a in enumerate(AXES):
            row[f"{name}_{a}"] = None if v is None else v[i]
    for c in CLAIMS:
        row[c] = cl[c]["verdict"]
    return row


def run_one(spec: Spec, base, run: int, out: str | None = None, keep: int = 0, factory=None) -> dict:
    """Simulate run ``run`` of ``spec`` on the configured scenario ``base`` (with the Python controller
    ``factory``, if given); returns its table row."""
    from ..scenario.files import override
    from ..sim import metrics
    from .named_controllers import simulate

    row, over = _row_start(spec, run)
    t0 = time.perf_counter()
    keep_run = out is not None and run < keep
    try:
        sc = override(base, over) if over else base
        # Metrics accumulate as the run goes: without a kept trajectory its memory does not grow with its length.
        acc = None if keep_run else metrics.MetricsAccumulator(sc)
        res = simulate(sc, controller=factory, on_rows=acc)
        if acc is None:
            acc = metrics.MetricsAccumulator.over(res)
        m, cl = _judged(res, acc)
    except Exception as exc:  # noqa: BLE001 - one bad run is a row, not the end of the sweep
        return _failed(row, exc, time.perf_counter() - t0)
    _finished(row, res, m, cl)
    if keep_run:
        from ..sim.results import write_run

        write_run(res, Path(out) / "trajectories" / f"run-{run:07d}", figure=False)
    row["wall_time"] = time.perf_counter() - t0
    return row


def run_batch(spec: Spec, base, runs: Sequence[int], out: str | None = None, keep: int = 0, factory=None) -> list[dict]:
    """The rows of ``runs`` (all of one controller, configured as ``base``), in the order given.

    Each run's scenario is built as :func:`run_one` builds it and the batchable ones are simulated
    together by :func:`heli2dof.sim.ensemble.simulate_batch`, one
    :class:`~heli2dof.sim.metrics.MetricsAccumulator` each; every row equals :func:`run_one`'s
    (the same statuses for the same errors) but for ``wall_time``, which is the batch's wall time
    shared equally among its simulated runs. A run that keeps its trajectory (``run < keep``), a
    Python controller ``factory`` and a law that is not compiled take the one-run path.

    Parameters
    ----------
    spec : Spec
        The sweep.
    base : Scenario
        The scenario configured for the runs' controller (``configure(spec.base, controller)``).
    runs : sequence of int
        Run indices of ``spec``, all of the same controller.
    out, keep, factory
        As for :func:`run_one`.

    Returns
    -------
    list of dict
        One row per run of ``runs``, in that order.
    """
    from ..scenario.files import override
    from ..sim import metrics
    from ..sim.ensemble import batchable

    controllers = {spec.split(r)[2] for r in runs}
    if len(controllers) > 1:
        raise ValueError(f"run_batch: runs {list(runs)} are of {len(controllers)} controllers; a batch has one")
    rows: list[dict | None] = [None] * len(runs)
    batch: list[tuple[int, dict, Any]] = []  # (position in runs, row so far, scenario)
    for i, run in enumerate(runs):
        if factory is not None or (out is not None and run < keep):
            rows[i] = run_one(spec, base, run, out, keep, factory)
            continue
        row, over = _row_start(spec, run)
        t0 = time.perf_counter()
        try:
            sc = override(base, over) if over else base
            metrics.MetricsAccumulator(sc)  # what fails here fails run_one before its run: the same row
        except Exception as exc:  # noqa: BLE001 - one bad run is a row, not the end of the sweep
            rows[i] = _failed(row, exc, time.perf_counter() - t0)
            continue
        if batchable(sc):
            batch.append((i, row, sc))
        else:
            rows[i] = run_one(spec, base, run, out, keep, factory)
    t0 = time.perf_counter()
    outcomes = _simulated([sc for _, _, sc in batch])
    share = (time.perf_counter() - t0) / max(1, len(batch))
    for (i, row, _), outcome in zip(batch, outcomes):
        if isinstance(outcome, Exception):
            rows[i] = _failed(row, outcome, share)
            continue
        try:
            m, cl = _judged(*outcome)
        except Exception as exc:  # noqa: BLE001 - as in run_one
            rows[i] = _failed(row, exc, share)
            continue
        rows[i] = _finished(row, outcome[0], m, cl)
        rows[i]["wall_time"] = share
    return rows  # type: ignore[return-value]


def _simulated(scenarios: list) -> list:
    """Per scenario ``(result, accumulator)``, or the exception its one-run simulation raises.

    A batch that raises (a run refused before it starts: an initial state outside the barrier's
    domain, a resource limit) is split in halves until the runs that raise are alone; a run alone
    is simulated as :func:`run_one` simulates it, so its exception is run_one's. Every attempt
    starts with new accumulators (a failed attempt may have streamed rows into the old ones).
    """
    from ..sim import metrics
    from ..sim.ensemble import simulate_batch
    from .named_controllers import simulate

    if not scenarios:
        return []
    accs = [metrics.MetricsAccumulator(sc) for sc in scenarios]
    if len(scenarios) == 1:
        try:
            return [(simulate(scenarios[0], on_rows=accs[0]), accs[0])]
        except Exception as exc:  # noqa: BLE001 - the run's row says it
            return [exc]
    try:
        return list(zip(simulate_batch(scenarios, on_rows=accs), accs))
    except Exception:  # noqa: BLE001 - find the runs that raise; the others still run batched
        half = len(scenarios) // 2
        return _simulated(scenarios[:half]) + _simulated(scenarios[half:])


def _worker_init(payload: dict) -> None:
    """Process-pool initializer: import heli2dof, build the context, load the compiled kernels
    (the one-run kernels, and the batched ones when the sweep runs batches)."""
    ctx = _context(payload)
    from ..scenario.files import override
    from ..sim.ensemble import batchable, simulate_batch
    from .named_controllers import simulate

    for sc in ctx.bases.values():  # a one-step run loads every kernel from numba's cache
        short = override(sc, {"duration": sc.dt * sc.substeps, "record_every": 1})
        try:
            simulate(short)
            if payload.get("batch", 1) > 1 and batchable(short):
                simulate_batch([short, short])
        except Exception:  # noqa: BLE001 - a warm-up only; the real run reports its own errors
            pass


def _rows(ctx: _Context, runs: list[int]) -> list[dict]:
    """The rows of ``runs`` (one controller's) with the worker's context; a run alone takes the one-run path."""
    c = ctx.spec.controllers[ctx.spec.split(runs[0])[2]]
    if len(runs) == 1:
        return [run_one(ctx.spec, ctx.bases[c], runs[0], ctx.out, ctx.keep, ctx.factories.get(c))]
    return run_batch(ctx.spec, ctx.bases[c], runs, ctx.out, ctx.keep, ctx.factories.get(c))


def _batch_task(payload: dict, runs: list[int]) -> list[dict]:
    """A Dask task: the rows of ``runs``."""
    return _rows(_context(payload), runs)


def _local_batch_task(runs: list[int]) -> list[dict]:
    """A task of the local pool (whose initializer built the one context): the rows of ``runs``."""
    (ctx,) = _CONTEXTS.values()
    return _rows(ctx, runs)
