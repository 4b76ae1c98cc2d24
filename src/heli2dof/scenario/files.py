"""Scenario files: TOML in, TOML out, dotted-key overrides.

A scenario file holds the whole configuration of a run (:class:`heli2dof.scenario.config.Scenario`),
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
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .coerce import coerce, field_types
from .config import Scenario
from ..errors import ConfigError, ScenarioError


def shipped() -> dict[str, str]:
    """The shipped scenarios: name -> description."""
    out = {}
    for entry in sorted(resources.files("heli2dof.scenario.toml").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text())
            out[entry.name[:-5]] = data.get("description", "")
    return out


#: Largest scenario file read, bytes (the shipped ones are about 2 kB).
MAX_FILE_BYTES = 1_000_000


def _read(name_or_path: str | Path) -> tuple[dict, str]:
    if isinstance(name_or_path, bytes) or not isinstance(name_or_path, (str, Path)) and not hasattr(name_or_path, "__fspath__"):
        raise ScenarioError(f"expected a scenario name or a path, got {type(name_or_path).__name__} {name_or_path!r:.60}")
    text_arg = str(name_or_path)
    if text_arg == "" or "\0" in text_arg:
        raise ScenarioError(f"{text_arg!r}: expected a scenario name or a path to a TOML file")
    p = Path(name_or_path)
    looks_like_path = p.suffix == ".toml" or "/" in text_arg or "\\" in text_arg or not isinstance(name_or_path, str)
    if is_shipped_name(name_or_path):
        entry = resources.files("heli2dof.scenario.toml").joinpath(f"{text_arg}.toml")
        text, source = entry.read_text(encoding="utf-8"), f"{text_arg}.toml"
    elif looks_like_path or p.exists():
        if p.is_dir():
            raise ScenarioError(f"{_show(p)}: is a folder, not a scenario file (give the TOML file, e.g. {p / 'scenario.toml'})")
        if not p.exists():
            raise ScenarioError(f"{_show(p)}: no such scenario file")
        if not p.is_file():
            raise ScenarioError(f"{_show(p)}: not a regular file")
        try:
            size = p.stat().st_size
            if size > MAX_FILE_BYTES:
                raise ScenarioError(f"{_show(p)}: {size} bytes; a scenario file may have at most {MAX_FILE_BYTES} "
                                    "(is it a scenario file?)")
            raw = p.read_bytes()
        except OSError as exc:
            raise ScenarioError(f"{_show(p)}: cannot read: {exc.strerror or exc}") from None
        if b"\0" in raw:
            raise ScenarioError(f"{_show(p)}: a binary file, not a TOML scenario file")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{_show(p)}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                                "a scenario file is TOML in UTF-8") from None
        source = str(p)
    else:
        raise ScenarioError(f"unknown scenario {text_arg!r}: not a file, and not one of {', '.join(shipped())}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{_show(source)}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{_show(source)}: not valid TOML: nested too deeply") from None
    return data, source


def is_shipped_name(name_or_path) -> bool:
    """Whether :func:`load` reads ``name_or_path`` as a shipped scenario (not as a file)."""
    if not isinstance(name_or_path, str) or not name_or_path or "/" in name_or_path or "\\" in name_or_path \
            or name_or_path.endswith(".toml") or "\0" in name_or_path:
        return False
    return resources.files("heli2dof.scenario.toml").joinpath(f"{name_or_path}.toml").is_file()


def default_folder(name_or_path, scenario: Scenario) -> str:
    """The folder name under ``results/`` a command writes by default.

    A shipped scenario writes ``results/<name>/``; a scenario file writes
    ``results/<file stem>/`` (``my.toml`` -> ``results/my/``), so that a copied file whose
    ``name`` is ``case1`` never overwrites the results of the shipped ``case1``.
    """
    if is_shipped_name(name_or_path):
        return scenario.name
    stem = Path(name_or_path).stem
    return stem if stem and stem not in (".", "..") else scenario.name


def load(name_or_path: str | Path, overrides: Iterable[str] = ()) -> Scenario:
    """Load a shipped scenario by name or a TOML file by path, then apply ``KEY=VALUE`` overrides.

    A bare name (no ``/``, no ``.toml``) is a shipped scenario first, then a file of that name.
    An error in a value given by an override names the override, not the file.
    """
    overrides = _override_list(overrides)
    data, source = _read(name_or_path)
    data = apply_overrides(data, overrides, source)
    return from_dict(data, source, overridden=_override_keys(overrides))


def _override_list(overrides) -> list[str]:
    if isinstance(overrides, str):
        return [overrides]
    if isinstance(overrides, (bytes, dict)) or not isinstance(overrides, Iterable):
        raise ScenarioError(f"overrides: expected KEY=VALUE strings, got {type(overrides).__name__}")
    out = list(overrides)
    for o in out:
        if not isinstance(o, str):
            raise ScenarioError(f"overrides: expected KEY=VALUE strings, got {type(o).__name__} {o!r:.60}")
    return out


def _override_keys(overrides: Iterable[str]) -> dict[str, str]:
    """Dotted key -> the override text that set it (the last one wins)."""
    out = {}
    for text in overrides:
        key = text.partition("=")[0].strip()
        out[key] = text
    return out


def override(scenario: Scenario, overrides: Iterable[str] | dict | str) -> Scenario:
    """A copy of ``scenario`` with ``KEY=VALUE`` strings (or a ``{key: value}`` dict) applied.

    One string is one override (``override(sc, "duration=2")``).

    >>> override(load("case1"), {"plant.u_max": float("inf"), "duration": 5.0}).duration
    5.0
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f"override() needs a Scenario first, got {type(scenario).__name__}")
    if isinstance(overrides, dict):
        data = to_dict(scenario)
        for key, value in overrides.items():
            if not isinstance(key, str):
                raise ScenarioError(f"override key {key!r}: expected a dotted key string such as 'plant.u_max'")
            set_path(data, key, _plain(value), "override")
        keys = {k: f"{k}={value!r}" for k, value in overrides.items()}
        where = "override"
    else:
        overrides = _override_list(overrides)
        data = apply_overrides(to_dict(scenario), overrides)
        keys = _override_keys(overrides)
        where = "--set"
    touched = set(keys) | ({"plant.nominal"} if "plant.preset" in keys else set())  # set_path drops it
    return from_dict(data, f"override of {scenario.name}", overridden=keys, where=where,
                     reuse=(scenario, frozenset(touched)))


