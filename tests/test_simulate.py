"""Closed-loop simulator: convergence, adaptive-solver agreement, events, recording."""

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from heli2dof import Constraint, Controller, Initial, InfeasibleInitialCondition, Plant, Reference, Scenario, simulate
from heli2dof.sim.simulate import closed_loop_rhs, initial_state

INF = float("inf")

# Case 3 of Section IV (constraint only at t = 0) without saturation: a smooth closed loop.
SMOOTH = Scenario(
    duration=2.0, record_every=1,
    initial=Initial(x1=(0.35, 0.07)),
    plant=Plant(u_min=(-INF, -INF), u_max=(INF, INF)),
    reference=Reference(T_x=0.0, T_y=0.0),
    constraint=Constraint(T_x=0.0, T_y=0.0, mu_1=0.03, mu_2=0.03),
    controller=Controller(k1=(40.0, 40.0), k2=(50.0, 50.0)),
)


def _final_state(sc):
    r = simulate(sc)
    assert r.status == "completed"
    return np.array([r[n][-1] for n in ("theta", "psi", "theta_dot", "psi_dot", "Dhat1", "Dhat2", "W_norm")])


def test_rk4_converges_in_dt():
    coarse = _final_state(replace(SMOOTH, dt=1e-3, record_every=1))
    half = _final_state(replace(SMOOTH, dt=5e-4, record_every=2))
    quarter = _final_state(replace(SMOOTH, dt=2.5e-4, record_every=4))
    err_coarse = np.abs(coarse - quarter).max()
    err_half = np.abs(half - quarter).max()
    assert err_coarse < 1e-7  # dt = 1e-3 and dt/4 agree
    # fourth order: halving dt divides the error by about 16 (15 = 16 - 1 against dt/4)
    assert err_coarse / err_half > 8


def test_agrees_with_adaptive_solver():
    sc = SMOOTH
    y0 = initial_state(sc)
    sol = solve_ivp(closed_loop_rhs(sc), (0.0, sc.duration), y0, method="DOP853", rtol=1e-11, atol=1e-12)
    assert sol.success
    r = simulate(sc)
    ref = sol.y[:, -1]
    got = np.array([r["theta"][-1], r["psi"][-1], r["theta_dot"][-1], r["psi_dot"][-1]])
    np.testing.assert_allclose(got, ref[:4], atol=1e-8)


def test_observer_modes_identical_without_saturation():
    a = simulate(SMOOTH)
    b = simulate(replace(SMOOTH, controller=replace(SMOOTH.controller, do_input="applied")))
    np.testing.assert_array_equal(a.signals, b.signals)


def test_saturation_bounds_respected_in_record():
    sc = replace(SMOOTH, plant=Plant(u_min=(-5.0, -3.0), u_max=(4.0, 6.0)), duration=1.0)
    r = simulate(sc)
    assert r["su1"].min() >= -5.0 and r["su1"].max() <= 4.0
    assert r["su2"].min() >= -3.0 and r["su2"].max() <= 6.0
    assert np.abs(r["u1"]).max() > 5.0  # it did saturate
    np.testing.assert_array_equal(r["su1"], np.clip(r["u1"], -5.0, 4.0))


def test_constraint_violation_stops_with_time_axis_amount():
    # Constrained from t = 0 with a tiny band and a strong disturbance: must leave the band.
    sc = Scenario(
        duration=5.0, initial=Initial(x1=(0.3, -0.5)),
        reference=Reference(T_x=0.0, T_y=30.0),
        constraint=Constraint(T_x=0.0, T_y=30.0, Qf_a=(0.01, 0.01), Qf_b=(0.0, 0.0), Qg_a=(0.01, 0.01),
                              Qg_b=(0.0, 0.0)),
        controller=Controller(k1=(1.0, 1.0), k2=(1.0, 1.0)),
        plant=Plant(u_min=(-1.0, -1.0), u_max=(1.0, 1.0)),
    )
    r = simulate(sc)
    assert r.status == "barrier_singular"
    assert r.violation_axis in ("pitch", "yaw")
    assert r.violation_amount > 0
    assert 0 < r.event_time < 5.0
    assert r.end_time < r.event_time  # only samples before the event are kept
    assert np.all(np.isfinite(r.signals))
    # the kept samples are inside the band
    axis = 1 if r.violation_axis == "pitch" else 2
    assert np.all(r[f"margin{axis}"] > 0)


