"""The 2-DOF helicopter as a gymnasium environment, with the constraint exposed the way
safe-control-gym and safety-gymnasium expose theirs.

One environment step is one control period of the sampled loop
(:class:`heli2dof.sim.stepper.Stepper`): the action is held (zero-order hold) while the
plant (with the scenario's uncertainty, disturbance, actuator and saturation) is integrated
at ``dt``, and the observation is the sensor's output at the next sampling instant.

* **Action**: ``[-1, 1]^2``, scaled affinely to ``[u_min, u_max]`` per axis (so the command
  is always inside the saturation box; infinite limits are refused).
* **Observation** (float32, 10 entries): measured angles ``y`` and velocities ``y_dot``,
  reference ``x_d`` and ``x_d'``, and the measured tracking error ``y - x_d``, each
  ``[pitch, yaw]``. Values are clipped to the finite bounds of the observation space
  (:data:`OBS_LIMITS`); the constraint is in ``info``.
* **Reward**: ``-(e1^2 + e2^2) h`` with ``e`` the measured tracking error and ``h`` the control
  period: the negative tracking cost (ISE) of the period.
* **info**: ``constraint_values`` (4 values, ``<= 0`` where the constraint
  ``-Q_g < omega e < Q_f`` holds: ``omega e - Q_f`` and ``-Q_g - omega e`` per axis, from the
  true state), ``constraint_violation`` (0/1), ``cost`` (= the violation, safety-gymnasium's
  convention), ``u_applied`` (the saturated command), ``t``, and ``observation``: the
  full-precision :class:`~heli2dof.controllers.user.Observation` a Python controller receives.
* **Episode**: terminates on leaving the constraint when ``terminate_on_violation=True``
  (default), or when the run stops (the plant diverges, an angle leaves the rig's range);
  truncates at the scenario's duration. An episode the environment ended at a constraint
  violation before the duration is a stopped run, not a completed one: :meth:`Heli2DOFEnv.result`
  says ``safety_stop`` (the status of a run a safety monitor ended, as ``heli2dof rig``'s
  supervisor does), the violated bound in ``event_axis``, by how much in ``event_amount`` and
  why in ``message``.
  ``reset(seed=...)`` sets the scenario's ``seed`` (sensor noise), so it is deterministic.
* **Errors** (gymnasium's conventions): an action that is not two finite numbers (NaN, inf, wrong
  shape) is a ``ValueError`` naming it, and ``step`` before ``reset`` or after the episode ended
  a ``RuntimeError``; nothing non-finite ever reaches the plant.
"""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..controllers.base import EV_OK
from ..controllers.rl import OBS_LIMITS, observation_vector, scale_action
from ..controllers.user import Observation
from ..layout import (
    AXES, C_PSI, C_PSI_DOT, C_THETA, C_THETA_DOT, C_XD1, C_XD2, C_XD_DOT1, C_XD_DOT2, CV_LOWER1, CV_LOWER2, CV_UPPER1,
    CV_UPPER2, N_CV, N_OBS, O_E11, O_E12, O_OMEGA, O_QF1, O_QF2, O_QG1, O_QG2,
)
from ..model.plant import saturation
from ..scenario import load, override
from ..scenario.config import Scenario
from ..sim.compose import as_sampled
from ..sim.observation import observe
from ..sim.stepper import Stepper

#: The status of an episode the environment ended at a constraint violation before its duration
#: (:data:`heli2dof.sim.outcome.STATUSES`: a safety monitor stopped the run; not ``completed``).
VIOLATION_STOP = "safety_stop"
#: Which axis each entry of ``constraint_values`` bounds, and the bound's name (for the message).
_CV_AXIS = {CV_UPPER1: (0, "Q_f"), CV_LOWER1: (0, "-Q_g"), CV_UPPER2: (1, "Q_f"), CV_LOWER2: (1, "-Q_g")}

assert OBS_LIMITS.shape == (N_OBS,)  # OBS_LIMITS lives with the policy that reads the same vector (controllers/rl.py)


def _errors(ctx: np.ndarray) -> tuple[float, float]:
    """The measured tracking error ``y - x_d`` per axis."""
    return ctx[C_THETA] - ctx[C_XD1], ctx[C_PSI] - ctx[C_XD2]


