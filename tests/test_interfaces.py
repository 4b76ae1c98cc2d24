"""Your own controller, the gymnasium environment and python-control: issue 9's interfaces."""

import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from heli2dof import load_scenario, override, simulate
from heli2dof.analysis.named_controllers import configure
from heli2dof.controllers.user import BuiltinController, load_controller
from heli2dof.errors import ScenarioError

ROOT = Path(__file__).parent.parent
EXAMPLE = ROOT / "examples" / "pd_controller.py"
SPEC = f"{EXAMPLE}:PDController"


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "heli2dof", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def _short(name="case1_fair", **keys):
    return override(load_scenario(name), {"duration": 2.0, **keys})


# --------------------------------------------------------------------------- the controller interface
def test_builtin_law_driven_from_python_equals_the_compiled_sampled_loop():
    sc = override(configure(_short(), "pid"), {"loop.mode": "sampled", "sensor.counts_per_rev": [2048, 4096],
                                               "sensor.noise_std": 0.001, "sensor.velocity": "filter",
                                               "actuator.time_constant": 0.02, "seed": 5})
    a, b = simulate(sc), simulate(sc, controller=BuiltinController)
    assert a.status == b.status == "completed"
    np.testing.assert_array_equal(a.signals, b.signals)  # same law, same Euler step, same noise stream
    assert b.names == a.names


def test_example_controller_runs_and_records_its_signals():
    factory, label = load_controller(SPEC)
    r = simulate(_short(), controller=factory)
    assert r.status == "completed"
    assert {"pd_e1", "pd_e2"} <= set(r.names)
    np.testing.assert_allclose(r["pd_e1"][1:-1], (r["y1"] - r["theta_d"])[1:-1], atol=1e-12)
    assert max(np.abs(r["e11"][-50:]).max(), np.abs(r["e12"][-50:]).max()) < 0.05


def test_observation_and_preview():
    seen = {}

    class Spy:
        def __init__(self, sc):
            pass

        def reset(self, obs):
            seen["reset"] = obs
            seen["future"] = obs.preview(10.5)

        def step(self, obs):
            seen.setdefault("steps", []).append(obs.t)
            return (0.0, 0.0)

    sc = _short(**{"duration": 0.01})
    simulate(sc, controller=Spy)
    from heli2dof.model.reference import reference

    o, f = seen["reset"], seen["future"]
    assert o.t == 0.0 and np.allclose(o.y, sc.initial.x1) and np.allclose(o.u_max, sc.plant.u_max)
    want = reference(10.5, sc.reference.vector())
    assert f.t == 10.5 and np.allclose(f.xd, want[:2]) and np.allclose(f.xd_dot, want[2:4])
    assert f.omega == 1.0 and np.allclose(f.y, o.y)
    assert np.allclose(np.diff(seen["steps"]), 1e-3)  # once per period at 1 kHz


class _Bad:
    """Good for 0.3 s, then does what ``kind`` says."""

    kind = "raise"

    def __init__(self, sc):
        self.t = 0.0

    def step(self, obs):
        self.t = obs.t
        if obs.t < 0.3 - 1e-9:
            return (1.0, 1.0)
        return {"raise": _boom, "shape": lambda: (1.0, 2.0, 3.0), "nan": lambda: (0.0, math.nan),
                "inf": lambda: (math.inf, 0.0), "signals": lambda: (1.0, 1.0)}[self.kind]()

    def signals(self):
        return {"s": 1.0} if self.kind != "signals" or self.t < 0.3 - 1e-9 else {"other": 1.0}


def _boom():
    raise ValueError("boom")


@pytest.mark.parametrize("bad,needle", [
    ("raise", "ValueError at t = 0.3 s: boom"), ("shape", "expected a sequence of two numbers"),
    ("nan", "non-finite"), ("inf", "non-finite"), ("signals", "returned keys ['other'], expected ['s']"),
])
def test_controller_errors_stop_the_run_with_status_and_message(bad, needle):
    kind = type("Bad", (_Bad,), {"kind": bad})
    r = simulate(_short(), controller=kind)
    assert r.status == "controller_error" and needle in r.message, r.message
    assert r.event_time == pytest.approx(0.3) and r.t.size > 0 and r.t[-1] < r.event_time
    assert np.all(np.isfinite(r.signals)) and "s" in r.names


def test_cli_run_compare_with_the_example(tmp_path):
    r = _cli("run", "case1_fair", "--controller", SPEC, "--set", "duration=1", "--out", tmp_path / "run")
    assert r.returncode == 0, r.stderr
    assert "sampled loop at 1000 Hz" in r.stdout
    head = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert "pd_e1" in head and (tmp_path / "run" / "metrics.json").is_file()
    r = _cli("compare", "case1_fair", "--controllers", f"proposed,pid,{SPEC}", "--set", "duration=1",
             "--out", tmp_path / "cmp")
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "cmp" / "comparison.csv").read_text().splitlines()
    assert len(rows) == 4 and rows[3].startswith(SPEC)


