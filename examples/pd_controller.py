"""An example of your own controller for heli2dof: PD with gravity and model feed-forward.

Run it on any scenario, in the sampled loop at the scenario's ``loop.rate``::

    heli2dof run case1_fair --controller examples/pd_controller.py:PDController
    heli2dof compare case1_fair --controllers proposed,pid,examples/pd_controller.py:PDController

It sees only what a rig's controller sees (``obs``: the sensor's measurement, the reference,
the constraint and the saturation limits) and returns the two commanded voltages.
"""

import math

import numpy as np


class PDController:
    """Per axis, a desired acceleration ``v = x_d'' - kp e - kd e'`` turned into voltages through
    the scenario's *nominal* model (the same model every built-in controller knows)."""

    def __init__(self, scenario, bandwidth: float = 8.0):
        p = scenario.plant.nominal
        self.kp = bandwidth ** 2          # critically damped double pole at -bandwidth
        self.kd = 2.0 * bandwidth
        self.ml2 = p.m_v * p.l_a ** 2
        self.p = p
        self.last = (0.0, 0.0)

    def reset(self, obs) -> None:
        self.last = (0.0, 0.0)

    def step(self, obs):
        p, ml2 = self.p, self.ml2
        th = obs.y[0]
        c, s = math.cos(th), math.sin(th)
        jp, jy = p.T_pp + ml2, p.T_yy + ml2 * c * c
        e, de = obs.y - obs.xd, obs.y_dot - obs.xd_dot
        v = obs.xd_ddot - self.kp * e - self.kd * de
        # cancel the nominal drift B (6), then invert the nominal input matrix N (7)
        b1 = (-p.m_v * p.g_v * p.l_a * c - p.D_pp * obs.y_dot[0] - ml2 * obs.y_dot[1] ** 2 * s * c) / jp
        b2 = (-p.D_yy * obs.y_dot[1] + 2 * ml2 * obs.y_dot[0] * obs.y_dot[1] * s * c) / jy
        n = np.array([[p.L_ff / jp, p.L_fd / jp], [p.L_df / jy, p.L_dd / jy]])
        u = np.linalg.solve(n, v - np.array([b1, b2]))
        self.last = (float(e[0]), float(e[1]))
        return float(u[0]), float(u[1])

    def signals(self):
        return {"pd_e1": self.last[0], "pd_e2": self.last[1]}
