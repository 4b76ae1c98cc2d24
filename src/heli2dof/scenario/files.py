"""Scenario files: TOML in, TOML out, dotted-key overrides.

A scenario file holds the whole configuration of a run (:class:`heli2dof.config.Scenario`),
key for key. Shipped scenarios live in ``heli2dof/scenario/toml/*.toml``; :func:`load`
takes a shipped name (``"case1"``) or a path. Errors name the file, the dotted key and
what was expected::

    case1.toml: controller.k1: must be finite and > 0, got (-1.0, 15.0)

Per-axis values may be written as one number (used for both axes) or a list
``[pitch, yaw]``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

from .config import Scenario
from ..errors import ConfigError, ScenarioError

_PAIR = tuple[float, float]
_INT_PAIR = tuple[int, int]


def shipped() -> dict[str, str]:
    """The shipped scenarios: name -> description."""
    out = {}
    for entry in sorted(resources.files("heli2dof.scenario.toml").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text())
            out[entry.name[:-5]] = data.get("description", "")
    return out


def _read(name_or_path: str | Path) -> tuple[dict, str]:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"{p}: no such scenario file")
        text, source = p.read_text(), str(p)
    else:
        entry = resources.files("heli2dof.scenario.toml").joinpath(f"{name_or_path}.toml")
        if not entry.is_file():
            raise ScenarioError(f"unknown scenario {str(name_or_path)!r}: not a file, and not one of "
                                f"{', '.join(shipped())}")
        text, source = entry.read_text(), f"{name_or_path}.toml"
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None


def load(name_or_path: str | Path, overrides: Iterable[str] = ()) -> Scenario:
    """Load a shipped scenario by name or a TOML file by path, then apply ``KEY=VALUE`` overrides."""
    data, source = _read(name_or_path)
    data = apply_overrides(data, overrides, source)
    return from_dict(data, source)


def override(scenario: Scenario, overrides: Iterable[str] | dict) -> Scenario:
    """A copy of ``scenario`` with ``KEY=VALUE`` strings (or a ``{key: value}`` dict) applied.

    >>> override(load("case1"), {"plant.u_max": float("inf"), "duration": 5.0}).duration
    5.0
    """
    if isinstance(overrides, dict):
        data = to_dict(scenario)
        for key, value in overrides.items():
            _check_known_path(key)
            if key == "plant.preset":
                data["plant"].pop("nominal", None)  # the new preset's parameters, not the old ones
            node = data
            *parents, last = key.split(".")
            for part in parents:
                node = node[part]
            node[last] = list(value) if isinstance(value, tuple) else value
    else:
        data = apply_overrides(to_dict(scenario), overrides)
    return from_dict(data, f"override of {scenario.name}")


def parse_override(text: str) -> tuple[str, Any]:
    """``"plant.u_max=inf"`` -> ``("plant.u_max", inf)``; the value is parsed as TOML."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set {text!r}: expected KEY=VALUE, for example plant.u_max=inf")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word is a string: controller.do_input=applied
    return key, value


def apply_overrides(data: dict, overrides: Iterable[str], source: str = "--set") -> dict:
    """A copy of ``data`` with each ``KEY=VALUE`` set at its dotted path (keys must exist)."""
    import copy

    out = copy.deepcopy(data)
    for text in overrides:
        key, value = parse_override(text)
        _check_known_path(key)
        if key == "plant.preset" and isinstance(out.get("plant"), dict):
            out["plant"].pop("nominal", None)  # the new preset's parameters, not the old ones
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"--set {key}: {part} is not a table")
        node[parts[-1]] = value
    return out


def _check_known_path(key: str) -> None:
    cls: Any = Scenario
    for part in key.split("."):
        if not dataclasses.is_dataclass(cls):
            raise ScenarioError(f"--set {key}: {part!r} is below a value, not a table")
        hints = typing.get_type_hints(cls)
        if part not in hints:
            raise ScenarioError(f"--set {key}: unknown key {part!r}; expected one of {', '.join(hints)}")
        cls = hints[part]