def test_cli_controller_error_is_a_completed_run(tmp_path):
    (tmp_path / "bad.py").write_text("class C:\n    def __init__(self, sc): pass\n"
                                     "    def step(self, obs):\n        if obs.t > 0.2: raise RuntimeError('lost')\n"
                                     "        return (0.0, 0.0)\n")
    r = _cli("run", "case1_fair", "--controller", f"{tmp_path / 'bad.py'}:C", "--set", "duration=1",
             "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    assert "controller_error" in r.stdout and "lost" in r.stdout
    import json

    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["status"] == "controller_error" and "RuntimeError" in m["message"]


@pytest.mark.parametrize("content,name,needle", [
    (None, "C", "no such controller file"),
    ("class D:\n    pass\n", "C", "has no 'C'"),
    ("class C:\n    def __init__(self, sc): pass\n", "C", "no step(obs) method"),
    ("class C:\n    def __init__(self, sc): raise KeyError('gain')\n    def step(self, o): return (0, 0)\n", "C",
     "constructing it with the scenario failed"),
    ("import not_a_module_anywhere\n", "C", "importing it failed"),
])
def test_bad_controller_argument_exits_2(tmp_path, content, name, needle):
    path = tmp_path / "mine.py"
    if content is not None:
        path.write_text(content)
    r = _cli("run", "case1_fair", "--controller", f"{path}:{name}", "--set", "duration=0.1", "--out", tmp_path / "o")
    assert r.returncode == 2, r.stdout + r.stderr
    assert needle in r.stderr and "mine.py" in r.stderr and "Traceback" not in r.stderr


def test_load_controller_by_module_name():
    factory, label = load_controller("heli2dof.controllers.user:BuiltinController")
    assert factory is BuiltinController and label.endswith(":BuiltinController")
    with pytest.raises(ScenarioError, match="expected PATH.py:NAME"):
        load_controller("nocolon")


# --------------------------------------------------------------------------- gymnasium
def test_environment_passes_check_env_without_warnings():
    import gymnasium
    import heli2dof.envs  # noqa: F401  (registers the environment; run alone, nothing else has)
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("heli2dof/Heli2DOF-v0", scenario="case1_fair", overrides={"duration": 0.5})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(x.message) for x in w] == []


def test_pid_as_agent_equals_the_sampled_pid_run():
    import gymnasium
    import heli2dof.envs  # noqa: F401  (registers the environment; run alone, nothing else has)

    sc = override(configure(_short(**{"duration": 3.0}), "pid"), {"loop.mode": "sampled",
                                                                 "sensor.counts_per_rev": [2048, 4096]})
    env = gymnasium.make("heli2dof/Heli2DOF-v0", scenario=sc).unwrapped
    obs, info = env.reset()
    agent = BuiltinController(sc)
    agent.reset(info["observation"])
    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)
    done, steps, ret = False, 0, 0.0
    while not done:
        u = np.array(agent.step(info["observation"]))
        action = np.clip(2 * (u - lo) / (hi - lo) - 1, -1, 1)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        steps += 1
        done = terminated or truncated
    assert truncated and not terminated and steps == 3000
    a, b = simulate(sc), env.result()
    for name in ("theta", "psi", "theta_dot", "psi_dot", "su1", "su2", "e11", "e12"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-9, atol=1e-9, err_msg=name)
    # the return is minus the measured tracking cost, sum of (e1^2 + e2^2) h over the periods
    ise = float(np.sum(((a["y1"] - a["theta_d"]) ** 2 + (a["y2"] - a["psi_d"]) ** 2)[:-1]) * sc.record_every * 1e-3)
    assert ret < 0 and abs(-ret - ise) < 0.1 * ise


def test_environment_terminates_on_violation_and_reset_is_deterministic():
    import gymnasium
    import heli2dof.envs  # noqa: F401  (registers the environment; run alone, nothing else has)

    # without the rig's range: full thrust would otherwise end the episode at the pitch stop first
    env = gymnasium.make("heli2dof/Heli2DOF-v0", scenario="case1_fair",
                         overrides={"sensor.noise_std": 0.01, "loop.mode": "sampled",
                                    "plant.pitch_range": [-math.inf, math.inf],
                                    "plant.yaw_range": [-math.inf, math.inf]}).unwrapped
    o1, _ = env.reset(seed=3)
    s1 = [env.step(np.array([1.0, -1.0]))[0] for _ in range(20)]
    o2, _ = env.reset(seed=3)
    s2 = [env.step(np.array([1.0, -1.0]))[0] for _ in range(20)]
    np.testing.assert_array_equal(np.array(s1), np.array(s2))
    env.reset(seed=4)
    assert not np.array_equal(np.array(s1), np.array([env.step(np.array([1.0, -1.0]))[0] for _ in range(20)]))
    env.reset(seed=0)
    terminated, n = False, 0
    while not terminated and n < 20000:  # full thrust the wrong way: the constraint is left
        _, _, terminated, truncated, info = env.step(np.array([1.0, 1.0]))
        n += 1
    assert terminated and info["constraint_violation"] == 1.0 and info["cost"] == 1.0
    assert np.any(info["constraint_values"] >= 0)
    assert np.allclose(info["u_applied"], env.scenario.plant.u_max)


