"""Controller (38), (45) and observer (25)-(27) checked through the closed-loop kernel.

The identities below are the steps of the paper's Lyapunov analysis, evaluated on the
compiled right-hand side and differentiated numerically along the closed loop.
"""

from dataclasses import replace

import numpy as np
import pytest

from heli2dof import Scenario
from heli2dof.controllers.backstepping import XC_ALPHA_M, XC_VARRHO, XC_W
from heli2dof.sim.loop import N_PLANT_STATE
from heli2dof.sim.simulate import evaluate

Y_X2 = 2
Y_VARRHO = N_PLANT_STATE + XC_VARRHO  # also the PID/LQR integrators
Y_W = N_PLANT_STATE + XC_W
from heli2dof.scenario.config import Disturbance, Plant, PlantUncertainty
from heli2dof.sim.simulate import initial_state, output_at

IDEAL = Scenario(  # true plant = nominal, no disturbance, no saturation, case-2 style window
    plant=Plant(uncertainty=PlantUncertainty(), u_min=(-np.inf, -np.inf), u_max=(np.inf, np.inf)),
    disturbance=Disturbance(scale=0.0),
)


def _point(scenario, t, seed):
    """A state along a short run, with random observer and weight values."""
    rng = np.random.default_rng(seed)
    y = initial_state(scenario)
    o = output_at(scenario, t, y)
    y[:4] = [o["theta_d"], o["psi_d"], o["theta_d_dot"], o["psi_d_dot"]]
    y[:4] += rng.normal(0, 0.01, 4)
    y[Y_W:] = rng.normal(0, 0.5, y.size - Y_W)
    y[Y_VARRHO:Y_VARRHO + 2] += rng.normal(0, 0.5, 2)
    return y


def _along(scenario, t, y, h):
    """(out(t-h), out(t), out(t+h), dy) with y moved along the exact derivative."""
    ev, dy, out = evaluate(scenario, t, y)
    assert ev == 0
    o_m = output_at(scenario, t - h, y - h * dy)
    o_p = output_at(scenario, t + h, y + h * dy)
    return o_m, dict(zip(o_m, out)), o_p, dy