def test_divergence_stops_with_finite_record():
    # A DSC filter far faster than the step: explicit RK4 is unstable and the state blows
    # up; omega is 0 from the first stage on (mu = 1e-4), so nothing can leave the domain.
    sc = replace(SMOOTH, dt=0.01, record_every=1, duration=5.0,
                 controller=replace(SMOOTH.controller, tau=1e-4),
                 constraint=Constraint(T_x=0.0, T_y=0.0, mu_1=1e-4, mu_2=1e-4),
                 # without the rig's range, which would stop the run when an angle first passes it
                 plant=replace(SMOOTH.plant, pitch_range=(-INF, INF), yaw_range=(-INF, INF)))
    r = simulate(sc)
    assert r.status == "diverged"
    assert r.event_time is not None and r.event_time <= 5.0
    assert np.all(np.isfinite(r.signals))


def test_infeasible_initial_condition_refused():
    sc = Scenario(initial=Initial(x1=(0.3 + 0.1, -0.5)), reference=Reference(T_x=0.0, T_y=30.0),
                  constraint=Constraint(T_x=0.0, T_y=30.0))
    with pytest.raises(InfeasibleInitialCondition, match=r"pitch.*0\.1.*\(-0\.09, 0\.08\)"):
        simulate(sc)


def test_record_every_keeps_memory_proportional():
    a = simulate(replace(SMOOTH, record_every=1))
    b = simulate(replace(SMOOTH, record_every=50))
    assert a.signals.shape[0] == SMOOTH.n_steps + 1
    assert b.signals.shape[0] == SMOOTH.n_steps // 50 + 1
    np.testing.assert_array_equal(a.signals[::50], b.signals)
    np.testing.assert_allclose(b.t, np.arange(b.t.size) * 0.05)


def test_progress_callback_reaches_duration():
    seen = []
    simulate(replace(SMOOTH, duration=1.0), progress=lambda t, T: seen.append((t, T)), chunk_seconds=0.25)
    assert len(seen) == 4 and seen[-1][0] == pytest.approx(1.0)
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))


def test_pure_python_mode_matches_compiled():
    """NUMBA_DISABLE_JIT=1 runs the same code as plain Python (the debugging path)."""
    code = (
        "import json; from dataclasses import replace; import tests.test_simulate as m;"
        "from heli2dof import simulate;"
        "r = simulate(replace(m.SMOOTH, duration=0.02));"
        "print(json.dumps(r.signals[-1].tolist()))"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True, check=True)
    pure = np.array(json.loads(out.stdout))
    jit = simulate(replace(SMOOTH, duration=0.02)).signals[-1]
    np.testing.assert_allclose(pure, jit, rtol=1e-12, atol=1e-12)


def test_to_dict_and_to_frame():
    r = simulate(replace(SMOOTH, duration=0.1))
    d = r.to_dict()
    assert list(d) == list(r.columns) and all(v.shape == r.t.shape for v in d.values())
    np.testing.assert_array_equal(d["EF1"], r["Qf1"] + r.scenario.constraint.state_margin)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="to_frame\\(\\) needs pandas; use to_dict\\(\\)"):
            r.to_frame()
    else:
        f = r.to_frame()
        assert list(f.columns) == list(r.columns) and len(f) == r.t.size
    with pytest.raises(KeyError, match="no signal 'nope'"):
        r["nope"]
