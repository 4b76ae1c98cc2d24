"""Fuzz (hypothesis) over scenario files, ``--set`` values and the Python API's entry points.

Every outcome must be a completed run (exit 0, a complete result folder) or a named error
(exit 2, one ``heli2dof: error: ...`` line), never a traceback. The resource limits are
lowered for these tests so that a random duration or step cannot make a run long; the
limit path is then exercised as well. ``HELI2DOF_FUZZ_EXAMPLES=500 pytest tests/test_fuzz.py``
runs a thorough session (the default keeps ``make test`` fast).
"""

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import heli2dof
from heli2dof import keydoc, limits, storage
from heli2dof.cli import main
from heli2dof.errors import ConfigError, InputError
from heli2dof.scenario import config as _config
from heli2dof.scenario.files import toml_value, to_dict
from heli2dof.sim.simulate import InfeasibleInitialCondition

EXAMPLES = int(os.environ.get("HELI2DOF_FUZZ_EXAMPLES", "12"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
KEYS = [k for k, _ in keydoc.keys()]
NAMED = (InputError, ConfigError, InfeasibleInitialCondition)

leaf = st.one_of(st.booleans(), st.integers(min_value=-(2 ** 70), max_value=2 ** 70),
                 st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                 st.sampled_from([0, 1, -1, 0.5, 1e-3, 1e9, -1e-9, 2, 32, "applied", "pid", "lqr", "none", "atvblf"]))
values = st.recursive(leaf, lambda ch: st.lists(ch, max_size=4)
                      | st.dictionaries(st.text(min_size=1, max_size=6), ch, max_size=3), max_leaves=8)
keys = st.one_of(st.sampled_from(KEYS), st.sampled_from(KEYS), st.sampled_from(KEYS),
                 st.sampled_from(KEYS).map(lambda k: k.rsplit(".", 1)[0]), st.text(max_size=15))
#: Values a scenario might hold: most of them valid, so that many examples complete a run.
plausible = st.one_of(st.floats(1e-3, 100), st.floats(-1, 1), st.integers(1, 40),
                      st.lists(st.floats(-1, 30), min_size=2, max_size=2),
                      st.sampled_from(["applied", "commanded", "pid", "lqr", "none", "atvblf", "fuzzy", True, False]))
any_value = st.one_of(plausible, plausible, values)


def enc(v) -> str:
    """A TOML value (inline tables for dictionaries)."""
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_value(str(k))} = {enc(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(enc(x) for x in v) + "]"
    return toml_value(v)


@pytest.fixture
def small_limits(monkeypatch):
    monkeypatch.setattr(limits, "MAX_STEP_WORK", 60_000)
    monkeypatch.setattr(limits, "MAX_RECORDED_VALUES", 2_000_000)
    monkeypatch.setattr(limits, "MAX_NODES", 256)


def _outcome(args, capsys, out: Path) -> None:
    code = main(args)
    event(f"exit {code}")
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    assert code in (0, 2), (code, cap.err)
    if code == 2:
        assert cap.err.startswith("heli2dof: error: ") and cap.err.count("\n") == 1, cap.err
    else:
        names = {p.name for p in out.iterdir()}
        assert {"trajectory.csv", "metrics.json", "scenario.toml"} <= names and storage.MARKER_NAME not in names
        m = json.loads((out / "metrics.json").read_text())
        assert m["status"] in ("completed", "barrier_singular", "out_of_range", "diverged")
        # the written scenario reads back (whatever unicode the user gave)
        assert heli2dof.load_scenario(out / "scenario.toml").name == m["scenario"]


_counter = iter(range(10 ** 9))


def _fresh(tmp: Path) -> Path:
    return tmp / f"o{next(_counter)}"


@FUZZ
@given(sets=st.lists(st.tuples(keys, st.one_of(any_value.map(enc), st.text(max_size=30))), min_size=1, max_size=3))
def test_fuzz_set_values(sets, tmp_path, capsys, small_limits):
    out = _fresh(tmp_path)
    args = ["run", "case1", "--set", "duration=0.05", *[f"--set={k}={v}" for k, v in sets], "--out", str(out)]
    _outcome(args, capsys, out)


def _put(data: dict, key: str, value) -> None:
    node = data
    *parents, last = key.split(".")
    for part in parents:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[last] = value


@FUZZ
@given(changes=st.lists(st.tuples(keys, any_value), max_size=3),
       raw=st.one_of(st.none(), st.binary(max_size=120), st.text(max_size=120)))
def test_fuzz_scenario_files(changes, raw, tmp_path, capsys, small_limits):
    data = to_dict(heli2dof.load_scenario("case1", ["duration=0.05"]))
    for k, v in changes:
        if k:
            _put(data, k, v)
    p = tmp_path / f"s{next(_counter)}.toml"
    if raw is None:
        p.write_text("\n".join(f"{toml_value(str(k))} = {enc(v)}" for k, v in data.items()) + "\n")
    elif isinstance(raw, bytes):
        p.write_bytes(raw)
    else:
        p.write_text(raw)
    out = _fresh(tmp_path)
    _outcome(["run", str(p), "--out", str(out)], capsys, out)


SECTIONS = [heli2dof.Scenario, heli2dof.Initial, heli2dof.Plant, heli2dof.Controller, heli2dof.Network,
            heli2dof.Observer, heli2dof.Reference, heli2dof.Constraint, heli2dof.Disturbance, heli2dof.PlantUncertainty,
            _config.Loop, _config.Sensor, _config.Actuator, _config.PID, _config.LQR]
py_values = st.one_of(plausible, plausible, leaf, st.none(), st.lists(leaf, max_size=3), st.tuples(leaf, leaf), st.tuples(leaf, leaf, leaf),
                      st.builds(np.int64, st.integers(-5, 50)), st.builds(np.float32, st.floats(-10, 10)),
                      st.builds(lambda a: np.array(a, dtype=float), st.lists(st.floats(-1, 1), max_size=3)),
                      st.sampled_from([heli2dof.Initial(), heli2dof.Plant(), object(), {"x1": 1}]))


@FUZZ
@given(data=st.data())
def test_fuzz_python_api(data, small_limits):
    cls = data.draw(st.sampled_from(SECTIONS))
    names = [f.name for f in __import__("dataclasses").fields(cls)]
    kwargs = data.draw(st.dictionaries(st.sampled_from(names), py_values, max_size=3))
    if cls is heli2dof.Scenario:
        kwargs.setdefault("duration", 0.05)
    try:
        obj = cls(**kwargs)
    except NAMED:
        event("refused")
        return
    event("accepted")
    if isinstance(obj, heli2dof.Scenario):
        try:
            heli2dof.simulate(obj)
        except NAMED:
            pass
        arg = data.draw(st.one_of(st.text(max_size=20), py_values, st.dictionaries(st.text(max_size=10), py_values)))
        try:
            heli2dof.override(obj, arg)
        except NAMED:
            pass
    arg = data.draw(st.one_of(st.text(max_size=20), py_values))
    for f in (heli2dof.simulate, heli2dof.load_scenario):
        try:
            f(arg)
        except NAMED:
            pass


def test_fuzz_examples_are_few_by_default():
    # make test stays fast; the thorough session is opt-in
    assert EXAMPLES <= 50 or os.environ.get("HELI2DOF_FUZZ_EXAMPLES")
    assert math.isfinite(limits.MAX_STEP_WORK)


def test_unicode_and_control_characters_round_trip(tmp_path, capsys):
    out = tmp_path / "u"
    text = 'description="caf\u00e9 \u2603 \\u0001 tab\\t nl\\n \\"q\\" \\\\"'
    assert main(["run", "case1", "--set", "duration=0.05", "--set", text, "--set", 'name="h\u00e9li \u2603"',
                 "--out", str(out)]) == 0
    sc = heli2dof.load_scenario(out / "scenario.toml")
    assert sc.description == 'caf\u00e9 \u2603 \u0001 tab\t nl\n "q" \\' and sc.name == "h\u00e9li \u2603"
    tempfile.gettempdir()
