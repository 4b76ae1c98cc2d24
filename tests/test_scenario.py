"""Scenario files: shipped cases as printed, round trip, overrides, and the bad-input table."""

import dataclasses
import math

import pytest

from heli2dof import ScenarioError, scenario
from heli2dof.scenario.files import dumps, from_dict, load, override, to_dict


def test_shipped_cases_as_printed():
    c1, c2, c3 = load("case1"), load("case2"), load("case3")
    assert (c1.constraint.T_x, c1.constraint.T_y, c1.initial.x1, c1.controller.k1, c1.controller.k2,
            c1.constraint.mu_1) == (10.0, 30.0, (0.3, -0.8), (15.0, 15.0), (15.0, 15.0), 0.7)
    assert (c2.constraint.T_x, c2.constraint.T_y, c2.initial.x1, c2.controller.k1) == (0.0, 30.0, (0.24, -0.55), (60.0, 60.0))
    assert (c3.constraint.T_x, c3.constraint.T_y, c3.initial.x1, c3.controller.k1, c3.controller.k2,
            c3.constraint.mu_2) == (0.0, 0.0, (0.35, 0.07), (40.0, 40.0), (50.0, 50.0), 0.03)
    for c in (c1, c2, c3):
        assert c.plant.u_max == (24.0, 24.0) and c.plant.u_min == (-24.0, -24.0)
        assert c.controller.do_input == "commanded" and c.controller.tau == 0.01
        assert c.observer.M_D == (10.0, 8.0)
        assert (c.network.nodes, c.network.variance, c.network.gain, c.network.sigma) == (32, 16.0, 15.0, 2.0)
        assert c.constraint.Qf_a == (0.08, 0.08) and c.constraint.Qg_b == (0.025, 0.025)
        assert c.reference.T_x == c.constraint.T_x and c.reference.T_y == c.constraint.T_y
        assert c.initial.x2 == (0.0, 0.0)
        assert c.plant.nominal.L_df == -0.0027


def test_shipped_files_hold_every_key():
    from importlib import resources

    import tomllib

    for name in scenario.shipped():
        data = tomllib.loads(resources.files("heli2dof.scenario.toml").joinpath(f"{name}.toml").read_text())
        assert data == to_dict(load(name)), f"{name}.toml must list every key explicitly"


@pytest.mark.parametrize("name", ["case1", "case2", "case3"])
def test_round_trip(name, tmp_path):
    sc = override(load(name), ["plant.u_max=inf", "plant.u_min=-inf", 'description="a \\"quoted\\" one"'])
    p = tmp_path / "s.toml"
    scenario.save(sc, p)
    assert load(p) == sc
    assert math.isinf(load(p).plant.u_max[0])


def test_required_override_keys_exist():
    sc = load("case1", ["duration=5", "dt=5e-4", "plant.u_min=-30", "plant.u_max=inf",
                        "controller.do_input=applied", "reference.steepness=2"])
    assert (sc.duration, sc.dt, sc.plant.u_min, sc.plant.u_max, sc.controller.do_input, sc.reference.steepness) == (
        5.0, 5e-4, (-30.0, -30.0), (math.inf, math.inf), "applied", 2.0)


def test_override_dict_and_strings_agree():
    a = override(load("case2"), {"controller.k1": (5.0, 6.0), "duration": 3.0})
    b = override(load("case2"), ["controller.k1=[5, 6]", "duration=3"])
    assert a == b


BAD = [
    # (data change, key named in the message, words expected)
    ({"bogus": 1}, "bogus", "unknown key"),
    ({"controller": {"gain": 1}}, "controller.gain", "unknown key"),
    ({"duration": "long"}, "duration", "expected a number"),
    ({"network": {"nodes": 3.5}}, "network.nodes", "expected an integer"),
    ({"controller": {"do_input": 3}}, "controller.do_input", "expected a string"),
    ({"controller": {"do_input": "sometimes"}}, "controller.do_input", "must be one of"),
    ({"constraint": {"T_x": 20.0, "T_y": 10.0}}, "constraint.T_y", "must be >= T_x"),
    ({"reference": {"T_x": 20.0, "T_y": 10.0}}, "reference.T_y", "must be >= T_x"),
    ({"controller": {"k1": [-1, 15]}}, "controller.k1", "> 0"),
    ({"controller": {"k2": 0}}, "controller.k2", "> 0"),
    ({"controller": {"tau": -0.01}}, "controller.tau", "> 0"),
    ({"network": {"variance": 0}}, "network.variance", "> 0"),
    ({"network": {"nodes": 1}}, "network.nodes", ">= 2"),
    ({"constraint": {"mu_1": 0}}, "constraint.mu_1", "> 0"),
    ({"constraint": {"Qf_a": [0.08, -0.1]}}, "constraint.Qf_a", "> 0"),
    ({"constraint": {"Qg_b": 0.2}}, "constraint.Qg_b", "bound stays > 0"),
    ({"controller": {"k1": [1, 2, 3]}}, "controller.k1", "list of length 3"),
    ({"initial": {"x1": [0.1]}}, "initial.x1", "list of length 1"),
    ({"observer": {"M_D": [10, "8"]}}, "observer.M_D", "2 numbers (pitch, yaw), got str '8' in a list of length 2"),
    ({"plant": {"u_max": -1}}, "plant.u_max", "> 0"),
    ({"plant": {"u_min": 5}}, "plant.u_min", "< 0"),
    ({"plant": {"nominal": {"T_pp": -1}}}, "plant.nominal.T_pp", "> 0"),
    ({"plant": {"uncertainty": {"L_ff": -1.5}}}, "plant.uncertainty.L_ff", "> -1"),
    ({"plant": {"uncertainty": {"inertia": 0.1}}}, "plant.uncertainty.inertia", "unknown key"),
    ({"dt": 0.0}, "dt", "> 0"),
    ({"dt": 100.0}, "dt", "<= duration"),
    ({"record_every": 0}, "record_every", ">= 1"),
    ({"plant": 3}, "plant", "expected a table"),
]


