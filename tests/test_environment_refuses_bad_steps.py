"""The gymnasium environment refuses what it cannot run, by gymnasium's conventions: a NaN,
infinite, non-numeric or wrongly shaped action is a ValueError naming it, a step before reset
or after the episode ended a RuntimeError; the plant never receives a non-finite value."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heli2dof.envs.helicopter import Heli2DOFEnv


@pytest.fixture(scope="module")
def env():
    return Heli2DOFEnv("case1_fair", overrides={"duration": 0.05})


BAD = [([math.nan, 0.0], "not finite"), ([0.0, math.inf], "not finite"), ([-math.inf, 0.0], "not finite"),
       ([0.0], "shape"), ([0.0, 0.0, 0.0], "shape"), ([[0.0, 0.0]], "shape"), (0.5, "shape"),
       ("ab", "expected 2 finite numbers"), (None, "shape"), ([0.0, "x"], "expected 2")]


@pytest.mark.parametrize("action,words", BAD, ids=[repr(a) for a, _ in BAD])
def test_a_bad_action_is_a_value_error_naming_it_and_leaves_the_plant_untouched(env, action, words):
    env.reset(seed=0)
    xp = env._stepper.xp.copy()
    with pytest.raises(ValueError, match=words):
        env.step(action)
    assert np.array_equal(env._stepper.xp, xp) and env._stepper.k == 0


@given(a=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=2, max_size=2))
@settings(max_examples=60, deadline=None)
def test_any_two_floats_either_step_finitely_or_are_refused(env, a):
    env.reset(seed=0)
    if all(math.isfinite(x) for x in a):
        obs, reward, *_ , info = env.step(a)
        assert np.all(np.isfinite(obs)) and math.isfinite(reward) and np.all(np.isfinite(env._stepper.xp))
    else:
        with pytest.raises(ValueError, match="not finite"):
            env.step(a)


def test_step_after_the_episode_ended_needs_reset():
    e = Heli2DOFEnv("case1_fair", overrides={"duration": 0.02})
    with pytest.raises(RuntimeError, match="reset"):
        e.step([0.0, 0.0])
    e.reset(seed=1)
    done = False
    while not done:
        _, _, term, trunc, _ = e.step([0.0, 0.0])
        done = term or trunc
    with pytest.raises(RuntimeError, match="episode ended"):
        e.step([0.0, 0.0])
    e.reset(seed=1)
    e.step([0.0, 0.0])  # fine again after reset
