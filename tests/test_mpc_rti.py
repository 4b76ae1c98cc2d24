"""The real-time MPC (mpc.method = "rti"): its linearisation against finite differences, its
condensed QP against the uncondensed QP of the same linearised problem, a short closed-loop
run, and QP failures counted as fallbacks."""

import numpy as np
import pytest

from heli2dof import ScenarioError, load_scenario, override, simulate
from heli2dof.analysis.metrics import compute
from heli2dof.controllers.mpc import MPCController, nominal_rk4
from heli2dof.controllers.registry import mpc_controller
from heli2dof.controllers.mpc_rti import CondensedQP, RTIController, condense, stage_function
from heli2dof.controllers.user import Observation
from heli2dof.sim.simulate import as_sampled

N = 8  # a short horizon keeps the finite differences and the reference QP small


def _rti(name="case1_fair", **keys):
    return as_sampled(override(load_scenario(name), {"controller.law": "mpc", "mpc.method": "rti", **keys}))


def _obs(sc, theta, psi):
    from heli2dof.sim.stepper import Stepper

    st = Stepper(override(sc, {"initial.x1": [theta, psi], "initial.x2": [0.0, 0.0]}))
    return Observation(st.ctx)


def _point(seed=0):
    rng = np.random.default_rng(seed)
    x0 = np.array([0.2, -0.8, 0.5, -0.3]) + 0.1 * rng.standard_normal(4)
    U = rng.uniform(-10, 10, 2 * N)
    d = np.array([0.3, -0.2])
    return x0, U, d


