"""Every key of the scenario schema against values of the wrong type, NaN, +-inf, huge, tiny,
negative and empty: each is either accepted with its documented meaning (the scenario then holds
exactly that value, and every derived count is computed) or refused with exit 2 and a one-line
message naming the key; never a traceback, never a silently different value."""

from __future__ import annotations

import math
import tomllib

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from heli2dof import cli, keydoc
from heli2dof.errors import ResourceLimitError, ScenarioError
from heli2dof.scenario import files

KEYS = [k for k, _ in keydoc.keys()]
SAMPLED = 'loop.mode="sampled"'  # the sensor keys are only valid in the sampled loop

VALUES = ['"text"', '""', "true", "[]", "[1.0, 2.0, 3.0]", "{ a = 1 }", "nan", "inf", "-inf", "1e308", "-1e308",
          "1e-308", "5e-324", "-1", "0", "-0.0", "99999999999999999999999", "-99999999999999999999999",
          "[nan, 0.0]", "[1e308, 1e308]", "[-inf, inf]", "[5e-324, 1e-308]", "[-1, -1]", "[0, 0]"]


from heli2dof.analysis.realism import _flat  # noqa: E402  (the dotted keys of a nested scenario dict)


def _same(given_value, held) -> bool:
    """Is ``held`` exactly ``given_value`` (a number for both axes is a pair; an int a float)?"""
    if isinstance(held, (list, tuple)) and not isinstance(given_value, list):
        return all(_same(given_value, h) for h in held)
    if isinstance(given_value, list):
        return isinstance(held, (list, tuple)) and len(held) == len(given_value) and \
            all(_same(g, h) for g, h in zip(given_value, held))
    if isinstance(given_value, bool) or isinstance(held, bool):
        return given_value is held
    if isinstance(given_value, (int, float)) and isinstance(held, (int, float)):
        return (math.isnan(given_value) and math.isnan(held)) or given_value == held
    return given_value == held


def check(capsys, key: str, text: str) -> None:
    sets = [SAMPLED, f"{key}={text}"]
    argv = ["show", "case1_fair"] + [a for s in sets for a in ("--set", s)]
    code = cli.main(argv)
    cap = capsys.readouterr()
    assert code in (0, 2), (key, text, code, cap.err)
    assert "Traceback" not in cap.err
    if code == 2:
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and key in lines[0], (key, text, cap.err)
        return
    value = tomllib.loads(f"v = {text}")["v"]
    sc = files.load("case1_fair", sets)
    held = _flat(files.to_dict(sc))[key]
    assert _same(value, held), f"--set {key}={text} ran as {held!r}"
    nan = any(isinstance(x, float) and math.isnan(x) for x in (value if isinstance(value, list) else [value]))
    assert not nan, f"--set {key}={text}: NaN accepted"
    # every derived count is computed, and the run limits name a key
    assert sc.n_steps >= 1 and sc.substeps >= 1
    from heli2dof.limits import check_resources

    try:
        check_resources(sc)
    except ResourceLimitError as exc:
        assert any(k in str(exc) for k in ("duration", "record_every", "network.nodes")), str(exc)


@pytest.mark.parametrize("key", KEYS)
def test_every_key_against_extreme_and_wrong_values(capsys, key):
    for text in VALUES:
        check(capsys, key, text)


NUMERIC = [k for k, t in keydoc.keys() if t in ("number", "integer", "[pitch, yaw] (or one number for both)")]


@given(key=st.sampled_from(NUMERIC), x=st.floats(allow_nan=True, allow_infinity=True, width=64))
@example(key="dt", x=1.58969099521155e-10)  # dt dividing the period only to 1e-6: the duration check must blame dt
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_any_float_for_any_numeric_key(capsys, key, x):
    text = "nan" if math.isnan(x) else ("inf" if x == math.inf else "-inf" if x == -math.inf else repr(x))
    check(capsys, key, text)


def test_the_python_loader_refuses_the_same_way():
    with pytest.raises(ScenarioError, match="duration"):
        files.load("case1_fair", ["duration=1e308"])


def test_show_lists_exactly_the_values_the_validator_accepts(capsys):
    from heli2dof.scenario.config import choices

    assert cli.main(["show", "case1_fair"]) == 0
    shown = {line.split(" = ")[0]: line for line in capsys.readouterr().out.splitlines() if " = " in line}
    for key, allowed in choices().items():
        line = shown[key.rsplit(".", 1)[-1]] if key.rsplit(".", 1)[-1] in shown else None
        assert line is not None and all(f'"{v}"' in line for v in allowed), (key, line)
        for v in allowed:
            extra = {"controller.basis": ["network.nodes=256"]}.get(key, []) if v == "fls" else []
            extra += [SAMPLED] if key.startswith("sensor.") else []
            files.load("case1_fair", [*extra, f'{key}="{v}"'])  # every listed value is accepted
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
            files.load("case1_fair", [f'{key}="not_a_choice"'])
    assert '"mpc"' in shown["law"] and '"fls"' in shown["basis"] and "fuzzy" not in shown["basis"]


def test_a_value_that_forces_another_key_blames_the_set(capsys):
    assert cli.main(["show", "case1_fair", "--set", 'controller.basis="fls"']) == 2
    err = capsys.readouterr().err
    assert err.startswith('heli2dof: error: --set controller.basis="fls": controller.basis:')
    assert "forces network.nodes" in err and "case1_fair.toml" not in err


def test_sensor_keys_are_checked_after_controller_switches_to_the_sampled_loop(tmp_path, capsys):
    from pathlib import Path

    pd = Path(__file__).resolve().parents[1] / "examples" / "pd_controller.py"
    assert cli.main(["run", "case1_fair", "--controller", f"{pd}:PDController", "--set", "duration=0.1",
                     "--set", "sensor.counts_per_rev=2048", "--out", str(tmp_path / "o")]) == 0
    assert "counts_per_rev = [2048, 2048]" in (tmp_path / "o" / "scenario.toml").read_text()
