"""Statuses that say how a run ended, and the constraint fields that say what the output
constraint did, for every controller alike (issue of the second review: a singular barrier is
not a violated constraint, and a barrier-free run that violates it is not plain ok)."""

import json
import math
import shlex

import numpy as np
import pytest

from heli2dof import load_scenario, override, simulate
from heli2dof.analysis import metrics
from heli2dof.cli import main
from heli2dof.sim.simulate import LEGACY_STATUSES, STATUSES, STOPPED, status_name


def test_status_names_and_the_legacy_ones():
    assert STATUSES == ("completed", "barrier_singular", "out_of_range", "diverged", "controller_error", "safety_stop")
    assert set(STOPPED) == set(STATUSES) - {"completed"}
    assert status_name("ok") == "completed" and status_name("constraint_violated") == "barrier_singular"
    assert all(status_name(s) == s for s in STATUSES)
    assert set(LEGACY_STATUSES.values()) <= set(STATUSES)


def test_pitch_past_the_rig_range_stops_the_run_whatever_the_controller():
    # case 3 as printed lifts the body past vertical at 2.34 s (it would run on to 76 rad)
    sc = override(load_scenario("case3"), {"duration": 3.0})
    r = simulate(sc)
    assert r.status == "out_of_range" and r.event_axis == "pitch"
    assert 2.0 < r.event_time < 3.0 and r.event_amount > math.pi / 2
    assert r.end_time < r.event_time and np.all(np.abs(r["theta"]) <= math.pi / 2)
    m = metrics.compute(r)
    assert (m["status"], m["event_axis"]) == ("out_of_range", "pitch") and m["settling_time"] == [None, None]
    # the same run without the range check runs on: the check, not the plant, stopped it
    free = simulate(override(sc, {"plant.pitch_range": [-math.inf, math.inf]}))
    assert free.status == "completed" and np.abs(free["theta"]).max() > math.pi / 2
    np.testing.assert_array_equal(free.signals[:r.t.size], r.signals)  # identical up to the stop


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_yaw_range_stops_the_sampled_and_the_continuous_loop(mode):
    sc = override(load_scenario("case1_fair"), {"duration": 1.0, "plant.yaw_range": [-0.1, 0.1],
                                                "loop.mode": mode})
    r = simulate(sc)  # the yaw reference leaves 0.1 rad within the first second
    assert r.status == "out_of_range" and r.event_axis == "yaw" and abs(r.event_amount) > 0.1
    assert np.all(np.abs(r["psi"]) <= 0.1)


def test_python_controller_runs_stop_at_the_range_too():
    from heli2dof.controllers.user import load_controller
    from pathlib import Path

    factory, _ = load_controller(str(Path(__file__).resolve().parents[1] / "examples" / "pd_controller.py")
                                 + ":PDController")
    sc = override(load_scenario("case1_fair"), {"duration": 1.0, "plant.yaw_range": [-0.1, 0.1]})
    r = simulate(sc, controller=factory)
    assert r.status == "out_of_range" and r.event_axis == "yaw" and abs(r.event_amount) > 0.1


def test_range_key_is_validated():
    from heli2dof.errors import ScenarioError

    with pytest.raises(ScenarioError, match="pitch_range"):
        load_scenario("case1", ["plant.pitch_range=[0.5, 1.0]"])  # must contain 0


def test_case1_singular_barrier_before_T_x_is_not_a_violated_constraint(tmp_path, capsys):
    out = tmp_path / "c1"
    assert main(["run", "case1", "--set", "duration=12", "--set", "plant.pitch_range=[-inf, inf]",
                 "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "barrier_singular" and m["event_axis"] == "yaw"
    assert m["event_time"] == pytest.approx(4.511, abs=1e-3)
    assert m["constraint_met"] is None and m["worst_violation"] is None and m["first_violation_time"] is None
    line = capsys.readouterr().out
    assert "yaw barrier singular" in line and "constraint undecided (stopped before T_x = 10 s)" in line


def test_pid_on_case1_completes_but_does_not_meet_the_constraint(tmp_path, capsys):
    out = tmp_path / "pid"
    assert main(["run", "case1", "--set", 'controller.law="pid"', "--set", "duration=12", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "completed" and m["constraint_met"] is False
    assert m["worst_violation"][0] > 0.3 and m["first_violation_time"] == pytest.approx(10.0)
    assert m["violation_axis"] in ("pitch", "yaw")
    assert "constraint not met: worst violation" in m["summary"]
    assert "constraint not met" in capsys.readouterr().out


def test_fair_run_meets_the_constraint_and_says_so():
    r = simulate(override(load_scenario("case1_fair"), {"duration": 12.0}))
    m = metrics.compute(r)
    assert r.status == "completed" and m["constraint_met"] is True and m["worst_violation"] == [0.0, 0.0]
    from heli2dof.sim.results import headline

    assert "constraint met over [10, 30) s" in headline(r, m)


def test_old_sweep_stores_read_with_the_new_status_names(tmp_path, monkeypatch):
    """A store written before the rename (status ok / constraint_violated) is read with today's names."""
    import pyarrow as pa

    from heli2dof.reports import sweep_report

    (tmp_path / "manifest.json").write_text("{}")
    (tmp_path / "spec.json").write_text("{}")
    table = pa.table({"run": [0, 1, 2], "status": ["ok", "constraint_violated", "diverged"]})
    monkeypatch.setattr(sweep_report, "load_table", lambda out: table)
    _, _, cols = sweep_report.load(tmp_path)
    assert list(cols["status"]) == ["completed", "barrier_singular", "diverged"]


def test_adaptive_solver_stops_at_the_rig_range_like_the_rk4_loop():
    """The numerics check compares like with like: LSODA has the range as a terminal event too."""
    from heli2dof.analysis.study import adaptive_check

    sc = override(load_scenario("case1"), {"duration": 6.0})
    a, r = adaptive_check(sc, 6.0), simulate(sc)
    assert a["status"] == r.status == "out_of_range" and a["axis"] == r.event_axis == "pitch"
    assert abs(a["event_time"] - r.event_time) <= 2e-3
