"""Type checks and coercion of configuration values: the one coercer of heli2dof's scenarios.

:func:`coerce` turns a value given from Python or read from a TOML file into the type of its
field (``float``, ``int``, ``bool``, ``str``, a pitch/yaw pair) or raises
:class:`~heli2dof.errors.ConfigError` naming the key; the dataclasses of
:mod:`heli2dof.scenario.config` run it on every field (:func:`_normalise`) and
:mod:`heli2dof.scenario.files` on every value of a file. The range checks shared by the sections
(:func:`_positive`, :func:`_finite`, :func:`_order`) are here too.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import is_dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError

#: A per-axis value ``(pitch, yaw)``.
Pair = tuple[float, float]
#: A per-axis integer ``(pitch, yaw)``.
IntPair = tuple[int, int]


def _check(ok: bool, key: str, message: str, related: dict | None = None) -> None:
    if not ok:
        raise ConfigError(key, message, related)


_HINTS: dict[type, dict] = {}


def field_types(cls) -> dict:
    """The field types of a configuration dataclass (cached: get_type_hints costs about 1 ms a call)."""
    if cls not in _HINTS:
        import typing

        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _is_real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _is_int(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_))


def _kind(v) -> str:
    if isinstance(v, (tuple, list)):
        return f"a {type(v).__name__} of length {len(v)}"
    r = repr(v)
    return f"{type(v).__name__} {r if len(r) <= 60 else r[:57] + '...'}"


def as_float(name: str, v) -> float:
    """``v`` as a float, refusing an integer that a float cannot hold exactly (10**23, 10**400):
    the run would otherwise use a different value than the one given."""
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if isinstance(v, numbers.Integral) and not (math.isfinite(f) and int(f) == int(v)):
        _check(False, name, f"the integer {v} has no exact float value; give it as a float (e.g. {float(f):.6g}) "
                            "or as a smaller integer" if math.isfinite(f) else
               f"the integer {str(v)[:20]}... is beyond the float range")
    return f


def _kind_pair(v, ok) -> str:
    """What a bad pair is: its kind, or its first bad element when it has the right length."""
    bad = next((x for x in v if not ok(x)), None) if isinstance(v, (tuple, list)) and len(v) == 2 else None
    return _kind(v) if bad is None else f"{_kind(bad)} in a {type(v).__name__} of length 2"


def coerce(v: Any, hint: Any, key: str) -> Any:
    """``v`` as a value of the field type ``hint``, or a :class:`ConfigError` naming ``key``: the one
    type coercion of the configuration (Python objects and TOML files both go through it).

    Numbers of any numeric type (``numpy.int64``, ``numpy.float32``) become ``int``/``float``;
    a pair given as one number, a list, a tuple or a 1-d array becomes a tuple of two; a
    section must be an instance of its class (:func:`heli2dof.scenario.files.from_dict` builds
    sections from tables before they get here).
    """
    if hint is float:
        _check(_is_real(v), key, f"expected a number, got {_kind(v)}")
        return as_float(key, v)
    if hint is int:
        _check(_is_int(v), key, f"expected an integer, got {_kind(v)}")
        return int(v)
    if hint is bool:
        _check(isinstance(v, (bool, np.bool_)), key, f"expected true or false, got {_kind(v)}")
        return bool(v)
    if hint is str:
        _check(isinstance(v, str), key, f"expected a string, got {_kind(v)}")
        try:
            v.encode("utf-8")
        except UnicodeEncodeError:
            _check(False, key, f"must be valid Unicode text (no lone surrogates), got {v!r:.60}")
        return v
    if hint == Pair:
        if _is_real(v):
            return (as_float(key, v),) * 2
        if isinstance(v, np.ndarray):
            v = tuple(v.tolist()) if v.ndim == 1 else v
        _check(isinstance(v, (tuple, list)) and len(v) == 2 and all(_is_real(x) for x in v), key,
               f"expected a number or 2 numbers (pitch, yaw), got {_kind_pair(v, _is_real)}")
        return (as_float(key, v[0]), as_float(key, v[1]))
    if hint == IntPair:
        if _is_int(v):
            return (int(v), int(v))
        if isinstance(v, np.ndarray):
            v = tuple(v.tolist()) if v.ndim == 1 else v
        _check(isinstance(v, (tuple, list)) and len(v) == 2 and all(_is_int(x) for x in v), key,
               f"expected an integer or 2 integers (pitch, yaw), got {_kind_pair(v, _is_int)}")
        return (int(v[0]), int(v[1]))
    if is_dataclass(hint):
        art = "an" if hint.__name__[0] in "AEIOU" else "a"
        _check(isinstance(v, hint), key, f"expected {art} {hint.__name__} (heli2dof.{hint.__name__}(...)), "
               f"got {_kind(v)}")
        return v
    return v


def _normalise(obj) -> None:
    """Check every field of the frozen dataclass ``obj`` against its type, and normalise it (:func:`coerce`)."""
    for name, hint in field_types(type(obj)).items():
        object.__setattr__(obj, name, coerce(getattr(obj, name), hint, name))


def _positive(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        values = value if isinstance(value, tuple) else (value,)
        _check(all(math.isfinite(v) and v > 0 for v in values), name, f"must be finite and > 0, got {value!r}")


def _finite(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        values = value if isinstance(value, tuple) else (value,)
        _check(all(math.isfinite(v) for v in values), name, f"must be finite, got {value!r}")


def _order(obj) -> None:
    """``T_y >= T_x``; blames T_y, or T_x when only T_x was changed (``related``)."""
    _check(obj.T_y >= obj.T_x, "T_y", f"must be >= T_x ({obj.T_x:g}), got {obj.T_y:g}",
           {"T_x": f"must be <= T_y ({obj.T_y:g}), got {obj.T_x:g}"})
