"""The component loop: sampled mode, sensor, actuator, seed, presets, and the RBF fast path."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from heli2dof import ScenarioError, load_scenario, override, simulate
from heli2dof.components import sensor as sensor_mod
from heli2dof.components.actuator import lag_input
from heli2dof.controllers.approximators import diagonal_centres, rbf_basis, rbf_basis_diagonal
from heli2dof.controllers.rl import has_policy
from heli2dof.analysis.named_controllers import CONTROLLERS, configure
from heli2dof.model.plant import PRESETS, QUANSER_2DOF_HELICOPTER
from heli2dof.scenario import shipped
from heli2dof.scenario.config import Sensor
from heli2dof.sim.simulate import InfeasibleInitialCondition


def _sampled(name, **keys):
    return override(load_scenario(name), {"loop.mode": "sampled", **keys})


# --------------------------------------------------------------------------- RBF fast path
@given(st.lists(st.floats(-60, 60), min_size=8, max_size=8), st.integers(2, 64), st.floats(0.5, 50.0),
       st.floats(-3, 0), st.floats(0.1, 3))
def test_rbf_diagonal_equals_direct_form(x, nodes, variance, low, width):
    x = np.array(x)
    c = diagonal_centres(nodes, low, low + width)
    dv = width / (nodes - 1)
    direct, fast = np.empty(nodes), np.empty(nodes)
    rbf_basis(x, c, variance, direct)
    rbf_basis_diagonal(x, c, low, dv, math.exp(-2 * 8 * dv * dv / variance), variance, fast)
    np.testing.assert_allclose(fast, direct, rtol=1e-10, atol=1e-300)


def test_rbf_diagonal_falls_back_where_the_product_would_underflow():
    c = diagonal_centres(32)
    x = np.full(8, 80.0)  # exponents near -(80 - v)^2 * 8 / 16 < -600
    direct, fast = np.empty(32), np.empty(32)
    rbf_basis(x, c, 16.0, direct)
    rbf_basis_diagonal(x, c, -1.0, 2 / 31, math.exp(-2 * 8 * (2 / 31) ** 2 / 16), 16.0, fast)
    np.testing.assert_array_equal(fast, direct)


# --------------------------------------------------------------------------- sensor
def test_quantisation_of_a_known_angle():
    sp = sensor_mod.parameters(Sensor(counts_per_rev=(2048, 4096)), 1e-3)
    q1, q2 = 2 * math.pi / 2048, 2 * math.pi / 4096
    xp = np.array([0.3, -0.8, 0.1, 0.2, 0.0, 0.0])
    meas = np.empty(4)
    sensor_mod.sense(xp, sp, sensor_mod.initial_state(sp, xp), np.zeros(2), meas)
    assert meas[0] == pytest.approx(q1 * round(0.3 / q1), abs=1e-15)
    assert meas[1] == pytest.approx(q2 * round(-0.8 / q2), abs=1e-15)
    assert abs(meas[0] - 0.3) <= q1 / 2 and meas[0] != 0.3
    assert round(0.3 / q1) == 98  # 0.3 rad is 97.8 counts of 3.07 mrad
    assert meas[2] == 0.1 and meas[3] == 0.2  # velocity "exact"


def test_sampled_run_sees_quantised_angles_and_noise_of_the_stated_spread():
    sc = _sampled("case1_fair", **{"duration": 2.0, "record_every": 1, "sensor.counts_per_rev": [2048, 4096]})
    r = simulate(sc)
    q = 2 * math.pi / 2048
    np.testing.assert_allclose(r["y1"], q * np.round(r["theta"] / q), atol=1e-12)
    sc = override(sc, {"sensor.counts_per_rev": [0, 0], "sensor.noise_std": [0.002, 0.001], "seed": 3})
    r = simulate(sc)
    n = r["y1"] - r["theta"]
    assert n.size == 2001 and abs(n.std() - 0.002) < 0.0002 and abs(n.mean()) < 0.0002
    assert abs((r["y2"] - r["psi"]).std() - 0.001) < 0.0001


def _response(sp, f, h, n=6000):
    """Steady-state gain and phase of the filter's velocity output to a sampled sine."""
    xp = np.zeros(6)
    ss = sensor_mod.initial_state(sp, xp)
    out = np.empty(n)
    meas = np.empty(4)
    t = np.arange(n) * h
    for k in range(n):
        xp[0] = math.sin(2 * math.pi * f * t[k])
        sensor_mod.sense(xp, sp, ss, np.zeros(2), meas)
        out[k] = meas[2]
    keep = slice(n // 2, n)
    basis = np.column_stack([np.sin(2 * math.pi * f * t[keep]), np.cos(2 * math.pi * f * t[keep])])
    a, b = np.linalg.lstsq(basis, out[keep], rcond=None)[0]
    return complex(a, b)  # out = Re(G e^{jwt})·... as a sin + b cos: G = a + j b for input sin


@pytest.mark.parametrize("f", [1.0, 5.0, 20.0, 50.0])
def test_velocity_filter_frequency_response(f):
    """The sampled filter against the discrete transfer function it realises (exactly) and against
    the continuous H(s) = w^2 s / (s^2 + 2 zeta w s + w^2) (up to the hold's half-sample delay)."""
    h, cutoff, zeta = 1e-3, 20.0, 0.85
    sp = sensor_mod.parameters(Sensor(velocity="filter", velocity_cutoff=cutoff, velocity_damping=zeta), h)
    g = _response(sp, f, h)
    ad, bd = sensor_mod.filter_matrices(cutoff, zeta, h)
    z = np.exp(2j * math.pi * f * h)
    gd = (np.array([0.0, 1.0]) @ np.linalg.solve(z * np.eye(2) - ad, bd))  # C (zI - A_d)^-1 B_d
    assert abs(g - gd) <= 1e-6 * abs(gd)
    w, s = 2 * math.pi * cutoff, 2j * math.pi * f
    gc = w * w * s / (s * s + 2 * zeta * w * s + w * w) * np.exp(-s * h / 2)
    assert abs(abs(g) / abs(gc) - 1) < 0.02
    assert abs(np.angle(g / gc)) < 0.02


def test_velocity_filter_passes_a_ramp_at_low_frequency():
    h = 1e-3
    sp = sensor_mod.parameters(Sensor(velocity="filter"), h)
    xp = np.zeros(6)
    ss = sensor_mod.initial_state(sp, xp)
    meas = np.empty(4)
    for k in range(2000):
        xp[0] = 0.5 * k * h
        sensor_mod.sense(xp, sp, ss, np.zeros(2), meas)
    # unit DC gain of the derivative; the held staircase leaves a ripple of ~0.1 % at the sampling instants
    assert meas[2] == pytest.approx(0.5, rel=2e-3)


def test_delay_in_samples():
    r0 = simulate(_sampled("case1_fair", duration=0.5, record_every=1))
    r3 = simulate(_sampled("case1_fair", **{"duration": 0.5, "record_every": 1, "sensor.delay": 3}))
    # the measurement at sample k is the plant's state at sample k - 3 (the first three: the initial one);
    # the last row is the final state, recorded with the last sample's measurement held
    np.testing.assert_array_equal(r3["y1"][3:-1], r3["theta"][:-4])
    assert np.all(r3["y1"][:3] == r3["theta"][0])
    assert not np.array_equal(r0["theta"], r3["theta"])


# --------------------------------------------------------------------------- actuator
def test_actuator_lag_step_response():
    """v' = (a - v) / T integrated by the plant's RK4 gives a (1 - exp(-t/T)) to RK4 accuracy."""
    ap = np.array([0.15, 0.05, 0.0, 0.0])
    dt, a = 1e-3, (10.0, -4.0)
    xp = np.zeros(6)
    dx = np.empty(6)

    def f(x):
        lag_input(x, a[0], a[1], ap, dx)
        return dx.copy()

    for _ in range(300):
        k1 = f(xp)
        k2 = f(xp + 0.5 * dt * k1)
        k3 = f(xp + 0.5 * dt * k2)
        k4 = f(xp + dt * k3)
        xp = xp + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = 300 * dt
    assert xp[4] == pytest.approx(a[0] * (1 - math.exp(-t / 0.15)), rel=1e-10)
    assert xp[5] == pytest.approx(a[1] * (1 - math.exp(-t / 0.05)), rel=1e-10)


def test_lag_and_dac_in_a_run():
    sc = _sampled("case1_fair", **{"duration": 1.0, "record_every": 1, "actuator.time_constant": [0.05, 0.05]})
    r = simulate(sc)
    v, su = r["v1"], r["su1"]
    assert v[0] == pytest.approx(su[0])  # started at the first applied command
    dv = np.diff(v) / sc.dt
    np.testing.assert_allclose(dv[10:], ((su - v) / 0.05)[10:-1], rtol=0.05, atol=0.5)
    r = simulate(override(sc, {"actuator.time_constant": [0.0, 0.0], "actuator.dac_step": [0.5, 0.25]}))
    np.testing.assert_allclose(r["v1"] / 0.5, np.round(r["v1"] / 0.5), atol=1e-9)
    np.testing.assert_allclose(r["v1"], 0.5 * np.floor(r["su1"] / 0.5 + 0.5), atol=1e-12)


# --------------------------------------------------------------------------- sampled vs continuous
@pytest.mark.parametrize("controller", ["proposed", "pid", "lqr"])
def test_sampled_loop_converges_to_continuous(controller):
    base = configure(override(load_scenario("case1_fair"), {"duration": 3.0, "dt": 1e-4, "record_every": 10}),
                     controller)
    ref = simulate(base)
    errs = []
    for rate in (200.0, 1000.0, 5000.0):
        r = simulate(override(base, {"loop.mode": "sampled", "loop.rate": rate}))
        assert r.status == "completed"
        errs.append(float(np.abs(np.column_stack([r["e11"], r["e12"]])
                                 - np.column_stack([ref["e11"], ref["e12"]])).max()))
    assert errs[0] > errs[1] > errs[2]
    orders = [math.log(errs[i] / errs[i + 1]) / math.log(5) for i in range(2)]
    assert all(0.7 < o < 1.4 for o in orders), (errs, orders)  # ZOH and Euler: first order in h
    assert errs[-1] < 2e-3


# --------------------------------------------------------------------------- seed
def test_same_seed_same_run_different_seed_different_run(tmp_path):
    from heli2dof.sim.results import write_run

    sc = _sampled("case1_fair", **{"duration": 0.5, "sensor.noise_std": [0.001, 0.001], "seed": 7})
    a, b, c = simulate(sc), simulate(sc), simulate(override(sc, {"seed": 8}))
    np.testing.assert_array_equal(a.signals, b.signals)
    assert not np.array_equal(a.signals, c.signals)
    for name, r in (("a", a), ("b", b)):
        write_run(r, tmp_path / name, figure=False)
    for f in ("trajectory.csv", "scenario.toml"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    strip = lambda p: [l for l in p.read_text().splitlines() if "wall_time" not in l]  # noqa: E731
    assert strip(tmp_path / "a" / "metrics.json") == strip(tmp_path / "b" / "metrics.json")


def test_noise_stream_does_not_depend_on_chunking():
    sc = _sampled("case1_fair", **{"duration": 1.0, "sensor.noise_std": [0.001, 0.001]})
    a = simulate(sc, chunk_seconds=1.0)
    b = simulate(sc, chunk_seconds=0.013)
    np.testing.assert_array_equal(a.signals, b.signals)


# --------------------------------------------------------------------------- every controller, both modes
@pytest.mark.parametrize("name", sorted(shipped()))
def test_every_controller_runs_in_both_modes(name):
    from dataclasses import replace

    from heli2dof.scenario.config import Sensor

    for mode in ("continuous", "sampled"):
        base = load_scenario(name)
        if mode == "continuous" and not base.sensor.ideal:  # a sensor model needs the sampled loop (aero2_*)
            base = replace(base, sensor=Sensor())
        sc = override(base, {"duration": 0.2, "loop.mode": mode})
        for c in CONTROLLERS:
            if c == "mpc":  # builds an NLP per run (seconds): tests/test_mpc.py runs it
                continue
            if c == "rl" and not has_policy(sc):  # trained per scenario: tests/test_rl.py
                continue
            try:
                r = simulate(configure(sc, c))
            except InfeasibleInitialCondition:
                assert c.startswith("atvblf")  # its bounds are active from t = 0
                continue
            assert r.status in ("completed", "barrier_singular", "out_of_range", "diverged")
            assert np.all(np.isfinite(r.signals)) and r.t.size > 0
            assert len(r.worst_tube_violation) == 2 and min(r.worst_tube_violation) >= 0


def test_pid_records_its_own_signals_not_stand_ins():
    r = simulate(configure(override(load_scenario("case1_fair"), {"duration": 0.2}), "pid"))
    assert "z_int1" in r and "Dhat1" not in r and "xi1" not in r
    r = simulate(override(load_scenario("case1_fair"), {"duration": 0.2}))
    assert "Dhat1" in r and "z_int1" not in r


def test_worst_violation_metric():
    from heli2dof.analysis.metrics import compute

    r = simulate(configure(load_scenario("case1"), "pid"))  # runs through its violations
    m = compute(r)
    viol = np.maximum(0, -np.column_stack([r["margin1"], r["margin2"]])).max(axis=0)
    tube = m["worst_tube_violation"]  # whole run, omega z1 against (-Q_g, Q_f)
    assert tube[0] >= viol[0] - 1e-12 and tube[1] >= viol[1] - 1e-12
    assert max(tube) > 0
    assert tube[1] == pytest.approx(viol[1], rel=0.05)  # every step vs every 10th
    # over [T_x, T_y) only: the output constraint itself; never more than the whole run's
    assert m["constraint_met"] is False and 0 < max(m["worst_violation"]) <= max(tube)
    # a controller without a barrier runs on through the violation; the matched PID then lifts the
    # pitch past vertical at 35.3 s, and the rig's range stops it: the status is how it ended
    assert r.status == "out_of_range" and r.event_time > 30.0
    ok = compute(simulate(override(load_scenario("case1_fair"), {"duration": 12.0})))
    assert ok["worst_violation"] == [0.0, 0.0] and ok["worst_tube_violation"] == [0.0, 0.0]
    assert ok["constraint_met"] is True


# --------------------------------------------------------------------------- presets and bad input
def test_quanser_preset():
    sc = load_scenario("case1_fair", ['plant.preset="quanser_2dof_helicopter"'])
    assert sc.plant.nominal == QUANSER_2DOF_HELICOPTER == PRESETS["quanser_2dof_helicopter"]
    sc = load_scenario("case1_fair", ['plant.preset="quanser_2dof_helicopter"', "plant.nominal.m_v=1.5"])
    assert sc.plant.nominal.m_v == 1.5 and sc.plant.nominal.T_pp == 0.0384


@pytest.mark.parametrize("sets,key", [
    (['loop.mode="sampled"', "loop.rate=0"], "loop.rate"),
    (['loop.mode="sampled"', "loop.rate=-5"], "loop.rate"),
    (['loop.mode="sampled"', "loop.rate=300"], "loop.rate"),
    (['loop.mode="sampled"', "loop.rate=2000"], "loop.rate"),
    (['loop.mode="fast"'], "loop.mode"),
    (['loop.mode="sampled"', "sensor.counts_per_rev=[-1, 4096]"], "sensor.counts_per_rev"),
    (['loop.mode="sampled"', "sensor.counts_per_rev=[2048.5, 4096]"], "sensor.counts_per_rev"),
    (['loop.mode="sampled"', "sensor.noise_std=[-0.1, 0]"], "sensor.noise_std"),
    (['loop.mode="sampled"', 'sensor.velocity="tacho"'], "sensor.velocity"),
    (['loop.mode="sampled"', "sensor.delay=-1"], "sensor.delay"),
    (['loop.mode="sampled"', "sensor.velocity_cutoff=0"], "sensor.velocity_cutoff"),
    (["actuator.time_constant=[-0.1, 0]"], "actuator.time_constant"),
    (["actuator.dac_step=-1"], "actuator.dac_step"),
    (["seed=-1"], "seed"),
    (["seed=1.5"], "seed"),
    (['plant.preset="aero3"'], "plant.preset"),
    (["sensor.noise_std=0.01"], "sensor"),  # a sensor model needs the sampled loop
])
def test_bad_loop_sensor_actuator_keys(sets, key):
    with pytest.raises(ScenarioError, match=f": {key}: "):
        load_scenario("case1", sets)


def test_huge_adaptation_gain_is_diverged_not_a_crash(tmp_path):
    """Issue 13, item 7: the weights overflow (W_norm = inf) -> status diverged, finite files."""
    from heli2dof.cli import main

    assert main(["run", "case1_fair", "--set", "network.sigma=0.02", "--set", "network.gain=150000",
                 "--set", "duration=3", "--out", str(tmp_path / "o")]) == 0
    import json

    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["status"] == "diverged" and 0 < m["diverged_time"] < 3
    assert "nan" not in (tmp_path / "o" / "trajectory.csv").read_text().lower()