def _merge(base, change):
    out = dict(base)
    for k, v in change.items():
        out[k] = _merge(base.get(k, {}), v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


@pytest.mark.parametrize("change,key,words", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_input_names_file_key_and_expectation(change, key, words, tmp_path):
    data = _merge(to_dict(load("case1")), change)
    p = tmp_path / "bad.toml"
    p.write_text(dumps(data))
    with pytest.raises(ScenarioError) as err:
        load(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: {key}: "), msg
    assert words in msg, msg


def test_bad_overrides():
    with pytest.raises(ScenarioError, match="unknown key 'k3'"):
        load("case1", ["controller.k3=1"])
    with pytest.raises(ScenarioError, match="expected KEY=VALUE"):
        load("case1", ["controller.k1"])
    with pytest.raises(ScenarioError, match="below a value"):
        load("case1", ["duration.x=1"])
    with pytest.raises(ScenarioError, match="unknown scenario 'case9'"):
        load("case9")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load("missing.toml")


def test_invalid_toml(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("duration = = 3")
    with pytest.raises(ScenarioError, match=r"x\.toml: not valid TOML"):
        load(p)


def test_from_dict_defaults_are_case1():
    assert from_dict({}) == from_dict(to_dict(load("case1"))).__class__()


# ---- override() rebuilds only the tables an override touches (the others are the scenario's own)

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from heli2dof import keydoc  # noqa: E402
from heli2dof.scenario import files as _files  # noqa: E402

_KEYS = [k for k, _ in keydoc.keys()]
_TEXTS = ["0.1", "-0.1", "1", "0", "-1", "2.5", "0.999", "1e-3", "50", "[0.1, 0.2]", "[1, 2]", "inf", "nan", '"text"',
          '"paper"', '"quanser_aero2"', '"applied"', '"sampled"', "true", "[]"]


def _full_rebuild(sc, over: dict):
    """What override() returned before it reused tables: the whole scenario rebuilt from its dictionary."""
    data = to_dict(sc)
    for key, value in over.items():
        _files.set_path(data, key, value, "override")
    return _files.from_dict(data, f"override of {sc.name}", overridden={k: f"{k}={v!r}" for k, v in over.items()},
                            where="override")


def _outcome(f):
    try:
        return "ok " + repr(f())  # repr: exact floats, -0.0 and nan told apart
    except ScenarioError as exc:
        return "error " + str(exc)


@given(base=st.sampled_from(["case1", "case3", "case2_fair"]),
       pairs=st.lists(st.tuples(st.sampled_from(_KEYS + ["plant.preset"] * 20 + ["plant"] * 5),
                                st.sampled_from(_TEXTS)), min_size=0, max_size=4))
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_override_equals_a_whole_rebuild_for_any_keys_and_values(base, pairs):
    import tomllib

    sc = load(base)
    over = {}
    for key, text in pairs:
        value = tomllib.loads(f"v = {text}")["v"]
        over[key] = {"uncertainty": {"T_pp": value}} if key == "plant" else value
    assert _outcome(lambda: override(sc, over)) == _outcome(lambda: _full_rebuild(sc, over))


def test_override_with_a_new_preset_takes_that_presets_nominal_parameters():
    from heli2dof.model.plant import PRESETS

    sc = load("case1")
    for name in PRESETS:
        got = override(sc, {"plant.preset": name})
        assert got.plant.preset == name and got == _full_rebuild(sc, {"plant.preset": name})
        assert dataclasses.asdict(got.plant.nominal) == dataclasses.asdict(PRESETS[name])


def test_override_shares_the_tables_it_does_not_touch():
    sc = load("case3")
    got = override(sc, {"plant.uncertainty.T_pp": 0.1})
    assert got.plant.uncertainty.T_pp == 0.1
    assert got.controller is sc.controller and got.plant.nominal is sc.plant.nominal
    assert got.plant is not sc.plant and got == _full_rebuild(sc, {"plant.uncertainty.T_pp": 0.1})