class Heli2DOFEnv(gym.Env):
    """The environment ``heli2dof/Heli2DOF-v0``.

    Parameters
    ----------
    scenario : str or Scenario
        A shipped name, a TOML path or a :class:`Scenario`; run in the sampled loop at its
        ``loop.rate``.
    terminate_on_violation : bool
        End the episode when the true error leaves ``(-Q_g, Q_f) / omega``.
    overrides : dict, optional
        Dotted-key overrides applied to the scenario.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Scenario = "case1_fair", terminate_on_violation: bool = True,
                 overrides: dict | None = None, render_mode=None):
        sc = scenario if isinstance(scenario, Scenario) else load(scenario)
        if overrides:
            sc = override(sc, overrides)
        sc = as_sampled(sc)
        lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError("the environment scales actions to [u_min, u_max]: the saturation limits must be finite")
        self.scenario = sc
        self.terminate_on_violation = bool(terminate_on_violation)
        self.render_mode = render_mode
        self._lo, self._hi = lo, hi
        self.h = sc.substeps * sc.dt
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(-OBS_LIMITS, OBS_LIMITS, dtype=np.float32)
        self._stepper: Stepper | None = None
        self._ended = False
        self._violation_stop = None

    # ------------------------------------------------------------------ helpers
    def _scale(self, action) -> tuple[float, float]:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action {action!r}: expected 2 finite numbers in [-1, 1] "
                             f"(pitch, yaw), the action space {self.action_space}") from None
        if a.shape != (2,):
            raise ValueError(f"action of shape {a.shape}: expected shape (2,) (pitch, yaw), "
                             f"the action space {self.action_space}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action {a.tolist()}: not finite; expected 2 finite numbers in [-1, 1]")
        u = scale_action(a, self._lo, self._hi)  # clipped: a finite value outside the box saturates
        return float(u[0]), float(u[1])

    def _obs(self) -> np.ndarray:
        c = self._stepper.ctx
        return observation_vector(c[[C_THETA, C_PSI]], c[[C_THETA_DOT, C_PSI_DOT]], c[[C_XD1, C_XD2]],
                                  c[[C_XD_DOT1, C_XD_DOT2]])

    def _constraint(self) -> np.ndarray:
        """``[omega e - Q_f, -Q_g - omega e]`` per axis from the true state at the current instant."""
        st = self._stepper
        L = st.loop
        row = np.zeros(len(L.names))
        ctx = np.zeros(st.ctx.shape[0])
        observe(st.t, st.xp, L.ref, L.con, L.env, row, ctx)
        w = row[O_OMEGA]
        out = np.zeros(N_CV)
        out[CV_UPPER1] = w * row[O_E11] - row[O_QF1]
        out[CV_LOWER1] = -row[O_QG1] - w * row[O_E11]
        out[CV_UPPER2] = w * row[O_E12] - row[O_QF2]
        out[CV_LOWER2] = -row[O_QG2] - w * row[O_E12]
        return np.nan_to_num(out, nan=1e9, posinf=1e9, neginf=-1e9)

    def _info(self, u=(0.0, 0.0)) -> dict:
        g = self._constraint()
        viol = float(np.any(g >= 0.0))
        lo, hi = self.scenario.plant.u_min, self.scenario.plant.u_max
        return {"constraint_values": g, "constraint_violation": viol, "cost": viol,
                "u_applied": np.array([saturation(u[0], lo[0], hi[0]), saturation(u[1], lo[1], hi[1])]),
                "t": self._stepper.t, "observation": Observation(self._stepper.ctx)}

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a new episode at t = 0: a fresh sampled loop of the scenario, with its ``seed`` (sensor
        noise) set to ``seed`` when given, which also seeds gymnasium's ``np_random`` (``options`` is not
        used). Returns ``(observation, info)``."""
        super().reset(seed=seed)
        sc = self.scenario if seed is None else override(self.scenario, {"seed": int(seed)})
        self._stepper = Stepper(sc)
        self._started = False
        self._ended = False
        self._violation_stop = None  # (constraint_values, t) where the environment ended the episode
        return self._obs(), self._info()

    def step(self, action):
        """One control period with ``action`` scaled to ``[u_min, u_max]`` and held.

        Returns ``(observation, reward, terminated, truncated, info)`` as in the module docstring:
        ``terminated`` when the run stops or, with ``terminate_on_violation``, the true error leaves the
        constraint; ``truncated`` at the scenario's duration; a non-finite reward is ``-1e9``. Raises
        ``ValueError`` for an action that is not two finite numbers, ``RuntimeError`` before
        :meth:`reset` or after the episode ended."""
        if self._stepper is None:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("step() after the episode ended (terminated or truncated): call reset() first")
        st = self._stepper
        u1, u2 = self._scale(action)
        if not self._started:
            st.start_actuator(u1, u2)
            self._started = True
        ev = st.advance(u1, u2)
        e1, e2 = _errors(st.ctx)
        reward = -float(e1 * e1 + e2 * e2) * self.h
        if not math.isfinite(reward):
            reward = -1e9
        info = self._info((u1, u2))
        at_violation = ev == EV_OK and self.terminate_on_violation and info["constraint_violation"] > 0
        terminated = ev != EV_OK or at_violation
        truncated = (not terminated) and st.k >= st.n_periods
        if at_violation and st.k < st.n_periods:  # ended by the environment, not by the run: say so in result()
            self._violation_stop = (info["constraint_values"].copy(), float(st.t))
        self._ended = bool(terminated or truncated)
        return self._obs(), reward, bool(terminated), bool(truncated), info

    def result(self):
        """The :class:`~heli2dof.sim.simulate.SimulationResult` of the episode so far (all signals).

        Its ``status`` is the run's own (``completed``, ``out_of_range``, ...), except for an
        episode this environment ended at a constraint violation before the scenario's
        duration (``terminate_on_violation=True``): that run was stopped, so its status is
        :data:`VIOLATION_STOP` with the violated bound's axis, the amount by which ``omega e``
        passed it (rad) and a message saying so.
        """
        if self._stepper is None:
            raise RuntimeError("call reset() before result()")
        if self._violation_stop is None:
            return self._stepper.result()
        g, t = self._violation_stop
        worst = int(np.argmax(g))
        axis, bound = _CV_AXIS[worst]
        amount = float(g[worst])
        msg = (f"the environment ended the episode at the first constraint violation (terminate_on_violation=True): "
               f"omega e on {AXES[axis]} at or past {bound} by {amount:.3g} rad at t = {t:.4g} s")
        res = self._stepper.result(status=VIOLATION_STOP, message=msg)
        return replace(res, event_axis=AXES[axis], event_amount=amount)
