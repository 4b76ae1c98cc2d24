"""The gymnasium environment's ``result().status`` says how the episode ended: an episode the
environment ended at a constraint violation (``terminate_on_violation=True``) is a stopped run,
``safety_stop``, never ``completed``; the run's own stops keep their statuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heli2dof.envs.helicopter import VIOLATION_STOP, Heli2DOFEnv
from heli2dof.sim.metrics import compute
from heli2dof.sim.outcome import STATUSES, STOPPED

#: Without the rig's range, full thrust leaves the constraint (at about 4.25 s on case1_fair)
#: before any angle could stop the run.
FREE = {"plant.pitch_range": [-math.inf, math.inf], "plant.yaw_range": [-math.inf, math.inf], "duration": 5.0}


def _episode(env, action):
    env.reset(seed=0)
    while True:
        _, _, term, trunc, info = env.step(np.asarray(action, dtype=float))
        if term or trunc:
            return term, trunc, info


def test_episode_ended_at_a_violation_is_a_safety_stop_not_completed():
    env = Heli2DOFEnv("case1_fair", overrides=FREE)
    term, trunc, info = _episode(env, [1.0, 1.0])
    assert term and not trunc and info["constraint_violation"] == 1.0 and info["t"] < 5.0
    r = env.result()
    assert r.status == VIOLATION_STOP == "safety_stop" and r.status in STATUSES and r.status in STOPPED
    assert r.event_time == pytest.approx(info["t"], abs=1e-9)
    g = info["constraint_values"]
    worst = int(np.argmax(g))
    assert r.event_axis == ("pitch" if worst < 2 else "yaw") and r.event_amount == pytest.approx(g[worst])
    assert r.event_amount >= 0.0 and "terminate_on_violation" in r.message
    m = compute(r)
    assert m["status"] == "safety_stop"  # the metrics and every report read it as a stopped run


def test_same_actions_without_termination_run_to_the_end_and_complete():
    env = Heli2DOFEnv("case1_fair", terminate_on_violation=False, overrides={**FREE, "duration": 4.5})
    term, trunc, info = _episode(env, [1.0, 1.0])
    assert trunc and not term and info["constraint_violation"] == 1.0  # outside, but not ended for it
    assert env.result().status == "completed"


def test_a_run_that_stops_by_itself_keeps_its_own_status():
    env = Heli2DOFEnv("case1_fair")  # the rig's range: full thrust passes the pitch stop first
    term, _, info = _episode(env, [1.0, -1.0])
    assert term and info["constraint_violation"] == 0.0
    assert env.result().status == "out_of_range"


def test_reset_clears_the_stop_of_the_previous_episode():
    env = Heli2DOFEnv("case1_fair", overrides=FREE)
    _episode(env, [1.0, 1.0])
    assert env.result().status == "safety_stop"
    env.reset(seed=0)
    env.step(np.zeros(2))
    assert env.result().status != "safety_stop"


def test_result_before_reset_is_a_runtime_error():
    with pytest.raises(RuntimeError, match="reset"):
        Heli2DOFEnv("case1_fair").result()