# --------------------------------------------------------------------------- python-control
def test_plant_nlsys_open_loop_matches_the_simulator_plant():
    import control

    from heli2dof.sim.loop import plant_rhs

    from heli2dof.interop import plant_nlsys

    sc = load_scenario("case1")

    plant = plant_nlsys(sc, "true", saturation=True, disturbance_on=True)
    assert plant.state_labels == ["theta", "psi", "theta_dot", "psi_dot"] and plant.input_labels == ["u1", "u2"]
    t = np.linspace(0, 1.0, 101)
    u = np.vstack([-30 + 60 * t, -5 + 2 * t])  # u1 saturates below 0.1 s and above 0.9 s; linear, as
    # input_output_response interpolates its input between the time points
    x0 = [0.3, -0.8, 0.0, 0.0]
    resp = control.input_output_response(plant, t, u, x0, solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    # heli2dof's plant_rhs (saturation, actuator, disturbance), RK4 at 1e-4 with the input interpolated
    from heli2dof.sim.simulate import compose

    env = compose(sc).env  # the simulator's own environment vector (limits, disturbance, thrust map)
    p, ap, row = sc.plant.true.vector(), np.zeros(4), np.zeros(64)
    x, dt = np.array([*x0, 0.0, 0.0]), 1e-4
    out = [x[:4].copy()]
    dx = np.zeros(6)

    def f(tt, xx):
        plant_rhs(tt, xx, -30 + 60 * tt, -5 + 2 * tt, p, env, ap, dx, row)
        return dx.copy()

    for i in range(10000):
        tt = i * dt
        k1 = f(tt, x)
        k2 = f(tt + dt / 2, x + dt / 2 * k1)
        k3 = f(tt + dt / 2, x + dt / 2 * k2)
        k4 = f(tt + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (i + 1) % 100 == 0:
            out.append(x[:4].copy())
    np.testing.assert_allclose(resp.states.T, np.array(out), rtol=1e-6, atol=1e-7)


def test_linearize_gives_the_jacobian_of_plant_terms():
    """control.linearize of plant_nlsys against the complex-step Jacobian of plant_terms (exact to
    rounding): the python-control system is the simulator's plant."""
    import control

    from heli2dof.interop import plant_nlsys
    from heli2dof.interop.control import equilibrium_input
    from heli2dof.model.plant import plant_terms_numpy

    sc = load_scenario("case1")
    p = sc.plant.nominal.vector()

    def f(x, u):
        b1, b2, n11, n12, n21, n22 = plant_terms_numpy(p, *x)
        return np.array([x[2], x[3], b1 + n11 * u[0] + n12 * u[1], b2 + n21 * u[0] + n22 * u[1]])

    for theta0 in (0.0, 0.4):
        x0, u0 = np.array([theta0, 0, 0, 0], dtype=complex), equilibrium_input(p, theta0).astype(complex)
        A = np.column_stack([f(x0 + 1e-30j * e, u0).imag / 1e-30 for e in np.eye(4)])
        B = np.column_stack([f(x0, u0 + 1e-30j * e).imag / 1e-30 for e in np.eye(2)])
        assert np.allclose(f(x0, u0).real, 0, atol=1e-12)  # an equilibrium
        lin = control.linearize(plant_nlsys(sc, "nominal"), x0.real, u0.real)
        np.testing.assert_allclose(lin.A, A, atol=2e-6)  # control.linearize takes forward differences
        np.testing.assert_allclose(lin.B, B, rtol=1e-6, atol=1e-9)


def test_lqr_uses_the_python_control_linearisation():
    import control

    from heli2dof.controllers.linear import linearise
    from heli2dof.interop import plant_nlsys
    from heli2dof.interop.control import equilibrium_input

    sc = load_scenario("case1")
    p = sc.plant.nominal.vector()
    A, B = linearise(p, 0.1)
    lin = control.linearize(plant_nlsys(sc, "nominal"), [0.1, 0, 0, 0], equilibrium_input(p, 0.1), eps=1e-8)
    np.testing.assert_array_equal(A, lin.A)
    np.testing.assert_array_equal(B, lin.B)


def test_lower_layers_load_no_analysis_or_report_module():
    """The layering the README states: the model, components, controllers, scenarios, the loop and
    the interop layer import nothing of analysis/ or reports/ (sim/results.py, the result files,
    is the named exception and is not imported here)."""
    import subprocess
    import sys

    code = ("import sys, heli2dof.sim.simulate, heli2dof.sim.stepper, heli2dof.controllers.user, "
            "heli2dof.controllers.registry, heli2dof.scenario.files, heli2dof.envs.helicopter, "
            "heli2dof.interop.control; "
            "print(sorted(m for m in sys.modules if m.startswith(('heli2dof.analysis', 'heli2dof.reports'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