def _plain(value):
    """numpy values and tuples as the plain Python values a scenario file would hold."""
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _show(text) -> str:
    """``text`` as is if it is printable on one line, else its repr (keys, file names in messages)."""
    text = str(text)
    return text if text.isprintable() else repr(text)


def parse_override(text: str) -> tuple[str, Any]:
    """``"plant.u_max=inf"`` -> ``("plant.u_max", inf)``; the value is parsed as TOML."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set {text!r}: expected KEY=VALUE, for example plant.u_max=inf")
    if "\n" in raw or "\r" in raw:
        raise ScenarioError(f"--set {_show(key)}: the value must be on one line")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word is a string: controller.do_input=applied
    except RecursionError:
        raise ScenarioError(f"--set {_show(key)}: the value is nested too deeply") from None
    return key, value


def apply_overrides(data: dict, overrides: Iterable[str], source: str = "--set") -> dict:
    """A copy of ``data`` with each ``KEY=VALUE`` set at its dotted path (keys must exist)."""
    import copy

    out = copy.deepcopy(data)
    for text in overrides:
        set_path(out, *parse_override(text))
    return out


def set_path(data: dict, key: str, value: Any, where: str = "--set") -> None:
    """Set the dotted ``key`` of the nested scenario dictionaries ``data`` to ``value``, in place:
    the one override setter (``--set``, :func:`override`, the sweeps through it).

    The key must name a field of :class:`Scenario` (:class:`ScenarioError` otherwise, naming
    ``where``); missing tables are created. Setting ``plant.preset`` drops ``[plant.nominal]``,
    so that the new preset's parameters apply, not the old ones.
    """
    _check_known_path(key, where)
    if key == "plant.preset" and isinstance(data.get("plant"), dict):
        data["plant"].pop("nominal", None)
    node = data
    *parents, last = key.split(".")
    for part in parents:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{where} {_show(key)}: {_show(part)} is not a table")
    node[last] = value


def _check_known_path(key: str, where: str = "--set") -> None:
    cls: Any = Scenario
    for part in key.split("."):
        if not dataclasses.is_dataclass(cls):
            raise ScenarioError(f"{where} {_show(key)}: {part!r} is below a value, not a table")
        hints = field_types(cls)
        if part not in hints:
            raise ScenarioError(f"{where} {_show(key)}: unknown key {part!r}; expected one of {', '.join(hints)}")
        cls = hints[part]


def _coerce(value: Any, hint: Any, key: str, reuse=None) -> Any:
    """A value of the file as its field's type: a table builds its section, the rest is :func:`coerce`."""
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(key, f"expected a table, got {type(value).__name__} {value!r}")
        return _build(hint, value, key, reuse)
    return coerce(value, hint, key)


def _touches(touched: frozenset, key: str) -> bool:
    """Does one of the dotted keys ``touched`` name the table ``key``, a key below it or a table above it?"""
    return any(t == key or t.startswith(key + ".") or key.startswith(t + ".") for t in touched)


