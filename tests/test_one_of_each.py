"""One of each thing: one symbolic model, one trapezoid, one TOML and one JSON writer, one lock, one
progress bar, one coercer, one override setter, and every constant from one place."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import heli2dof

SRC = Path(heli2dof.__file__).resolve().parent


def _sources():
    for path in sorted(SRC.rglob("*.py")):
        yield path.relative_to(SRC).as_posix(), path.read_text(encoding="utf-8")


def _where(predicate) -> list[str]:
    return [rel for rel, text in _sources() if predicate(text)]


def _numpy_rk4(p, h, x, u, d, input_gain):
    from heli2dof.model.plant import plant_terms

    def f(x, d):
        b1, b2, n11, n12, n21, n22 = plant_terms(p, x[0], x[1], x[2], x[3])
        g = 1.0 if input_gain is None else input_gain
        return np.array([x[2], x[3], b1 + g * (n11 * u[0] + n12 * u[1]) + d[0],
                         b2 + g * (n21 * u[0] + n22 * u[1]) + d[1]])

    k1 = f(x, d[0:2])
    k2 = f(x + h / 2 * k1, d[2:4])
    k3 = f(x + h / 2 * k2, d[2:4])
    k4 = f(x + h * k3, d[4:6])
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("input_gain, staged", [(None, True), (0.8, False)])
def test_the_symbolic_rk4_step_is_the_plants_rk4_step(input_gain, staged):
    from heli2dof.model import symbolic
    from heli2dof.scenario.files import load

    p = load("case1").plant.true.vector()
    rng = np.random.default_rng(3)
    step = symbolic.rk4(p, 0.02, input_gain=input_gain, staged=staged)
    for _ in range(5):
        x = rng.uniform(-1, 1, 4)
        u = rng.uniform(-20, 20, 2)
        d = rng.uniform(-0.3, 0.3, 6 if staged else 2)
        want = _numpy_rk4(p, 0.02, x, u, d if staged else np.tile(d, 3), input_gain)
        got = np.array(step(x, u, d)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_the_symbolic_model_is_built_in_one_module_only():
    building = ("setNumpyMode(", "plant_terms_numpy(p, x[0]", 'ca.Function("rk4"', "opti.solve()")
    assert _where(lambda t: any(b in t for b in building)) == ["model/symbolic.py"]


def test_a_failed_ipopt_solve_falls_back_to_the_last_iterate():
    from heli2dof.model import symbolic

    ca = symbolic.casadi()
    opti = ca.Opti()
    x = opti.variable()
    opti.subject_to(x >= 1)
    opti.subject_to(x <= 0)  # infeasible: IPOPT raises, the fallback returns its last iterate
    opti.minimize(x ** 2)
    opti.solver("ipopt", dict(symbolic.IPOPT_OPTIONS))
    sol, status = symbolic.solve_opti(opti)
    assert status != "solved" and math.isfinite(float(sol.value(x)))


def test_axes_and_the_disturbance_bound_are_defined_once():
    from heli2dof.codes import AXES
    from heli2dof.model.plant import DISTURBANCE_BOUND, disturbance

    assert _where(lambda t: "AXES = (" in t) == ["codes.py"]
    assert _where(lambda t: "[0.2, 0.3]" in t) == []
    t = np.linspace(0, 200, 20001)
    d = np.array([disturbance(x, 1.0, 0.7) for x in t])
    assert np.all(np.abs(d).max(axis=0) <= np.array(DISTURBANCE_BOUND))
    assert AXES == ("pitch", "yaw")


def test_every_integral_uses_the_one_bit_stable_trapezoid():
    from heli2dof.analysis.compare import early_iae
    from heli2dof.sim.metrics import _trapezoid

    assert _where(lambda t: "np.trapezoid(" in t) == []

    class R:
        t = np.linspace(0.0, 3.0, 301)
        _d = {"e11": np.sin(t), "e12": np.cos(3 * t)}

        def __getitem__(self, k):
            return self._d[k]

    r = R()
    w = r.t <= 2.0
    assert early_iae(r, 2.0) == [_trapezoid(np.abs(r[e][w]), r.t[w]) for e in ("e11", "e12")]
    assert early_iae(r, 2.0)[0] == float(np.trapezoid(np.abs(r["e11"][w]), r.t[w]))


def test_the_scenario_variants_do_not_import_the_analysis_layer():
    tree = ast.parse((SRC / "scenario" / "variants.py").read_text(encoding="utf-8"))
    imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if "analysis" in m]
    from heli2dof.analysis import variants
    from heli2dof.scenario import variants as lower

    assert variants.applied_variant is lower.applied_variant and callable(variants.fair_variant)


# ------------------------------------------------------------- one writer, lock, bar, coercer, setter
@given(st.recursive(st.floats(allow_nan=False) | st.integers(-2 ** 63, 2 ** 63 - 1) | st.booleans() | st.text(),
                    lambda inner: st.lists(inner, max_size=4), max_leaves=8))
def test_the_one_toml_value_writer_reads_back_exactly(v):
    import tomllib

    from heli2dof.scenario.files import toml_value

    assert tomllib.loads(f"v = {toml_value(v)}")["v"] == v


def test_one_toml_writer_one_json_writer_one_lock_one_progress_bar():
    from heli2dof.analysis import sweep
    from heli2dof.progress import CountProgress
    from heli2dof.scenario.files import toml_value

    assert _where(lambda t: "def toml_value" in t or "def _toml_value" in t) == ["scenario/files.py"]
    assert sweep.toml_value is toml_value
    assert _where(lambda t: "json.dump(" in t or ("json.dumps(" in t and "indent=" in t)) == ["storage.py"]
    assert _where(lambda t: "O_EXCL" in t or "fcntl.flock(" in t) == ["storage.py"]
    assert _where(lambda t: "isatty" in t) == ["progress.py"]
    assert sweep.SweepProgress is CountProgress


def test_the_json_writer_refuses_nan_and_leaves_the_previous_file(tmp_path):
    from heli2dof.storage import write_json

    p = tmp_path / "m.json"
    write_json(p, {"a": 1.5})
    with pytest.raises(ValueError):
        write_json(p, {"a": float("nan")})
    assert p.read_text() == '{\n  "a": 1.5\n}\n' and [x.name for x in tmp_path.iterdir()] == ["m.json"]


def test_the_folder_lock_refuses_a_second_holder_and_is_free_once_released(tmp_path):
    from heli2dof.errors import OutputBusy
    from heli2dof.storage import release_lock, take_lock

    fd = take_lock(tmp_path)
    with pytest.raises(OutputBusy, match=r"\(pid \d+\)"):
        take_lock(tmp_path)
    release_lock(fd)
    release_lock(take_lock(tmp_path))


def test_python_values_and_file_values_go_through_the_one_coercer(tmp_path):
    from heli2dof import ConfigError, ScenarioError
    from heli2dof.scenario.config import Observer
    from heli2dof.scenario.files import dumps, load

    with pytest.raises(ConfigError) as py:
        Observer(M_D=[10, "8"])
    p = tmp_path / "bad.toml"
    p.write_text(dumps({"observer": {"M_D": [10, "8"]}}))
    with pytest.raises(ScenarioError) as file:
        load(p)
    assert py.value.message in str(file.value)
    assert _where(lambda t: "def _normalise" in t or "def coerce" in t) == ["scenario/coerce.py"]


def test_set_and_override_set_a_dotted_key_through_the_one_setter():
    from heli2dof.scenario.files import load, override

    sc = load("case1")
    assert override(sc, {"plant.preset": "quanser_2dof_helicopter", "duration": 2.0}) == \
        override(sc, ["plant.preset=quanser_2dof_helicopter", "duration=2.0"])
    assert sum(t.count('key.split(".")') for _, t in _sources()) == 2  # set_path and the key check, files.py