@pytest.mark.parametrize("t,seed", [(12.0, 0), (20.5, 1), (9.7, 2), (31.0, 3)])
def test_e1_dynamics_after_virtual_control(t, seed):
    """(35) with (38): e1' = beta e2 - k1 e1 (so V1' = -k1 e1^2 + e1 beta e2, (39))."""
    sc = replace(IDEAL, initial=replace(IDEAL.initial, x1=(0.3, -0.5)))
    y = _point(sc, t, seed)
    h = 1e-6
    o_m, o, o_p, _ = _along(sc, t, y, h)
    from heli2dof.model.barrier import barrier_partials
    for ax, k1 in zip((1, 2), sc.controller.k1):
        xi_dot = (o_p[f"xi{ax}"] - o_m[f"xi{ax}"]) / (2 * h)
        z = o[f"e1{ax}"]
        beta = barrier_partials(z, o["omega"], o[f"Qf{ax}"], o[f"Qg{ax}"])[0]
        assert xi_dot == pytest.approx(beta * o[f"e2{ax}"] - k1 * o[f"xi{ax}"], rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("t,seed", [(12.0, 0), (3.0, 1), (40.0, 2)])
def test_control_law_cancels_cross_term(t, seed):
    """With (45) on the ideal plant, x2' = -beta e1 - D_hat + alpha_M' - k2 e2 - M^-1 W^T H + B_true - B.

    On the ideal plant (B_true = B, N_true = N, d = 0, no saturation) this gives
    V2' = -k1 e1^2 - k2 e2^2 + e2 (alpha_M' - alpha') - e2 (D_hat + M^-1 W^T H): the
    cross terms e1 beta e2 of (39) cancel exactly (NOTES 1.5).
    """
    sc = IDEAL
    y = _point(sc, t, seed)
    h = 1e-6
    o_m, o, o_p, dy = _along(sc, t, y, h)
    md = np.array(sc.observer.M_D)
    from heli2dof.controllers.approximators import rbf_basis
    x_in = np.array([o[k] for k in ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d",
                                      "theta_d_dot", "psi_d_dot")])
    hv = np.empty(sc.network.nodes)
    rbf_basis(x_in, sc.network.centres(), sc.network.variance, hv)
    wh = y[Y_W:].reshape(-1, 2).T @ hv
    v1 = v2 = 0.0
    for i, ax in enumerate((1, 2)):
        e1, e2 = o[f"xi{ax}"], o[f"e2{ax}"]
        e1_dot = (o_p[f"xi{ax}"] - o_m[f"xi{ax}"]) / (2 * h)
        alpha_dot = (o_p[f"alpha{ax}"] - o_m[f"alpha{ax}"]) / (2 * h)
        e2_dot = dy[Y_X2 + i] - alpha_dot
        alpha_m_dot = dy[N_PLANT_STATE + XC_ALPHA_M + i]
        v1 += e1 * e1_dot + e2 * e2_dot
        v2 += (-sc.controller.k1[i] * e1 ** 2 - sc.controller.k2[i] * e2 ** 2
               + e2 * (alpha_m_dot - alpha_dot) - e2 * (o[f"Dhat{ax}"] + wh[i] / md[i]))
    assert v1 == pytest.approx(v2, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("mode", ["commanded", "applied"])
def test_observer_estimate_dynamics(mode):
    """(27): D_hat' = M_D (D_obs - D_hat) - W^T H + e2 with D_obs = x2' - B - N u_obs.

    Checked on the uncertain, disturbed, saturated plant, where D_obs contains the model
    error, d(t) and, for the commanded input, N delta(u) (21).
    """
    sc = replace(Scenario(), controller=replace(Scenario().controller, do_input=mode))
    t = 4.0
    y = _point(sc, t, 7)
    y[2:4] += [3.0, -2.0]  # fast enough that u saturates
    ev, dy, out = evaluate(sc, t, y)
    assert ev == 0
    o = dict(zip(output_at(sc, t, y), out))
    assert abs(o["u1"]) > 24 or abs(o["u2"]) > 24, "the check must cover saturation"
    from heli2dof.model.plant import plant_terms
    from heli2dof.controllers.approximators import rbf_basis
    b1, b2, n11, n12, n21, n22 = plant_terms(sc.plant.nominal.vector(), *y[:4])
    uo = (o["u1"], o["u2"]) if mode == "commanded" else (o["su1"], o["su2"])
    d_obs = np.array([dy[2] - b1 - n11 * uo[0] - n12 * uo[1], dy[3] - b2 - n21 * uo[0] - n22 * uo[1]])
    x_in = np.array([o[k] for k in ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d",
                                      "theta_d_dot", "psi_d_dot")])
    hv = np.empty(sc.network.nodes)
    rbf_basis(x_in, sc.network.centres(), sc.network.variance, hv)
    wh = y[Y_W:].reshape(-1, 2).T @ hv
    md = np.array(sc.observer.M_D)
    dhat = np.array([o["Dhat1"], o["Dhat2"]])
    dhat_dot = dy[Y_VARRHO:Y_VARRHO + 2] + md * dy[2:4]  # derivative of (25)
    e2 = np.array([o["e21"], o["e22"]])
    np.testing.assert_allclose(dhat_dot, md * (d_obs - dhat) - wh + e2, rtol=1e-10, atol=1e-9)


def test_weight_update_matches_law_46():
    sc = Scenario()
    y = _point(sc, 5.0, 3)
    ev, dy, out = evaluate(sc, 5.0, y)
    assert ev == 0
    o = dict(zip(output_at(sc, 5.0, y), out))
    from heli2dof.controllers.approximators import rbf_basis
    x_in = np.array([o[k] for k in ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d",
                                      "theta_d_dot", "psi_d_dot")])
    hv = np.empty(sc.network.nodes)
    rbf_basis(x_in, sc.network.centres(), sc.network.variance, hv)
    W = y[Y_W:].reshape(-1, 2)
    e2 = np.array([o["e21"], o["e22"]])
    expected = sc.network.gain * (np.outer(hv, e2) @ np.diag(1 / np.array(sc.observer.M_D)) - sc.network.sigma * W)
    np.testing.assert_allclose(dy[Y_W:].reshape(-1, 2), expected, rtol=1e-12)
    # basis (12) with the adopted centres and iota^2 = 16
    c = sc.network.centres()
    np.testing.assert_allclose(hv, np.exp(-((x_in - c) ** 2).sum(axis=1) / 16.0))
    assert c.shape == (32, 8) and c[0, 0] == -1 and c[-1, -1] == 1