def _build(cls, data: dict, prefix: str, reuse: tuple | None = None):
    """``cls`` built from ``data`` (the section at ``prefix``), validated. ``reuse = (built, touched)``
    (:func:`override`): ``built`` is this section as it was before the dotted keys ``touched`` were
    set in ``data``; a table below it that none of them touches is ``built``'s own, already built
    and validated from the same values, so it is taken as is (a section's validity depends on its
    own values alone). A sweep overrides a few keys per run: rebuilding every table cost about
    2-4 ms a run, against about 50 ms for a 50 s run of the batched loop."""
    hints = field_types(cls)
    unknown = [k for k in data if k not in hints]
    if unknown:
        where = f"{prefix}." if prefix else ""
        raise ConfigError(f"{where}{_show(unknown[0])}", f"unknown key; expected one of {', '.join(hints)}")
    kwargs = {}
    for k, v in data.items():
        key = f"{prefix}.{k}" if prefix else k
        old = getattr(reuse[0], k, None) if reuse is not None else None
        if old is not None and dataclasses.is_dataclass(hints[k]) and dataclasses.is_dataclass(old):
            kwargs[k] = old if not _touches(reuse[1], key) else _coerce(v, hints[k], key, (old, reuse[1]))
        else:
            kwargs[k] = _coerce(v, hints[k], key)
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


def from_dict(data: dict, source: str = "<dict>", overridden: dict | None = None, where: str = "--set",
              reuse: tuple | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from nested dictionaries (missing keys take defaults).

    ``overridden`` maps the dotted keys that overrides set to their text: an error in one of
    them names the override (``--set controller.k1=-3: controller.k1: ...``) instead of
    ``source``; a check between two keys blames the one that was overridden. ``reuse = (scenario,
    touched)``: ``data`` is ``to_dict(scenario)`` with the dotted keys ``touched`` set, and the
    tables none of them touches are taken from ``scenario`` unbuilt (:func:`override`).
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a table of keys, got {type(data).__name__}")
    try:
        return _build(Scenario, _with_preset(data), "", reuse)
    except ConfigError as exc:
        key, message = exc.key, exc.message
        overridden = overridden or {}
        if not _covered(key, overridden):
            for other, msg in exc.related.items():
                if _covered(other, overridden):
                    key, message = other, msg
                    break
        by = _covered(key, overridden)
        if by:
            raise ScenarioError(f"{where} {by}: {key}: {message}") from None
        raise ScenarioError(f"{_show(source)}: {key}: {message}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: nested too deeply") from None


def _covered(key: str, overridden: dict) -> str | None:
    """The override that set ``key`` or a table above it, if any."""
    for k, text in overridden.items():
        if key == k or key.startswith(k + "."):
            return text
    return None


def to_dict(scenario: Scenario) -> dict:
    """The fully resolved configuration as nested dictionaries (TOML-ready)."""

    def conv(obj):
        if dataclasses.is_dataclass(obj):
            return {f.name: conv(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if isinstance(obj, tuple):
            return [conv(v) for v in obj]
        return obj

    return conv(scenario)


def toml_value(v: Any) -> str:
    """A value as TOML text that parses back to exactly ``v``: the one TOML value writer.

    Floats by ``repr`` (``inf``, ``-inf``, ``nan`` as TOML spells them), numpy scalars as their
    Python values, tuples as lists, strings with TOML's escapes (control characters as ``\\uXXXX``).
    Raises ``TypeError`` for anything else.
    """
    if isinstance(v, np.generic):
        v = v.item()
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
        return '"' + "".join(_toml_char(c) for c in v) + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _toml_char(c: str) -> str:
    if c == "\\":
        return "\\\\"
    if c == '"':
        return '\\"'
    if ord(c) < 32 or ord(c) == 127:
        return {"\n": "\\n", "\t": "\\t", "\r": "\\r"}.get(c, f"\\u{ord(c):04x}")
    return c


def _toml_key(k: str) -> str:
    import re

    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else toml_value(k)


def dumps(data: dict) -> str:
    """Write nested dictionaries of numbers, strings and lists as TOML."""
    lines: list[str] = []

    def table(d: dict, path: list[str]) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in d.items() if isinstance(v, dict)}
        if path and (scalars or not tables):
            lines.append(f"\n[{'.'.join(_toml_key(p) for p in path)}]")
        for k, v in scalars.items():
            lines.append(f"{_toml_key(k)} = {toml_value(v)}")
        for k, v in tables.items():
            table(v, path + [k])

    table(data, [])
    return "\n".join(lines).lstrip("\n") + "\n"


def save(scenario: Scenario, path: str | Path) -> None:
    """Write the fully resolved ``scenario`` as a TOML file that :func:`load` reads back as is."""
    from ..storage import write_text

    write_text(Path(path), dumps(to_dict(scenario)))
