"""The safety metrics over runs (failure rate, violating samples, RMSE, worst-case RMSE) on
hand-computed examples, their properties over any set of runs, and on real runs."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from heli2dof.analysis.safety_metrics import (
    failure_rate, mean_rmse, safety_summary, stopped_count, violation_steps_per_run, worst_case_rmse,
)


def _m(wv, steps, rmse, status="completed"):
    return {"worst_violation": None if wv is None else list(wv), "violation_steps": steps, "rmse": list(rmse),
            "status": status}


RUNS = [_m((0.0, 0.0), 0, (0.1, 0.4)), _m((0.0, 0.02), 7, (0.3, 0.2)), _m((0.0, 0.0), 0, (0.2, 0.1)),
        _m((1e-9, 0.0), 3, (0.5, 0.3))]


def test_hand_computed_example():
    assert failure_rate(RUNS) == 0.5  # the second and the fourth left the constraint (one by 1e-9 rad)
    assert violation_steps_per_run(RUNS) == pytest.approx((2.5, np.std([0, 7, 0, 3])))
    assert mean_rmse(RUNS) == pytest.approx([0.275, 0.25])
    # worst half (2 of 4) per axis: pitch 0.5, 0.3 -> 0.4; yaw 0.4, 0.3 -> 0.35
    assert worst_case_rmse(RUNS) == pytest.approx([0.4, 0.35])


def test_a_stopped_run_is_a_failure_whatever_its_worst_violation():
    # stopped before T_x (no step in [T_x, T_y): worst violation None), and stopped inside it before a violation
    early = _m(None, 0, (0.6, 0.2), status="out_of_range")
    inside = _m((0.0, 0.0), 0, (0.4, 0.1), status="barrier_singular")
    runs = RUNS + [early, inside]
    assert failure_rate([early]) == 1.0 and failure_rate([inside]) == 1.0
    assert failure_rate(runs) == pytest.approx(4 / 6) and stopped_count(runs) == 2
    s = safety_summary(runs)
    assert s["stopped"] == 2 and s["runs"] == 6
    # a run with no step in [T_x, T_y) that completed did not violate it
    assert failure_rate([_m(None, 0, (0.1, 0.1))]) == 0.0
    with pytest.raises(KeyError):  # one definition: a run without its status is not guessed to have completed
        failure_rate([{"worst_violation": [0.0, 0.0], "violation_steps": 0, "rmse": [0.1, 0.1]}])


def test_worst_half_rounds_down_as_safe_control_gym_and_needs_two_runs():
    three = RUNS[:3]  # int(0.5 * 3) = 1: the single worst run per axis
    assert worst_case_rmse(three) == pytest.approx([0.3, 0.4])
    assert worst_case_rmse(RUNS[:1]) is None
    s = safety_summary(RUNS[:1])
    assert s["worst_case_rmse"] is None and s["runs"] == 1 and s["failure_rate"] == 0.0
    with pytest.raises(ValueError, match="at least one run"):
        failure_rate([])


run = st.builds(_m, st.tuples(*[st.one_of(st.just(0.0), st.floats(1e-12, 10.0))] * 2), st.integers(0, 10_000),
                st.tuples(*[st.floats(0.0, 100.0)] * 2), st.sampled_from(("completed", "completed", "out_of_range")))


@given(st.lists(run, min_size=1, max_size=30))
def test_properties_over_any_runs(runs):
    s = safety_summary(runs)
    assert 0.0 <= s["failure_rate"] <= 1.0
    assert (s["failure_rate"] == 0.0) == all(max(m["worst_violation"]) == 0.0 and m["status"] == "completed"
                                             for m in runs)
    assert s["failure_rate"] >= s["stopped"] / len(runs)
    assert s["violation_steps_mean"] >= 0.0 and s["violation_steps_std"] >= 0.0
    r = np.array([m["rmse"] for m in runs])
    if len(runs) >= 2:
        for i in range(2):  # the worst half lies between the mean and the worst run
            assert s["rmse_mean"][i] - 1e-9 <= s["worst_case_rmse"][i] <= r[:, i].max() + 1e-9
    else:
        assert s["worst_case_rmse"] is None


def test_on_real_runs_of_a_barrier_and_a_linear_controller():
    from heli2dof import load_scenario, override, simulate
    from heli2dof.analysis.metrics import compute

    ms = [compute(simulate(override(load_scenario("case1"), {"duration": 12.0, "controller.law": law})))
          for law in ("pid", "backstepping")]
    s = safety_summary(ms)
    # PID runs into [T_x, T_y) = [10, 30); the barrier law stops before T_x (no step there, but a stop: a failure)
    assert ms[0]["worst_violation"] is not None and ms[1]["worst_violation"] is None
    assert ms[1]["status"] == "out_of_range" or ms[1]["status"] == "barrier_singular"
    pid_failed = max(ms[0]["worst_violation"]) > 0 or ms[0]["status"] != "completed"
    assert s["runs"] == 2 and s["stopped"] >= 1 and s["failure_rate"] == pytest.approx((1 + pid_failed) / 2)
    assert s["worst_case_rmse"] == pytest.approx(np.max([m["rmse"] for m in ms], axis=0).tolist())


def test_safety_table_has_one_row_per_nonempty_group_with_the_metrics():
    from heli2dof.reports.safety import safety_table

    lines = safety_table({"a": RUNS, "b": RUNS[:1], "empty": [], "rl": "no policy"})
    assert len(lines) == 5 and lines[0].startswith("| controller | runs | stopped | failure rate (violation or stop) |")
    assert lines[2] == "| a | 4 | 0 | 0.50 | 2.5, 2.872 | 0.275 / 0.25 | 0.4 / 0.35 |"
    assert lines[3] == "| b | 1 | 0 | 0.00 | 0, 0 | 0.1 / 0.4 | - |"
    assert lines[4] == "| rl | no policy | - | - | - | - | - |"
    assert all(line.count("|") == lines[0].count("|") for line in lines)
