"""A sweep's specification: the TOML file parsed and validated, one parser per part of it.

The format is described in :mod:`heli2dof.analysis.sweep`; :func:`parse_spec` gives the
:class:`Spec`, whose methods number the runs and draw their parameters (the determinism rules
of the sweep are here: :meth:`Dist.draw`, :meth:`Spec.parameters`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
import zlib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ScenarioError, SweepError
from ..codes import AXES
from ..scenario.files import toml_value

FORMAT = "heli2dof-sweep/1"
DISTRIBUTIONS = ("uniform", "normal", "grid", "list")
RANDOM = ("uniform", "normal", "list")
TOP_KEYS = ("scenario", "controllers", "samples", "seed", "description", "batch", "set", "vary", "scale")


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
        """Whether the key is drawn (a kind in :data:`RANDOM`) rather than a grid axis."""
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
    #: runs per worker task (None: :data:`heli2dof.sim.ensemble.LANES`); how the runs are run, not what
    #: they give, so it is not in :meth:`to_json` (nor in the hash): a sweep may resume with another
    batch: int | None = None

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
        """G, the number of grid points: the product of the lengths of :attr:`grid_axes` (1 without any)."""
        return math.prod(len(v) for _, v in self.grid_axes)  # exact (Python int) however large

    @property
    def n_runs(self) -> int:
        """The number of runs planned: grid points x samples x controllers."""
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
        """The resolved spec (what the manifest's hash covers); an infinite value (``plant.u_max =
        inf``, a range ``[-1.0, inf]``) as the string TOML spells it, since JSON has no infinity."""
        return _toml_spelled_infinities({
                "format": FORMAT, "scenario": self.scenario, "controllers": list(self.controllers),
                "samples": self.samples, "seed": self.seed, "description": self.description,
                "set": self.set, "scale": {k: list(v) for k, v in self.scale.items()},
                "vary": [{"key": d.key, d.kind: list(d.args), **({"scale": d.scale} if d.scale else {})}
                         for d in self.vary],
                "base_scenario": self.base_scenario, "controller_keys": self.controller_keys,
                "noise_seed": self.noise_seed, **({"controller_paths": self.controller_paths}
                                                   if self.controller_paths else {})})

    @property
    def sha256(self) -> str:
        """Hex SHA-256 of :meth:`to_json` (keys sorted): the hash in the manifest by which a folder is
        known to be of this spec."""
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


class _Fail:
    """Raises the :class:`SweepError` of a spec file: ``fail(key, message)`` names the file and the key."""

    def __init__(self, src: str):
        self.src = src

    def __call__(self, key: str, msg: str):
        raise SweepError(f"{self.src}: {key}: {msg}" if key else f"{self.src}: {msg}")


def parse_spec(path: str | Path, text: str | None = None) -> Spec:
    """Read and validate a sweep specification; raises :class:`SweepError` naming file and key.

    One parser per part of the spec: the top-level keys (:func:`_parse_scenario`,
    :func:`_parse_controllers`, :func:`_parse_seed_and_description`, :func:`_parse_samples`) and
    the tables ``[set]`` (:func:`_parse_set`), ``[scale]`` (:func:`_parse_scale`) and ``[vary]``
    (:func:`_parse_vary`, one distribution each by :func:`_parse_dist`); then the varied values
    are tried on the scenario (:func:`_check_values`) and the table's columns laid out
    (:func:`_param_columns`).
    """
    from ..scenario import to_dict

    path = Path(path)
    fail = _Fail(str(path))
    if text is None:
        if not path.is_file():
            raise SweepError(f"{path}: no such sweep specification")
        text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML: {exc}") from None
    for k in data:
        if k not in TOP_KEYS:
            fail(k, f"unknown key; expected one of {', '.join(TOP_KEYS)}")
    name = _parse_scenario(data, path, fail)
    ctrls, paths = _parse_controllers(data, path, fail)
    seed, desc = _parse_seed_and_description(data, fail)
    batch = _parse_batch(data, fail)
    sets, base = _parse_set(data, name, fail)
    scales = _parse_scale(data, fail)
    dists = _parse_vary(data, sets, scales, fail)
    _check_values(dists, scales, base, fail)
    samples = _parse_samples(data, dists, fail)
    cols = _param_columns(scales, dists)
    ckeys, flat_base = _controller_keys(ctrls, base, fail)
    noise_seed = "seed" in flat_base and "seed" not in sets and all(d.key != "seed" for d in dists)
    if noise_seed:
        cols.append(("seed", "seed", None, "int"))
    return Spec(path=str(path), text=text, scenario=name, controller_keys=ckeys, noise_seed=noise_seed,
                controller_paths=paths, controllers=tuple(ctrls), samples=samples, seed=seed,
                description=desc, set=sets, scale=scales, vary=tuple(dists), batch=batch,
                base_scenario=to_dict(base), param_columns=tuple(cols), base=base)


def _parse_scenario(data: dict, path: Path, fail) -> str:
    """``scenario``: a shipped name, or a path made absolute from the spec's folder."""
    name = data.get("scenario")
    if not isinstance(name, str) or not name:
        fail("scenario", "required: a shipped scenario name (see 'heli2dof list') or a path to a TOML file")
    if name.endswith(".toml") or "/" in name:
        p = Path(name)
        name = str((path.parent / p).resolve()) if not p.is_absolute() else str(p)
    return name