def test_stage_jacobians_and_condensed_sensitivity_match_finite_differences():
    p = load_scenario("case1").plant.nominal.vector()
    F = stage_function(p, 0.8, 0.04, N)
    step = nominal_rk4(p, 0.8, 0.04)
    x0, U, d = _point()
    X, A, B = (np.asarray(v) for v in F(x0, U, d))
    X = X.ravel()
    h = 1e-6
    # the stage Jacobians at the rollout's own nodes
    xj = x0
    for j in range(N):
        uj = U[2 * j:2 * j + 2]
        fd_a = np.column_stack([(np.asarray(step(xj + h * e, uj, d)) - np.asarray(step(xj - h * e, uj, d))).ravel()
                                / (2 * h) for e in np.eye(4)])
        fd_b = np.column_stack([(np.asarray(step(xj, uj + h * e, d)) - np.asarray(step(xj, uj - h * e, d))).ravel()
                                / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(A[:, 4 * j:4 * j + 4], fd_a, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(B[:, 2 * j:2 * j + 2], fd_b, rtol=1e-6, atol=1e-8)
        xj = np.asarray(step(xj, uj, d)).ravel()
        np.testing.assert_allclose(X[4 * j:4 * j + 4], xj, rtol=1e-12, atol=1e-12)
    # the condensed sensitivity dX/dU of the whole rollout
    G = condense(A, B)
    fd_g = np.column_stack([(np.asarray(F(x0, U + h * e, d)[0]) - np.asarray(F(x0, U - h * e, d)[0])).ravel()
                            / (2 * h) for e in np.eye(2 * N)])
    np.testing.assert_allclose(G, fd_g, rtol=1e-6, atol=1e-8)
    assert np.all(G[0:4, 2:] == 0)  # causality: node 1 depends on u_0 only


def _uncondensed_solution(cfg, x0, U, d, A, B, X, ref, om, qf, qg, umax, lo, hi):
    """The same linearised problem with the states kept (multiple-shooting QP), solved by IPOPT."""
    import casadi as ca

    dX = ca.SX.sym("dX", 4, N)
    dU = ca.SX.sym("dU", 2, N)
    s = ca.SX.sym("s", 2)
    cost, g, lbg, ubg = 0, [], [], []
    prev = ca.DM.zeros(4)
    for j in range(N):
        g.append(dX[:, j] - (A[:, 4 * j:4 * j + 4] @ prev + B[:, 2 * j:2 * j + 2] @ dU[:, j]))
        lbg += [0.0] * 4
        ubg += [0.0] * 4
        x = X[4 * j:4 * j + 4] + dX[:, j]
        u = U[2 * j:2 * j + 2] + dU[:, j]
        e = x[0:2] - ref[j, 0:2]
        cost += cfg.w_error * ca.sumsqr(e) + cfg.w_rate * ca.sumsqr(x[2:4] - ref[j, 2:4])
        cost += cfg.w_input * ca.sumsqr(u / umax)
        for i in range(2):
            g += [om[j] * e[i] - s[i], -om[j] * e[i] - s[i], u[i]]
            lbg += [-ca.inf, -ca.inf, lo[i]]
            ubg += [qf[j, i], qg[j, i], hi[i]]
        prev = dX[:, j]
    cost += cfg.w_slack_max * (s[0] + s[1])
    w = ca.vertcat(ca.vec(dX), ca.vec(dU), s)
    solver = ca.nlpsol("ref", "ipopt", {"x": w, "f": cost, "g": ca.vertcat(*g)},
                       {"print_time": 0, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12})
    lbx = np.full(w.shape[0], -np.inf)
    lbx[-2:] = 0.0
    sol = solver(x0=np.zeros(w.shape[0]), lbx=lbx, lbg=lbg, ubg=ubg)
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    wv = np.asarray(sol["x"]).ravel()
    return wv[4 * N:6 * N], wv[6 * N:]


@pytest.mark.parametrize("offset,bound", [(-1.0, 1e3), (0.05, 0.02)])
def test_condensed_qp_solution_equals_the_uncondensed_qp_of_the_same_linearisation(offset, bound):
    """DAQP on the condensed QP against IPOPT on the multiple-shooting QP (states kept, the
    dynamics as equality constraints) of the same linearisation: the same minimiser to 1e-5 V
    and 1e-7 rad of slack. The first point starts 1 rad below the reference under a loose
    constraint (the first input saturates), the second 0.05 rad outside a 0.02 rad constraint
    (the slack is in use)."""
    sc = _rti("case1", **{"mpc.horizon": N * 0.04, "mpc.step": 0.04})
    cfg, p = sc.mpc, sc.plant.nominal.vector()
    F = stage_function(p, 1.0 - cfg.gain_margin, cfg.step, N)
    xd = np.array([0.3, -1.0])
    x0 = np.array([xd[0] + offset, xd[1] + offset, 0.0, 0.0])
    d = np.array([0.3, -0.2])
    U = np.tile([2.0, -1.0], N)
    ref = np.tile([xd[0], xd[1], 0.0, 0.0], (N, 1))
    om, qf, qg = np.ones(N), np.full((N, 2), bound), np.full((N, 2), bound)
    umax, lo, hi = np.array([24.0, 24.0]), np.array([-24.0, -24.0]), np.array([24.0, 24.0])
    X, A, B = (np.asarray(v) for v in F(x0, U, d))
    qp = CondensedQP.build(cfg, X.ravel(), condense(A, B), U, ref, om, qf, qg, umax, lo, hi)
    z, ok = qp.solve()
    assert ok
    du_ref, s_ref = _uncondensed_solution(cfg, x0, U, d, A, B, X.ravel(), ref, om, qf, qg, umax, lo, hi)
    np.testing.assert_allclose(z[:2 * N], du_ref, atol=1e-5)
    np.testing.assert_allclose(z[2 * N:], s_ref, atol=1e-7)
    if offset > 0:  # started outside the constraint: the slack is in use, not trivially zero
        assert z[2 * N:].min() > 1e-3
    else:  # far from the reference: the first inputs are at the saturation bounds
        assert np.abs(U[0:2] + z[0:2]) == pytest.approx([24.0, 24.0], abs=1e-6)


def test_rti_short_case1_fair_run_has_finite_commands_within_saturation():
    r = simulate(override(load_scenario("case1_fair"), {"controller.law": "mpc", "mpc.method": "rti",
                                                         "duration": 1.0}))
    m = compute(r)
    assert r.status == "completed" and m["worst_tube_violation"] == [0.0, 0.0]
    u = np.column_stack([r["u1"], r["u2"]])
    lo, hi = np.array(r.scenario.plant.u_min), np.array(r.scenario.plant.u_max)
    assert np.all(np.isfinite(u)) and np.all(u >= lo - 1e-9) and np.all(u <= hi + 1e-9)
    assert len(r.controller_times) == r.scenario.mpc.rate * 1.0 and m["controller_fallbacks"] == 0
    assert all(0 < s <= t for s, t in zip(r.controller_solver_times, r.controller_times))
    assert m["controller_time_p50"] <= m["controller_time_p99"] <= m["controller_time_max"]
    assert m["controller_solver_time_max"] <= m["controller_time_max"]


def test_qp_failures_fall_back_to_the_shifted_plan_and_are_counted(monkeypatch):
    sc = _rti(**{"duration": 1.0})
    c = RTIController(sc)
    obs = _obs(sc, 0.3 - 0.2, -1.0)
    c.reset(obs)
    c.step(obs)  # a good first solve: a plan to fall back on
    plan = c.U.copy()
    assert c.fallbacks == 0 and c.calls == 1
    monkeypatch.setattr(CondensedQP, "solve", lambda self: (np.full(self.f.size, np.nan), False))
    for _ in range(c.every):
        u = c.step(obs)
    assert c.fallbacks == 1 and c.calls == 2
    shifted = np.concatenate([plan[2 * c.shift:], np.tile(plan[-2:], c.shift)])
    np.testing.assert_array_equal(c.U, shifted)
    assert u == (shifted[0], shifted[1]) and np.all(np.isfinite(u))


@pytest.mark.parametrize("s_pitch,s_yaw", [(0.3, 0.1), (0.1, 0.3), (0.0, 0.0)])
def test_the_reported_slack_is_the_larger_of_the_two_axes_slacks(monkeypatch, s_pitch, s_yaw):
    sc = _rti(**{"duration": 1.0})
    c = RTIController(sc)
    obs = _obs(sc, 0.3 - 0.2, -1.0)
    c.reset(obs)

    def solved(self):  # no input step (the iteration stops at once) and the slacks s = (s_1, s_2) last
        z = np.zeros(self.f.size)
        z[-2:] = (s_pitch, s_yaw)
        return z, True
    monkeypatch.setattr(CondensedQP, "solve", solved)
    c.step(obs)
    assert c.signals()["mpc_slack"] == max(s_pitch, s_yaw)


def test_method_selects_the_solver_and_is_validated():
    assert isinstance(mpc_controller(_rti(**{"duration": 0.1})), RTIController)
    ipopt = as_sampled(override(load_scenario("case1_fair"), {"controller.law": "mpc", "duration": 0.1}))
    assert ipopt.mpc.method == "ipopt" and type(mpc_controller(ipopt)) is MPCController
    with pytest.raises(ScenarioError, match=r": mpc.method: must be one of 'ipopt', 'rti', got 'sqp'"):
        load_scenario("case1_fair", ['controller.law="mpc"', 'mpc.method="sqp"'])