def _coerce(value: Any, hint: Any, key: str) -> Any:
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(key, f"expected a table, got {type(value).__name__} {value!r}")
        return _build(hint, value, key)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, f"expected true or false, got {type(value).__name__} {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"expected a number, got {type(value).__name__} {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, f"expected an integer, got {type(value).__name__} {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"expected a string, got {type(value).__name__} {value!r}")
        return value
    if hint == _PAIR:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return (float(value), float(value))
        if (isinstance(value, list) and len(value) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            return (float(value[0]), float(value[1]))
        got = f"a list of length {len(value)}" if isinstance(value, list) else f"{type(value).__name__} {value!r}"
        raise ConfigError(key, f"expected a number or a list of 2 numbers [pitch, yaw], got {got}")
    if hint == _INT_PAIR:
        if isinstance(value, int) and not isinstance(value, bool):
            return (value, value)
        if isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) and not isinstance(v, bool)
                                                               for v in value):
            return (value[0], value[1])
        got = f"a list of length {len(value)}" if isinstance(value, list) else f"{type(value).__name__} {value!r}"
        raise ConfigError(key, f"expected an integer or a list of 2 integers [pitch, yaw], got {got}")
    raise TypeError(f"unsupported field type {hint!r} at {key}")  # pragma: no cover - programming error


def _build(cls, data: dict, prefix: str):
    hints = typing.get_type_hints(cls)
    unknown = [k for k in data if k not in hints]
    if unknown:
        where = f"{prefix}." if prefix else ""
        raise ConfigError(f"{where}{unknown[0]}", f"unknown key; expected one of {', '.join(hints)}")
    kwargs = {k: _coerce(v, hints[k], f"{prefix}.{k}" if prefix else k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise exc.under(prefix) from None


def _with_preset(data: dict) -> dict:
    """Missing ``[plant.nominal]`` keys default to the parameter set ``plant.preset`` names."""
    from ..model.plant import PRESETS

    plant = data.get("plant")
    if not isinstance(plant, dict) or not isinstance(plant.get("preset"), str) or plant["preset"] not in PRESETS:
        return data
    nominal = plant.get("nominal", {})
    if not isinstance(nominal, dict):
        return data
    base = dataclasses.asdict(PRESETS[plant["preset"]])
    return {**data, "plant": {**plant, "nominal": {**base, **nominal}}}


def from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Build and validate a :class:`Scenario` from nested dictionaries (missing keys take defaults;
    missing ``[plant.nominal]`` keys those of ``plant.preset``)."""
    try:
        return _build(Scenario, _with_preset(data), "")
    except ConfigError as exc:
        raise ScenarioError(f"{source}: {exc.key}: {exc.message}") from None


def to_dict(scenario: Scenario) -> dict:
    """The fully resolved configuration as nested dictionaries (TOML-ready)."""

    def conv(obj):
        if dataclasses.is_dataclass(obj):
            return {f.name: conv(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if isinstance(obj, tuple):
            return [conv(v) for v in obj]
        return obj

    return conv(scenario)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps(data: dict) -> str:
    """Write nested dictionaries of numbers, strings and lists as TOML."""
    lines: list[str] = []

    def table(d: dict, path: list[str]) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in d.items() if isinstance(v, dict)}
        if path and (scalars or not tables):
            lines.append(f"\n[{'.'.join(path)}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {_toml_value(v)}")
        for k, v in tables.items():
            table(v, path + [k])

    table(data, [])
    return "\n".join(lines).lstrip("\n") + "\n"


def save(scenario: Scenario, path: str | Path) -> None:
    """Write the fully resolved ``scenario`` as a TOML file that :func:`load` reads back as is."""
    Path(path).write_text(dumps(to_dict(scenario)))
