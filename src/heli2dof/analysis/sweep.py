"""Monte Carlo and grid sweeps: one command, on all cores or on a Dask cluster.

A **sweep specification** (TOML) names a scenario, controllers and the keys to vary::

    scenario = "case1_fair"              # a shipped name or a path (relative to the spec file)
    controllers = ["proposed", "pid"]    # names of heli2dof.analysis.named_controllers.CONTROLLERS
    samples = 20                         # random draws per grid point (default 1 without random keys)
    seed = 1
    batch = 16                           # optional: runs per worker task (default LANES; 1: one at a time)

    [set]                                # fixed overrides, dotted keys
    duration = 20.0

    [scale]                              # optional named grid axes that scale random draws
    relative_error = [0.0, 0.1, 0.3]

    [vary]                               # dotted scenario key -> distribution
    "plant.uncertainty.T_pp" = { uniform = [-1.0, 1.0], scale = "relative_error" }
    "disturbance.scale" = { normal = [1.0, 0.2] }
    "initial.x1" = { uniform = [[0.2, -0.9], [0.4, -0.7]] }   # per axis [pitch, yaw]
    "controller.k1" = { grid = [10.0, 15.0, 20.0] }
    "controller.do_input" = { list = ["commanded", "applied"] }

``grid`` values (and every ``[scale]`` axis) form a product of G points; ``uniform``,
``normal`` and ``list`` (one of the values, each equally likely) are random keys, drawn
``samples`` times at every point. A draw with ``scale = NAME`` is multiplied by that axis'
value at the point. Every controller runs every (point, sample): G x samples x controllers
runs, numbered ``run = (point * samples + sample) * n_controllers + controller``.

**Determinism.** The draws of key K for sample s come from
``numpy.random.Generator(PCG64(SeedSequence(seed, spawn_key=(s, crc32(K)))))``: they depend
on the seed, the sample index and the key's name only, never on the number of workers,
the backend or the order of completion. The same draws are used at every grid point and
for every controller (common random numbers: differences between points and controllers
are not blurred by different draws). The simulation itself is deterministic, so a sweep's
table is identical (all columns but ``wall_time``) whatever runs it.

**Batches.** A worker task is a batch of runs of one controller (``batch``, or ``--batch``;
default :data:`heli2dof.sim.ensemble.LANES`, at most a worker's share of the session's runs),
simulated together by :func:`heli2dof.sim.ensemble.simulate_batch`; kept trajectories, Python
controllers and laws that are not compiled run one at a time. The rows equal those of
``--batch 1`` (tested, compared exactly), so ``batch`` is not part of the spec's hash.

**Store** (``DIR``): ``spec.toml`` (the spec as given), ``spec.json`` (resolved: defaults,
the flattened keys, the base scenario), ``manifest.json``, and the rows as Parquet chunk files
``runs/part-*.parquet`` written atomically (unique temporary name, then ``os.replace``) as
runs finish; a completed sweep also has ``runs.parquet`` with every row, sorted by ``run``.
:func:`load_table` reads either. **Resume**: running the same spec into the same DIR runs
only the runs no chunk holds; a DIR of another spec (or of another base scenario) is refused.

**Layout.** This module runs a session (:func:`execute`); the parts live beside it, by concern:
the spec (:mod:`~heli2dof.analysis.sweep_spec`: :func:`parse_spec`, :class:`Spec`), one run
(:mod:`~heli2dof.analysis.sweep_run`), the store (:mod:`~heli2dof.analysis.sweep_store`:
:func:`load_table`, the schema, the verified reads), the plan
(:mod:`~heli2dof.analysis.sweep_plan`), the backends (:mod:`~heli2dof.analysis.sweep_backends`),
the progress bar (:class:`heli2dof.progress.CountProgress`) and the folder lock
(:func:`heli2dof.storage.take_lock`). Every name of the former single module is still
importable from here.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import uuid
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from ..errors import OutputError, SweepError
from ..codes import AXES  # noqa: F401  (re-exported: the sweep report reads it from here)
from ..progress import CountProgress as SweepProgress  # noqa: F401  (its name here)
from ..scenario.files import toml_value  # noqa: F401  (re-exported)
from ..storage import atomic_path, release_lock, take_lock, write_json, write_text
from .sweep_backends import MAX_LOCAL_WORKERS, POOL_RESTARTS, _dask_runner, _local_runner, connect_dask, default_workers  # noqa: F401
from .sweep_plan import batches, check_plan, check_size, done_indices, estimate, pending, task_size
from .sweep_run import _context, _worker_init, run_batch, run_one  # noqa: F401
from .sweep_spec import (  # noqa: F401  (re-exported: the README shows parse_spec)
    DISTRIBUTIONS, FORMAT, RANDOM, TOP_KEYS, Dist, Spec, run_command,
)
from .sweep_spec import parse_spec  # noqa: F401
from .sweep_store import (  # noqa: F401  (re-exported: the README shows load_table)
    CLAIMS, PAIR_METRICS, DamagedStore, check_folder, chunk_files, load_table, read_store, recover, schema,
    write_parquet,
)


@dataclasses.dataclass
class SweepSummary:
    """What :func:`execute` did."""

    out: Path
    total: int
    already: int
    ran: int
    complete: bool
    wall_s: float
    statuses: dict

    def line(self, spec: Spec) -> str:
        """One line for the terminal: runs planned, new and already stored, wall time, the count of
        each status, complete or how many of the total are stored, and the folder written."""
        st = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items()))
        state = "complete" if self.complete else f"incomplete ({self.already + self.ran}/{self.total})"
        return (f"sweep {Path(spec.path).name}: {self.total} runs, {self.ran} new, {self.already} already "
                f"stored, {self.wall_s:.1f} s; {st}; {state}; wrote {self.out}")


def execute(spec: Spec, out: str | Path, backend: str = "local", workers: int | None = None,
            scheduler: str | None = None, keep_trajectories: int = 0, max_runs: int | None = None,
            chunk_rows: int = 256, flush_seconds: float = 5.0, progress: bool = True,
            connect_timeout: float = 5.0, log: Callable[[str], None] | None = None,
            batch: int | None = None) -> SweepSummary:
    """Run every run of ``spec`` not yet stored in ``out``; see the module docstring.

    A worker task is a batch of at most ``batch`` runs of one controller (default: the spec's
    ``batch`` key, else :data:`heli2dof.sim.ensemble.LANES`), simulated together by
    :func:`heli2dof.analysis.sweep_run.run_batch`; ``batch=1`` is the one-run path. The rows
    do not depend on it (all columns but ``wall_time``), so a sweep may be resumed with another.

    Before any work the session is planned (:mod:`heli2dof.analysis.sweep_plan`): the number of
    runs and an estimate of their wall time from a short timed probe go to ``log``, and a
    session above :data:`heli2dof.limits.MAX_SWEEP_RUNS` runs or a day of estimated work is
    refused (:class:`SweepError`) unless ``max_runs`` is given. ``max_runs`` stops after that
    many new runs (resume later). A damaged chunk or table is set aside and its runs run again
    (:mod:`heli2dof.analysis.sweep_store`).
    Rows are written as chunk files of at most ``chunk_rows`` rows, at least every
    ``flush_seconds`` while runs finish. Raises :class:`SweepError` before writing anything
    for a folder of another spec or an unreachable scheduler.
    """
    out = Path(out)
    if backend not in ("local", "dask"):
        raise SweepError(f"--backend {backend!r}: expected local or dask")
    if scheduler and backend != "dask":
        raise SweepError("--scheduler needs --backend dask")
    for name, v, least in (("--workers", workers, 1), ("--chunk-rows", chunk_rows, 1), ("--max-runs", max_runs, 0),
                           ("--keep-trajectories", keep_trajectories, 0), ("--batch", batch, 1)):
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < least):
            raise SweepError(f"{spec.path}: {name} {v!r}: expected an integer >= {least}")
    if backend == "local" and workers is not None and workers > MAX_LOCAL_WORKERS:
        raise SweepError(f"{spec.path}: --workers {workers}: expected at most {MAX_LOCAL_WORKERS} processes on this "
                         f"machine ({default_workers()} cores); use --backend dask for a cluster")
    if not (isinstance(connect_timeout, (int, float)) and math.isfinite(connect_timeout) and connect_timeout > 0):
        raise SweepError(f"{spec.path}: --connect-timeout {connect_timeout}: expected a finite number of seconds > 0")
    workers = workers or default_workers()
    check_size(spec, spec.path)
    manifest = check_folder(spec, out)
    client = cluster = None
    if backend == "dask":
        try:
            client, cluster = connect_dask(scheduler, workers, connect_timeout)
        except SweepError as exc:
            raise SweepError(f"{spec.path}: {exc}") from None
    try:
        n_workers = workers if client is None else max(1, len(client.scheduler_info().get("workers", {})))
        done = stored_runs(spec, out) if manifest is not None else np.zeros(0, dtype=np.int64)
        left = spec.n_runs - int(done.size)
        plan = estimate(spec, _prober(spec), int(done.size), left if max_runs is None else min(left, max_runs),
                        n_workers)
        if log is not None:
            log(plan.line(Path(spec.path).name))
        check_plan(plan, spec.path, max_runs)
        out.mkdir(parents=True, exist_ok=True)
        try:
            lock = take_lock(out, "--out")
        except OutputError as exc:
            raise SweepError(f"{spec.path}: {exc}") from None
        try:
            return _execute(spec, out, manifest, backend, workers, client, keep_trajectories, max_runs,
                            chunk_rows, flush_seconds, progress, log, batch)
        finally:
            release_lock(lock)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def stored_runs(spec: Spec, out: Path) -> np.ndarray:
    """The sorted run indices the readable files of ``out`` hold (a damaged file holds none:
    a session sets it aside and runs its runs again)."""
    good, _ = read_store(out, schema(spec).names, spec.n_runs)
    runs = [t.column("run").to_numpy() for _, t in good]
    return np.unique(np.concatenate(runs)) if runs else np.zeros(0, dtype=np.int64)


def _prober(spec: Spec):
    """``probe(controller index) -> seconds`` a run of that controller takes: one run of
    :data:`~heli2dof.analysis.sweep_plan.PROBE_DURATION` simulated seconds in this process after
    the kernels are loaded, scaled to the scenario's duration."""
    from .sweep_plan import PROBE_DURATION

    payload = {"path": spec.path, "text": spec.text, "sha": spec.sha256, "out": None, "keep": 0}

    def probe(ci: int) -> float:
        from ..scenario.files import override

        _worker_init(payload)
        ctx = _context(payload)
        c = ctx.spec.controllers[ci]
        base = ctx.bases[c]
        varied = any(d.key == "duration" for d in ctx.spec.vary)
        short = base if varied else override(base, {"duration": min(base.duration, PROBE_DURATION)})
        row = run_one(ctx.spec, short, ci, factory=ctx.factories.get(c))  # run ci: point 0, sample 0
        return row["wall_time"] * (1.0 if varied else max(1.0, base.duration / PROBE_DURATION))
    return probe


