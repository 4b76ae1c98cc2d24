"""The thrust map of the true plant: linear is the identity, quadratic keeps the sign, the dead zone."""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

import heli2dof
from heli2dof.cli import main
from heli2dof.model.thrust import QUADRATIC_GAIN, THRUST_LINEAR, THRUST_QUADRATIC, thrust, thrust_slope

volts = st.floats(-50, 50, allow_nan=False)
zones = st.floats(0, 5, allow_nan=False)
modes = st.sampled_from([THRUST_LINEAR, THRUST_QUADRATIC])


@given(volts)
def test_linear_without_dead_zone_is_the_identity_bit_for_bit(v):
    assert thrust(v, THRUST_LINEAR, QUADRATIC_GAIN, 0.0) == v


@given(volts, zones, modes)
def test_thrust_is_odd_zero_in_the_dead_zone_and_keeps_the_sign(v, dz, mode):
    f = thrust(v, mode, QUADRATIC_GAIN, dz)
    assert thrust(-v, mode, QUADRATIC_GAIN, dz) == -f
    if abs(v) <= dz:
        assert f == 0.0
    else:
        assert math.copysign(1.0, f) == math.copysign(1.0, v)
        assert f != 0.0 or abs(v) - dz < 1e-100  # (only an underflow of k_q (|v| - v0)^2 gives 0)


@given(volts, volts, zones, modes)
def test_thrust_is_monotone(a, b, dz, mode):
    lo, hi = min(a, b), max(a, b)
    assert thrust(lo, mode, QUADRATIC_GAIN, dz) <= thrust(hi, mode, QUADRATIC_GAIN, dz)


@given(volts, zones, modes)
def test_thrust_is_continuous(v, dz, mode):
    # |f(v + e) - f(v)| <= e max|f'| on [v - 1, v + 1]: a jump would break it
    e = 1e-6
    bound = e * (2 * QUADRATIC_GAIN * (abs(v) + 1) if mode == THRUST_QUADRATIC else 1.0)
    assert abs(thrust(v + e, mode, QUADRATIC_GAIN, dz) - thrust(v, mode, QUADRATIC_GAIN, dz)) <= bound * (1 + 1e-6) + 1e-15


@given(st.floats(-40, 40, allow_nan=False), zones, modes)
def test_slope_matches_a_central_finite_difference(v, dz, mode):
    h = 1e-5
    if abs(abs(v) - dz) < 2 * h:
        return  # the kink at the edge of the dead zone
    fd = (thrust(v + h, mode, QUADRATIC_GAIN, dz) - thrust(v - h, mode, QUADRATIC_GAIN, dz)) / (2 * h)
    assert thrust_slope(v, mode, QUADRATIC_GAIN, dz) == pytest.approx(fd, rel=1e-6, abs=1e-8)


def test_identified_quadratic_has_the_papers_slope_near_7_5_volts():
    # L_ff k_q v^2 is the measured 7.3e-5 v^2 N m; its slope equals L_ff at v = 1 / (2 k_q)
    assert 0.0011 * QUADRATIC_GAIN == pytest.approx(7.30e-5)
    assert thrust_slope(1 / (2 * QUADRATIC_GAIN), THRUST_QUADRATIC, QUADRATIC_GAIN, 0.0) == pytest.approx(1.0)


def test_quadratic_thrust_changes_the_simulated_plant_and_linear_keeps_it():
    base = ["duration=1", "loop.mode=\"sampled\""]
    lin = heli2dof.simulate(heli2dof.load_scenario("case1_fair", base))
    same = heli2dof.simulate(heli2dof.load_scenario("case1_fair", base + ["plant.thrust=\"linear\"", "plant.dead_zone=0"]))
    quad = heli2dof.simulate(heli2dof.load_scenario("case1_fair", base + ["plant.thrust=\"quadratic\""]))
    assert np.array_equal(lin.signals, same.signals)
    assert not np.allclose(lin["theta"], quad["theta"])


def test_dead_zone_alone_changes_the_linear_plant():
    base = ["duration=1", "loop.mode=\"sampled\""]
    lin = heli2dof.simulate(heli2dof.load_scenario("case1_fair", base))
    dz = heli2dof.simulate(heli2dof.load_scenario("case1_fair", base + ["plant.dead_zone=3"]))
    assert not np.allclose(lin["theta"], dz["theta"])


@pytest.mark.parametrize("key,value,match", [("plant.thrust", "\"cubic\"", "plant.thrust: must be one of linear, quadratic"),
                                             ("plant.dead_zone", "-1", "plant.dead_zone: must be >= 0"),
                                             ("plant.thrust_gain", "0", "plant.thrust_gain: must be finite and > 0")])
def test_bad_thrust_keys_are_refused(key, value, match):
    with pytest.raises(heli2dof.ScenarioError, match=match):
        heli2dof.load_scenario("case1", [f"{key}={value}"])


def test_feasibility_refuses_a_quadratic_thrust_with_one_line(capsys, tmp_path):
    rc = main(["feasibility", "case1", "--skip-optimal", "--set", "plant.thrust=quadratic", "--out", str(tmp_path / "f")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "plant.thrust = 'quadratic'" in err[0] and "linear" in err[0]


def test_theory_refuses_a_dead_zone(capsys, tmp_path):
    rc = main(["theory", "case2", "--no-run", "--set", "plant.dead_zone=2", "--out", str(tmp_path / "t")])
    assert rc == 2 and "plant.dead_zone" in capsys.readouterr().err


def test_aero2_preset_has_the_user_manuals_inertias():
    sc = heli2dof.load_scenario("aero2_case1_fair")
    assert sc.plant.preset == "quanser_aero2" and sc.plant.nominal.T_pp == 0.0232 and sc.plant.nominal.T_yy == 0.0238
    assert sc.plant.thrust == "quadratic" and sc.plant.dead_zone == (2.0, 2.0)


def test_python_control_true_plant_carries_the_thrust_map():
    pytest.importorskip("control")
    from heli2dof.interop import plant_nlsys
    from heli2dof.sim.loop import plant_rhs
    from heli2dof.sim.simulate import compose

    sc = heli2dof.load_scenario("aero2_case1_fair")
    x = np.array([0.3, -0.8, 0.1, 0.2, 0.0, 0.0])
    dx, row = np.zeros(6), np.zeros(64)
    L = compose(sc)
    for u in ((1.0, -1.5), (9.0, -12.0)):  # inside and beyond the 2 V dead zone
        plant_rhs(0.0, x, u[0], u[1], L.plant_true, L.env, L.ap, dx, row)
        f = plant_nlsys(sc, "true", saturation=True, disturbance_on=True).updfcn(0.0, x[:4], np.array(u), {})
        np.testing.assert_allclose(f, dx[:4], rtol=1e-12, atol=1e-15)