def _parse_controllers(data: dict, path: Path, fail) -> tuple[list[str], dict]:
    """``controllers``: names of the registry, or Python controllers ``PATH.py:NAME`` (loaded once to
    check them); returns the names as written and ``{name: resolved PATH.py:NAME}`` of the Python ones."""
    from .named_controllers import CONTROLLERS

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
    return ctrls, paths


def _parse_seed_and_description(data: dict, fail) -> tuple[int, str]:
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        fail("seed", f"expected an integer >= 0, got {seed!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        fail("description", f"expected a string, got {desc!r}")
    return seed, desc


def _parse_batch(data: dict, fail) -> int | None:
    """``batch``: runs per worker task, an integer >= 1 (1: the one-run path), or absent."""
    batch = data.get("batch")
    if batch is not None and (not isinstance(batch, int) or isinstance(batch, bool) or batch < 1):
        fail("batch", f"expected an integer >= 1 (runs per worker task; 1: one run at a time), got {batch!r}")
    return batch


def _parse_set(data: dict, name: str, fail):
    """``[set]``: the flattened fixed overrides and the base scenario they give."""
    from ..scenario.files import load as load_scenario
    from ..scenario.files import override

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
    return sets, base


def _parse_scale(data: dict, fail) -> dict:
    """``[scale]``: ``{axis name: tuple of floats}``."""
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
    return scales


def _parse_vary(data: dict, sets: dict, scales: dict, fail) -> list[Dist]:
    """``[vary]``: one :class:`Dist` per dotted key (none of them also in ``[set]``)."""
    vary = data.get("vary", {})
    if not isinstance(vary, dict):
        fail("vary", "expected a table of dotted scenario keys")
    is_dist = lambda d: any(k in DISTRIBUTIONS or k == "scale" for k in d)  # noqa: E731
    dists = []
    for key, d in _flatten(vary, leaf=is_dist).items():
        if key in sets:
            fail(f"vary.{key}", "is also fixed in [set]; give it in one place")
        dists.append(_parse_dist(key, d, scales, fail))
    return dists


def _parse_dist(key: str, d, scales: dict, fail) -> Dist:
    """One entry of ``[vary]``: exactly one distribution, its arguments checked, an optional scale axis."""
    where = f"vary.{key}"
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
        _check_random_args(where, kind, args, fail)
    else:
        if not (isinstance(args, list) and args):
            fail(where, f"{kind} expects a non-empty list of values, got {args!r}")
        types = {("number" if _is_number(v) else "pair" if _numeric_shape(v) == 2 else type(v).__name__)
                 for v in args}
        if len(types) != 1 or types & {"dict", "list"}:
            fail(where, f"{kind} values must all be numbers, all pairs [pitch, yaw], all strings or all "
                        f"booleans, got {args!r}")
    return Dist(key, kind, tuple(args), sc_name)


def _check_random_args(where: str, kind: str, args, fail) -> None:
    """``uniform = [lo, hi]`` or ``normal = [mean, std]``: two numbers or two equal-length lists, finite."""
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


def _check_values(dists: list[Dist], scales: dict, base, fail) -> None:
    """The varied values must be valid scenario values: try the extremes of each on ``base``."""
    from ..scenario.files import override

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


def _parse_samples(data: dict, dists: list[Dist], fail) -> int:
    """``samples``: required with random keys, else 1 by default."""
    has_random = any(d.random for d in dists)
    samples = data.get("samples", None if has_random else 1)
    if samples is None:
        fail("samples", "required when [vary] has random keys (uniform, normal, list)")
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        fail("samples", f"expected an integer >= 1, got {samples!r}")
    return samples


def _param_columns(scales: dict, dists: list[Dist]) -> list[tuple]:
    """The table's parameter columns ``(name, source, index or None, arrow type)``: scale axes, then
    each varied key (a pair as ``<key>_pitch``, ``<key>_yaw``)."""
    cols = []
    for k in scales:
        cols.append((k, "scale", None, "float"))
    for d in dists:
        proto = d.args[0]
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
    return cols


def _controller_keys(ctrls: list[str], base, fail) -> tuple[dict, dict]:
    """``{controller: the scenario keys it changes on base}`` and the flattened base scenario."""
    from ..scenario import to_dict
    from .named_controllers import configure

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
    return ckeys, flat_base


def _scaled(v, s):
    return [float(x) * s for x in v] if isinstance(v, list) else float(v) * s


def _toml_spelled_infinities(obj):
    """``obj`` with every infinite float replaced by ``"inf"`` / ``"-inf"`` (lists, tuples and dicts
    walked); NaN never reaches a spec (the validators refuse it)."""
    if isinstance(obj, float) and math.isinf(obj):
        return "inf" if obj > 0 else "-inf"
    if isinstance(obj, dict):
        return {k: _toml_spelled_infinities(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_toml_spelled_infinities(v) for v in obj]
    return obj
