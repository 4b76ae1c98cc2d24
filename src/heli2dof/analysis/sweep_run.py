"""One run of a sweep, in whichever process runs it: the worker's context and the table row of a run.

:func:`run_one` simulates run ``run`` of a :class:`~heli2dof.analysis.sweep_spec.Spec` and returns
its row (the columns of :func:`heli2dof.analysis.sweep_store.schema`); :func:`_worker_init`,
:func:`_task` and :func:`_local_task` are what the backends (:mod:`heli2dof.analysis.sweep_backends`)
send to their worker processes (picklable by name).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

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


def run_one(spec: Spec, base, run: int, out: str | None = None, keep: int = 0, factory=None) -> dict:
    """Simulate run ``run`` of ``spec`` on the configured scenario ``base`` (with the Python controller
    ``factory``, if given); returns its table row."""
    from ..errors import InfeasibleInitialCondition
    from ..scenario.files import override
    from .named_controllers import simulate
    from . import metrics, rules

    point, sample, ci = spec.split(run)
    scales, over = spec.parameters(point, sample)
    row: dict[str, Any] = {"run": run, "point": point, "sample": sample, "controller": spec.controllers[ci]}
    if spec.controller_paths:
        row["controller_path"] = spec.controller_paths.get(spec.controllers[ci])
    for col, src, idx, _ in spec.param_columns:
        v = scales[col] if src == "scale" else over[src]
        row[col] = v[idx] if idx is not None else v
    t0 = time.perf_counter()
    keep_run = out is not None and run < keep
    try:
        sc = override(base, over) if over else base
        # Metrics accumulate as the run goes: without a kept trajectory its memory does not grow with its length.
        acc = None if keep_run else metrics.MetricsAccumulator(sc)
        res = simulate(sc, controller=factory, on_rows=acc)
        if acc is None:
            acc = metrics.MetricsAccumulator.over(res)
        m = acc.result(res)
        cl = rules.basic_claims(res, m)
    except Exception as exc:  # noqa: BLE001 - one bad run is a row, not the end of the sweep
        row["status"] = ("invalid_parameters" if isinstance(exc, ScenarioError) else
                         "infeasible_initial_condition" if isinstance(exc, InfeasibleInitialCondition) else "error")
        row["message"] = str(exc) if row["status"] != "error" else f"{type(exc).__name__}: {exc}"
        row["wall_time"] = time.perf_counter() - t0
        return row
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
    if keep_run:
        from ..sim.results import write_run

        write_run(res, Path(out) / "trajectories" / f"run-{run:07d}", figure=False)
    row["wall_time"] = time.perf_counter() - t0
    return row


def _worker_init(payload: dict) -> None:
    """Process-pool initializer: import heli2dof, build the context, load the compiled kernels."""
    ctx = _context(payload)
    from ..scenario.files import override
    from .named_controllers import simulate

    for sc in ctx.bases.values():  # a one-step run loads every kernel from numba's cache
        try:
            simulate(override(sc, {"duration": sc.dt * sc.substeps, "record_every": 1}))
        except Exception:  # noqa: BLE001 - a warm-up only; the real run reports its own errors
            pass


def _task(payload: dict, run: int) -> dict:
    ctx = _context(payload)
    c = ctx.spec.controllers[ctx.spec.split(run)[2]]
    return run_one(ctx.spec, ctx.bases[c], run, ctx.out, ctx.keep, ctx.factories.get(c))


def _local_task(run: int) -> dict:
    (ctx,) = _CONTEXTS.values()
    c = ctx.spec.controllers[ctx.spec.split(run)[2]]
    return run_one(ctx.spec, ctx.bases[c], run, ctx.out, ctx.keep, ctx.factories.get(c))
