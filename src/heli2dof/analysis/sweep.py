"""Monte Carlo and grid sweeps: one command, on all cores or on a Dask cluster.

A **sweep specification** (TOML) names a scenario, controllers and the keys to vary::

    scenario = "case1_fair"              # a shipped name or a path (relative to the spec file)
    controllers = ["proposed", "pid"]    # names of heli2dof.controllers.CONTROLLERS
    samples = 20                         # random draws per grid point (default 1 without random keys)
    seed = 1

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

**Store** (``DIR``): ``spec.toml`` (the spec as given), ``spec.json`` (resolved: defaults,
the flattened keys, the base scenario), ``manifest.json``, and the rows as Parquet chunk files
``runs/part-*.parquet`` written atomically (unique temporary name, then ``os.replace``) as
runs finish; a completed sweep also has ``runs.parquet`` with every row, sorted by ``run``.
:func:`load_table` reads either. **Resume**: running the same spec into the same DIR runs
only the runs no chunk holds; a DIR of another spec (or of another base scenario) is refused.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
import time
import tomllib
import uuid
import zlib
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from ..errors import OutputError, ScenarioError, SweepError
from ..model.plant import AXES
from ..progress import CountProgress as SweepProgress  # noqa: F401  (its old name here)
from ..scenario.files import toml_value
from ..storage import LOCK_NAME, atomic_path, release_lock, take_lock, write_json, write_text
from .sweep_plan import check_plan, check_size, done_indices, estimate, pending
from .sweep_store import DamagedStore, read_json, read_store, set_aside

FORMAT = "heli2dof-sweep/1"
DISTRIBUTIONS = ("uniform", "normal", "grid", "list")
RANDOM = ("uniform", "normal", "list")
TOP_KEYS = ("scenario", "controllers", "samples", "seed", "description", "set", "vary", "scale")
#: Per-axis metrics stored as ``<name>_pitch``, ``<name>_yaw``.
PAIR_METRICS = ("iae", "max_abs_error", "max_abs_error_constrained", "final_max_abs_error",
                "saturation_fraction", "control_energy", "worst_violation", "rmse")
CLAIMS = ("C1", "C2", "C3")


# ------------------------------------------------------------------------------------ spec
@dataclasses.dataclass(frozen=True)
class Dist:
    """One varied key: ``kind`` in :data:`DISTRIBUTIONS`, its ``args`` and an optional ``scale`` axis."""

    key: str
    kind: str
    args: tuple
    scale: str | None = None

    @property
    def random(self) -> bool:
        return self.kind in RANDOM

    def draw(self, seed: int, sample: int, factor: float = 1.0):
        """The value for ``sample`` (random kinds only), times ``factor``."""
        rng = np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed, spawn_key=(sample, zlib.crc32(self.key.encode())))))
        if self.kind == "list":
            return self.args[int(rng.integers(len(self.args)))]
        a, b = (np.asarray(v, dtype=float) for v in self.args)
        if self.kind == "uniform":
            v = a + (b - a) * rng.random(a.shape)
        else:
            v = a + b * rng.standard_normal(a.shape)
        v = v * factor + 0.0  # no -0.0 at a zero scale
        return float(v) if v.ndim == 0 else [float(x) for x in v]


@dataclasses.dataclass(frozen=True)
class Spec:
    """A validated sweep specification (see the module docstring)."""

    path: str
    text: str
    scenario: str
    controllers: tuple[str, ...]
    samples: int
    seed: int
    description: str
    set: dict
    scale: dict          # name -> tuple of values
    vary: tuple[Dist, ...]
    base_scenario: dict  # the resolved scenario after [set] (to_dict form)
    param_columns: tuple  # (column name, source, index or None, arrow type)
    base: Any = dataclasses.field(default=None, compare=False, repr=False)  # that Scenario
    #: controller -> the scenario keys it changes (from heli2dof.analysis.named_controllers.configure on the base)
    controller_keys: dict = dataclasses.field(default_factory=dict)
    #: whether each sample sets the scenario's ``seed`` (sensor noise) to its own value
    noise_seed: bool = False
    #: Python controller as the spec wrote it -> as resolved (a relative PATH.py made absolute from the spec's folder)
    controller_paths: dict = dataclasses.field(default_factory=dict)

    def resolved(self, controller: str) -> str:
        """What loads ``controller`` from any working directory (a built-in name is itself)."""
        return self.controller_paths.get(controller, controller)

    @property
    def grid_axes(self) -> list[tuple[str, tuple]]:
        """``(name, values)`` of every grid dimension: the [scale] axes, then the grid keys."""
        axes = [(name, vals) for name, vals in self.scale.items()]
        axes += [(d.key, d.args) for d in self.vary if d.kind == "grid"]
        return axes

    @property
    def n_points(self) -> int:
        return math.prod(len(v) for _, v in self.grid_axes)  # exact (Python int) however large

    @property
    def n_runs(self) -> int:
        return self.n_points * self.samples * len(self.controllers)

    def split(self, run: int) -> tuple[int, int, int]:
        """``run`` -> ``(point, sample, controller index)``."""
        nc = len(self.controllers)
        return run // (self.samples * nc), (run // nc) % self.samples, run % nc

    def point_values(self, point: int) -> dict:
        """The grid axis values at ``point`` (C order: the last axis varies fastest)."""
        axes = self.grid_axes
        if not axes:
            return {}
        idx = []
        for _, vals in reversed(axes):  # mixed radix in Python ints: no overflow for any grid size
            point, i = divmod(point, len(vals))
            idx.append(i)
        return {name: vals[i] for (name, vals), i in zip(axes, reversed(idx))}

    def parameters(self, point: int, sample: int) -> tuple[dict, dict]:
        """``(scale values, scenario overrides)`` of one (point, sample); depends on nothing else."""
        pv = self.point_values(point)
        scales = {k: pv[k] for k in self.scale}
        over = {}
        for d in self.vary:
            if d.kind == "grid":
                over[d.key] = pv[d.key]
            else:
                over[d.key] = d.draw(self.seed, sample, float(scales[d.scale]) if d.scale else 1.0)
        if self.noise_seed:  # the sample's own noise realisation, the same at every point and controller
            over["seed"] = int(np.random.SeedSequence(self.seed, spawn_key=(sample, zlib.crc32(b"seed")))
                               .generate_state(1)[0] >> 1)
        return scales, over

    def to_json(self) -> dict:
        """The resolved spec (what the manifest's hash covers)."""
        return {"format": FORMAT, "scenario": self.scenario, "controllers": list(self.controllers),
                "samples": self.samples, "seed": self.seed, "description": self.description,
                "set": self.set, "scale": {k: list(v) for k, v in self.scale.items()},
                "vary": [{"key": d.key, d.kind: list(d.args), **({"scale": d.scale} if d.scale else {})}
                         for d in self.vary],
                "base_scenario": self.base_scenario, "controller_keys": self.controller_keys,
                "noise_seed": self.noise_seed, **({"controller_paths": self.controller_paths}
                                                   if self.controller_paths else {})}

    @property
    def sha256(self) -> str:
        return hashlib.sha256(json.dumps(self.to_json(), sort_keys=True, allow_nan=True).encode()).hexdigest()

    def run_command(self, controller: str, overrides: dict) -> str:
        """The ``heli2dof run`` command that reproduces one run of this sweep."""
        return run_command(self.scenario, self.set, self.controller_keys[controller], overrides,
                           self.resolved(controller) if ":" in controller else None)


def run_command(scenario: str, sets: dict, controller_keys: dict, overrides: dict, controller: str | None = None) -> str:
    """``heli2dof run SCENARIO --set ...``: the [set] keys, the keys the controller changes (as
    :func:`controller_keys` gives them), then the drawn values (the order in which a sweep applies them);
    with ``--controller`` for a Python ``controller`` (its resolved ``PATH.py:NAME``)."""
    import shlex

    items = [*sets.items(), *controller_keys.items(), *overrides.items()]
    parts = ["heli2dof", "run", shlex.quote(scenario)]
    for k, v in items:
        parts += ["--set", shlex.quote(f"{k}={toml_value(v)}")]
    if controller is not None:
        parts += ["--controller", shlex.quote(controller)]
    return " ".join(parts)


def _flatten(d: dict, prefix: str = "", leaf: Callable[[dict], bool] = lambda d: False) -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not leaf(v):
            out.update(_flatten(v, key, leaf))
        else:
            out[key] = v
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numeric_shape(v) -> int | None:
    """0 for a number, n for a list of n numbers, None otherwise."""
    if _is_number(v):
        return 0
    if isinstance(v, list) and v and all(_is_number(x) for x in v):
        return len(v)
    return None


def parse_spec(path: str | Path, text: str | None = None) -> Spec:
    """Read and validate a sweep specification; raises :class:`SweepError` naming file and key."""
    from ..scenario.files import load as load_scenario
    from ..scenario.files import override
    from .named_controllers import CONTROLLERS, configure
    from ..scenario import to_dict

    path = Path(path)
    src = str(path)

    def fail(key: str, msg: str):
        raise SweepError(f"{src}: {key}: {msg}" if key else f"{src}: {msg}")

    if text is None:
        if not path.is_file():
            raise SweepError(f"{src}: no such sweep specification")
        text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{src}: not valid TOML: {exc}") from None
    for k in data:
        if k not in TOP_KEYS:
            fail(k, f"unknown key; expected one of {', '.join(TOP_KEYS)}")
    # scenario
    name = data.get("scenario")
    if not isinstance(name, str) or not name:
        fail("scenario", "required: a shipped scenario name (see 'heli2dof list') or a path to a TOML file")
    if name.endswith(".toml") or "/" in name:
        p = Path(name)
        name = str((path.parent / p).resolve()) if not p.is_absolute() else str(p)
    # controllers
    ctrls = data.get("controllers", ["proposed"])
    if isinstance(ctrls, str):
        ctrls = [ctrls]
    if not isinstance(ctrls, list) or not ctrls or not all(isinstance(c, str) for c in ctrls):
        fail("controllers", f"expected a non-empty list of names from {', '.join(CONTROLLERS)}")
    paths = {}
    for c in ctrls:
        if ":" in c:  # a Python controller, PATH.py:NAME (relative to the spec file) or package.module:NAME
            target, _, attr = c.rpartition(":")
            full = c
            if target.endswith(".py") and not Path(target).is_absolute():
                full = f"{(path.parent / target).resolve()}:{attr}"
            from ..controllers.user import load_controller

            try:
                load_controller(full)
            except ScenarioError as exc:
                fail("controllers", str(exc))
            paths[c] = full  # the table keeps the name as written, and this in its controller_path column
            continue
        if c not in CONTROLLERS:
            fail("controllers", f"unknown controller {c!r}; expected one of {', '.join(CONTROLLERS)}")
    if len(set(ctrls)) != len(ctrls):
        fail("controllers", f"each controller may appear once, got {ctrls}")
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        fail("seed", f"expected an integer >= 0, got {seed!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        fail("description", f"expected a string, got {desc!r}")
    # [set]
    sets = data.get("set", {})
    if not isinstance(sets, dict):
        fail("set", "expected a table of dotted scenario keys")
    sets = _flatten(sets)
    try:
        base = load_scenario(name)
    except ScenarioError as exc:
        fail("scenario", str(exc))
    try:
        base = override(base, dict(sets)) if sets else base
    except (ScenarioError, KeyError, TypeError) as exc:
        fail("set", str(exc))
    # [scale]
    scale = data.get("scale", {})
    if not isinstance(scale, dict):
        fail("scale", "expected a table NAME = [values]")
    scales = {}
    for k, v in scale.items():
        if isinstance(v, dict) or "." in k:
            fail(f"scale.{k}", "a scale axis is a plain name (no dots) with a list of numbers")
        if not (isinstance(v, list) and v and all(_is_number(x) for x in v)):
            fail(f"scale.{k}", f"expected a non-empty list of numbers, got {v!r}")
        scales[k] = tuple(float(x) for x in v)
    # [vary]
    vary = data.get("vary", {})
    if not isinstance(vary, dict):
        fail("vary", "expected a table of dotted scenario keys")
    is_dist = lambda d: any(k in DISTRIBUTIONS or k == "scale" for k in d)  # noqa: E731
    flat = _flatten(vary, leaf=is_dist)
    dists = []
    for key, d in flat.items():
        where = f"vary.{key}"
        if key in sets:
            fail(where, "is also fixed in [set]; give it in one place")
        if not isinstance(d, dict):
            fail(where, "expected a distribution { uniform = [lo, hi] }, { normal = [mean, std] }, "
                        "{ grid = [...] } or { list = [...] }")
        kinds = [k for k in d if k in DISTRIBUTIONS]
        extra = [k for k in d if k not in DISTRIBUTIONS and k != "scale"]
        if extra:
            fail(where, f"unknown entry {extra[0]!r}; expected one of {', '.join(DISTRIBUTIONS)} and optionally scale")
        if len(kinds) != 1:
            fail(where, f"expected exactly one of {', '.join(DISTRIBUTIONS)}, got {kinds or 'none'}")
        kind, args = kinds[0], d[kinds[0]]
        sc_name = d.get("scale")
        if sc_name is not None:
            if kind not in ("uniform", "normal"):
                fail(f"{where}.scale", "only uniform and normal draws can be scaled")
            if sc_name not in scales:
                fail(f"{where}.scale", f"no axis {sc_name!r} in [scale]" +
                     (f"; have {', '.join(scales)}" if scales else ""))
        if kind in ("uniform", "normal"):
            names = ("lo", "hi") if kind == "uniform" else ("mean", "std")
            if not (isinstance(args, list) and len(args) == 2):
                fail(where, f"{kind} expects [{names[0]}, {names[1]}], got {args!r}")
            s0, s1 = _numeric_shape(args[0]), _numeric_shape(args[1])
            if s0 is None or s1 is None or s0 != s1:
                fail(where, f"{kind} expects [{names[0]}, {names[1]}] as two numbers or two lists of numbers "
                            f"of the same length (per axis [pitch, yaw]), got {args!r}")
            a, b = np.atleast_1d(np.asarray(args[0], float)), np.atleast_1d(np.asarray(args[1], float))
            if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
                fail(where, f"{kind} parameters must be finite, got {args!r}")
            if kind == "uniform" and np.any(a > b):
                fail(where, f"lo > hi in uniform = {args!r}")
            if kind == "normal" and np.any(b < 0):
                fail(where, f"negative std in normal = {args!r}")
            args = tuple(args)
        else:
            if not (isinstance(args, list) and args):
                fail(where, f"{kind} expects a non-empty list of values, got {args!r}")
            types = {("number" if _is_number(v) else "pair" if _numeric_shape(v) == 2 else type(v).__name__)
                     for v in args}
            if len(types) != 1 or types & {"dict", "list"}:
                fail(where, f"{kind} values must all be numbers, all pairs [pitch, yaw], all strings or all "
                            f"booleans, got {args!r}")
            args = tuple(args)
        dists.append(Dist(key, kind, args, sc_name))
    # the values must be valid scenario values: try the extremes
    for d in dists:
        if d.kind in ("grid", "list"):
            trial = list(d.args)
        elif d.kind == "uniform":
            f = scales[d.scale] if d.scale else (1.0,)
            trial = [_scaled(v, s) for v in d.args for s in (min(f), max(f))]
        else:
            trial = [_scaled(d.args[0], s) for s in (scales[d.scale] if d.scale else (1.0,))]
        for v in trial:
            try:
                override(base, {d.key: v})
            except (ScenarioError, KeyError, TypeError) as exc:
                msg = str(exc).replace("override of ", "").replace("--set ", "")
                fail(f"vary.{d.key}", f"{toml_value(v)} is not a valid value: {msg}")
    has_random = any(d.random for d in dists)
    samples = data.get("samples", None if has_random else 1)
    if samples is None:
        fail("samples", "required when [vary] has random keys (uniform, normal, list)")
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        fail("samples", f"expected an integer >= 1, got {samples!r}")
    # table columns of the parameters
    cols = []
    for k, vals in scales.items():
        cols.append((k, "scale", None, "float"))
    for d in dists:
        proto = d.args[0] if d.kind in ("grid", "list") else d.args[0]
        shape = _numeric_shape(proto)
        if shape == 0 and d.kind in ("grid", "list") and all(isinstance(v, int) for v in d.args):
            cols.append((d.key, d.key, None, "int"))  # an integer key (record_every) stays an integer
        elif shape == 0:
            cols.append((d.key, d.key, None, "float"))
        elif shape is not None:
            names = AXES if shape == 2 else [str(i) for i in range(shape)]
            cols += [(f"{d.key}_{a}", d.key, i, "float") for i, a in enumerate(names)]
        elif isinstance(proto, bool):
            cols.append((d.key, d.key, None, "bool"))
        else:
            cols.append((d.key, d.key, None, "string"))
    ckeys = {}
    flat_base = _flatten(to_dict(base))
    for c in ctrls:
        if ":" in c:
            ckeys[c] = {}  # a Python controller changes no key; it runs in the sampled loop
            continue
        try:
            flat_c = _flatten(to_dict(configure(base, c)))
        except (ScenarioError, ValueError) as exc:
            fail("controllers", f"{c}: {exc}")
        ckeys[c] = {k: v for k, v in flat_c.items() if flat_base.get(k) != v}
    noise_seed = "seed" in flat_base and "seed" not in sets and all(d.key != "seed" for d in dists)
    if noise_seed:
        cols.append(("seed", "seed", None, "int"))
    return Spec(path=src, text=text, scenario=name, controller_keys=ckeys, noise_seed=noise_seed,
                controller_paths=paths, controllers=tuple(ctrls), samples=samples, seed=seed,
                description=desc, set=sets, scale=scales, vary=tuple(dists),
                base_scenario=to_dict(base), param_columns=tuple(cols), base=base)


def _scaled(v, s):
    return [float(x) * s for x in v] if isinstance(v, list) else float(v) * s


# ---------------------------------------------------------------------------- one run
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


# ------------------------------------------------------------------------------ store
def schema(spec: Spec):
    """The Arrow schema of the table of ``spec``."""
    import pyarrow as pa

    types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
    fields = [pa.field("run", pa.int64()), pa.field("point", pa.int64()), pa.field("sample", pa.int64()),
              pa.field("controller", pa.string())]
    if spec.controller_paths:  # only a sweep with a Python controller has it: the tables of the others are unchanged
        fields.append(pa.field("controller_path", pa.string()))
    fields += [pa.field(c, types[t]) for c, _, _, t in spec.param_columns]
    fields += [pa.field("status", pa.string()), pa.field("end_time", pa.float64()), pa.field("event_time", pa.float64()),
               pa.field("constraint_met", pa.bool_()), pa.field("first_violation_time", pa.float64()),
               pa.field("worst_violation", pa.float64())]
    fields += [pa.field(f"{m}_{a}", pa.float64()) for m in PAIR_METRICS for a in AXES]
    fields += [pa.field("violation_steps", pa.int64())]
    fields += [pa.field(c, pa.string()) for c in CLAIMS]
    fields += [pa.field("message", pa.string()), pa.field("wall_time", pa.float64())]
    return pa.schema(fields)


def _write_parquet(rows: list[dict], sch, path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    with atomic_path(path, "wb") as fh:
        pq.write_table(pa.Table.from_pylist(rows, schema=sch), fh)


def _parts(out: Path) -> list[Path]:
    d = out / "runs"
    return sorted(d.glob("part-*.parquet")) if d.is_dir() else []


def load_table(out: str | Path, dedupe: bool = True):
    """Every row of the sweep in ``out`` as a ``pyarrow.Table`` sorted by ``run`` (None without rows).

    Reads ``runs.parquet`` and the chunk files, each verified against the manifest
    (:mod:`heli2dof.analysis.sweep_store`): a damaged file is a :class:`DamagedStore` naming it,
    never a table with its rows silently missing. With ``dedupe`` a run held twice (possible
    only if a process died between writing ``runs.parquet`` and removing the chunks) is kept once.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    out = Path(out)
    columns = n_runs = None
    if (out / "manifest.json").is_file():
        m = read_json(out / "manifest.json", "the sweep's manifest")
        columns, n_runs = m.get("columns"), m.get("n_runs")
    good, damaged = read_store(out, columns, n_runs if isinstance(n_runs, int) else None)
    if damaged:
        raise DamagedStore(out, damaged)
    if not good:
        return None
    tables = [t for _, t in good]
    t = pa.concat_tables(tables, promote_options="default") if len(tables) > 1 else tables[0]
    t = t.take(pc.sort_indices(t, [("run", "ascending")]))
    if dedupe and t.num_rows:
        runs = t.column("run").to_numpy()
        keep = np.ones(runs.size, bool)
        keep[1:] = runs[1:] != runs[:-1]
        if not keep.all():
            t = t.filter(pa.array(keep))
    return t


def recover(spec: Spec, out: Path, log=None) -> None:
    """Set aside every damaged file of the store in ``out`` (its runs are then run again)."""
    good, damaged = read_store(out, schema(spec).names, spec.n_runs)
    if damaged:
        set_aside(out, damaged, log)


def _check_folder(spec: Spec, out: Path) -> dict | None:
    """The existing manifest if ``out`` is a folder of this spec, None if new; refuses otherwise."""
    man = out / "manifest.json"
    if man.is_file():
        try:
            m = read_json(man, "the sweep's manifest")
        except ScenarioError as exc:
            raise SweepError(f"{exc}; heli2dof cannot resume this folder") from None
        if m.get("spec_sha256") != spec.sha256:
            raise SweepError(
                f"{out}: made from a different spec ({m.get('spec_file')}, sha256 {str(m.get('spec_sha256'))[:12]}) "
                f"than {spec.path} (sha256 {spec.sha256[:12]}): its rows would not belong to this sweep; "
                "use another --out, or delete the folder to start over")
        return m
    if out.exists() and (not out.is_dir() or any(p.name != LOCK_NAME for p in out.iterdir())):
        raise SweepError(f"{out}: exists and is not a sweep folder (no manifest.json); use another --out")
    return None


# ----------------------------------------------------------------------------- runners
def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


#: Most worker processes the local backend starts (each is ~170 MB of imported libraries).
MAX_LOCAL_WORKERS = max(64, 8 * (os.cpu_count() or 1))
#: How often the local backend replaces a pool whose worker process died before it gives up.
POOL_RESTARTS = 3


def _local_runner(payload: dict, todo: Iterable[int], workers: int) -> Iterable[dict]:
    """Rows of ``todo`` as they finish, from a pool of ``workers`` spawned processes (or this one).

    A worker that dies (killed, out of memory) breaks the pool: the runs it had not returned
    are resubmitted to a new pool, up to :data:`POOL_RESTARTS` times.
    """
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    if workers == 1:  # same code path as a worker, in this process
        _worker_init(payload)
        for run in todo:
            yield _local_task(run)
        return
    source: Iterator[int] = iter(todo)
    restarts = 0
    while True:
        ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_init, initargs=(payload,))
        pending: dict = {}
        taken: list[int] = []  # a run taken from the plan whose submission has not returned yet

        def submit(run: int) -> None:
            taken.append(run)
            pending[ex.submit(_local_task, run)] = run
            taken.clear()
        try:
            for run in itertools.islice(source, 8 * workers):
                submit(run)
            while pending:
                finished, _ = wait(set(pending), return_when=FIRST_COMPLETED)
                for f in finished:
                    row = f.result()
                    del pending[f]
                    yield row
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
            # the runs the pool had not returned go first, then the rest of the plan (still lazy)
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


def _dask_runner(client, payload: dict, todo: Iterable[int]) -> Iterable[dict]:
    from distributed import as_completed

    nworkers = max(1, len(client.scheduler_info().get("workers", {})))
    window = 8 * nworkers
    it = iter(todo)
    futures = [client.submit(_task, payload, run, pure=False) for run in itertools.islice(it, window)]
    ac = as_completed(futures)
    try:
        for f in ac:
            row = f.result()
            f.release()
            yield row
            nxt = next(it, None)
            if nxt is not None:
                ac.add(client.submit(_task, payload, nxt, pure=False))
    finally:
        for f in futures:
            f.cancel()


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
        st = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items()))
        state = "complete" if self.complete else f"incomplete ({self.already + self.ran}/{self.total})"
        return (f"sweep {Path(spec.path).name}: {self.total} runs, {self.ran} new, {self.already} already "
                f"stored, {self.wall_s:.1f} s; {st}; {state}; wrote {self.out}")


def execute(spec: Spec, out: str | Path, backend: str = "local", workers: int | None = None,
            scheduler: str | None = None, keep_trajectories: int = 0, max_runs: int | None = None,
            chunk_rows: int = 256, flush_seconds: float = 5.0, progress: bool = True,
            connect_timeout: float = 5.0, log: Callable[[str], None] | None = None) -> SweepSummary:
    """Run every run of ``spec`` not yet stored in ``out``; see the module docstring.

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
                           ("--keep-trajectories", keep_trajectories, 0)):
        if v is not None and v < least:
            raise SweepError(f"{spec.path}: {name} {v}: expected an integer >= {least}")
    if backend == "local" and workers is not None and workers > MAX_LOCAL_WORKERS:
        raise SweepError(f"{spec.path}: --workers {workers}: expected at most {MAX_LOCAL_WORKERS} processes on this "
                         f"machine ({default_workers()} cores); use --backend dask for a cluster")
    if not (isinstance(connect_timeout, (int, float)) and math.isfinite(connect_timeout) and connect_timeout > 0):
        raise SweepError(f"{spec.path}: --connect-timeout {connect_timeout}: expected a finite number of seconds > 0")
    workers = workers or default_workers()
    check_size(spec, spec.path)
    manifest = _check_folder(spec, out)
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
                            chunk_rows, flush_seconds, progress, log)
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


def _execute(spec, out, manifest, backend, workers, client, keep, max_runs, chunk_rows, flush_seconds, progress,
             log=None):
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
    payload = {"path": spec.path, "text": spec.text, "sha": spec.sha256, "out": str(out.resolve()), "keep": keep}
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
            _write_parquet(buf, sch, out / "runs" / f"part-{buf[0]['run']:07d}-{uuid.uuid4().hex[:8]}.parquet")
            buf = []
        last_flush = time.perf_counter()

    session = {"backend": backend, "workers": workers if backend == "local" else
               len(client.scheduler_info().get("workers", {})), "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    try:
        if n_todo:
            rows = (_local_runner(payload, todo, workers) if backend == "local" else _dask_runner(client, payload, todo))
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
            for p in _parts(out):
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