def _tasks(spec: Spec, todo, n_todo: int, workers: int, batch: int | None):
    """``(size, tasks)``: the runs of ``todo`` as worker tasks (:func:`~heli2dof.analysis.sweep_plan.batches`)
    of at most ``size`` runs; Python controllers and laws that are not compiled are tasks of one run."""
    from ..sim.ensemble import LANES, batchable
    from .named_controllers import configure

    size = task_size(batch or spec.batch or LANES, n_todo, workers)
    alone = {ci for ci, c in enumerate(spec.controllers) if ":" in c or not batchable(configure(spec.base, c))}
    return size, batches(todo, len(spec.controllers), size, alone)


def _execute(spec, out, manifest, backend, workers, client, keep, max_runs, chunk_rows, flush_seconds, progress,
             log=None, batch=None):
    from ..version import __version__

    for tmp in list(out.glob(".*.tmp")) + list((out / "runs").glob(".*.tmp") if (out / "runs").is_dir() else []):
        tmp.unlink(missing_ok=True)  # a write interrupted before its os.replace
    if manifest is None:
        write_text(out / "spec.toml", spec.text)
        write_json(out / "spec.json", spec.to_json())
        manifest = {"format": FORMAT, "spec_file": spec.path, "spec_sha256": spec.sha256,
                    "heli2dof_version": __version__, "n_runs": spec.n_runs, "grid_points": spec.n_points,
                    "samples": spec.samples, "controllers": list(spec.controllers),
                    "columns": schema(spec).names, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "state": "running", "runs_done": 0, "sessions": []}
        write_json(out / "manifest.json", manifest)
    (out / "runs").mkdir(exist_ok=True)
    recover(spec, out, log if log is not None else lambda m: print(m, file=sys.stderr, flush=True))
    done = done_indices(load_table(out))
    left = spec.n_runs - int(done.size)
    n_todo = left if max_runs is None else min(left, max_runs)
    todo = pending(spec.n_runs, done, max_runs)  # lazy: the plan is never held in memory
    sch = schema(spec)
    n_workers = workers if backend == "local" else len(client.scheduler_info().get("workers", {}))
    size, tasks = _tasks(spec, todo, n_todo, n_workers, batch)
    payload = {"path": spec.path, "text": spec.text, "sha": spec.sha256, "out": str(out.resolve()), "keep": keep,
               "batch": size}
    bar = SweepProgress(n_todo, f"sweep {Path(spec.path).stem}") if progress else None
    buf: list[dict] = []
    statuses: dict[str, int] = {}
    n_new = 0
    last_flush = time.perf_counter()
    t0 = time.perf_counter()

    def flush():
        nonlocal buf, last_flush
        if buf:
            buf.sort(key=lambda r: r["run"])
            write_parquet(buf, sch, out / "runs" / f"part-{buf[0]['run']:07d}-{uuid.uuid4().hex[:8]}.parquet")
            buf = []
        last_flush = time.perf_counter()

    session = {"backend": backend, "workers": n_workers, "batch": size,
               "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    try:
        if n_todo:
            rows = (_local_runner(payload, tasks, workers) if backend == "local" else _dask_runner(client, payload, tasks))
            for row in rows:
                buf.append(row)
                n_new += 1
                statuses[row["status"]] = statuses.get(row["status"], 0) + 1
                if len(buf) >= chunk_rows or time.perf_counter() - last_flush >= flush_seconds:
                    flush()
                if bar:
                    bar(n_new)
    finally:
        flush()
        if bar:
            bar(n_new, force=True)
            bar.close()
        wall = time.perf_counter() - t0
        n_done = len(done) + n_new
        complete = n_done == spec.n_runs
        session.update(runs=n_new, wall_s=round(wall, 3))
        manifest = {**manifest, "state": "complete" if complete else "running", "runs_done": n_done,
                    "updated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "sessions": [*manifest.get("sessions", []), session]}
        if complete:
            table = load_table(out)
            import pyarrow.parquet as pq

            with atomic_path(out / "runs.parquet", "wb") as fh:
                pq.write_table(table, fh)
            for p in chunk_files(out):
                p.unlink()
            sts = table.column("status").to_pylist()
            manifest["statuses"] = {s: sts.count(s) for s in sorted(set(sts))}
        write_json(out / "manifest.json", manifest)
    if complete:
        statuses = manifest["statuses"]
    return SweepSummary(out=out, total=spec.n_runs, already=len(done), ran=n_new, complete=complete,
                        wall_s=wall, statuses=statuses)


def rows_equal(a, b, ignore: Iterable[str] = ("wall_time",)) -> bool:
    """Do two sweep tables hold the same rows (all columns but ``ignore``)?"""
    cols = [c for c in a.column_names if c not in set(ignore)]
    return a.column_names == b.column_names and a.select(cols).equals(b.select(cols))


__all__ = ["run_command", "Spec", "Dist", "SweepError", "parse_spec", "execute", "load_table", "run_one", "schema",
           "SweepSummary", "rows_equal", "toml_value", "connect_dask"]
