"""The sampled loop driven one control period at a time from Python.

:class:`Stepper` is what runs a Python controller (:mod:`heli2dof.controllers.user`) and
the gymnasium environment (:mod:`heli2dof.envs`): each :meth:`Stepper.advance` is one
compiled call (:func:`heli2dof.sim.loop.python_period`) that holds the command over the
period, integrates the plant at ``dt``, records, and measures at the next sampling
instant. Plant, sensor, actuator, noise stream and recording are the compiled loop's, so a
built-in law driven from Python gives the compiled sampled run (tested).
"""

from __future__ import annotations

import math

import numpy as np

from ..components import sensor as _sensor
from ..controllers.base import EV_OK, N_CTX
from ..model.plant import saturation
from ..scenario.config import Scenario
from .loop import N_LOOP, python_period, workspace_size


class Stepper:
    """One run of the sampled loop with an outside controller.

    Parameters
    ----------
    scenario : Scenario
        In the sampled mode (``loop.mode = "sampled"``).
    n_sig : int
        Number of the controller's own recorded signals.
    chunk_periods : int
        Periods of noise drawn at a time (the stream does not depend on it).
    """

    def __init__(self, scenario: Scenario, n_sig: int = 0, chunk_periods: int = 1000):
        from .simulate import _initial_plant, compose

        assert scenario.loop.mode == "sampled", "the stepper runs the sampled loop"
        self.scenario = sc = scenario
        self.loop = compose(sc)
        self.sub = sc.substeps
        self.n_periods = sc.n_steps // self.sub
        self.n_sig = n_sig
        self.rec = np.zeros((sc.n_steps // sc.record_every + 1, N_LOOP + n_sig))
        self.acc = np.zeros(2)
        self.xp = _initial_plant(sc)
        self.ss = _sensor.initial_state(self.loop.sp, self.xp)
        self.rng = np.random.default_rng(sc.seed)
        self.chunk = chunk_periods
        self.noise = _sensor.noise_block(self.rng, min(self.chunk, self.n_periods) or 1)
        self.noise_start = 0
        self.hold = np.zeros(6 + n_sig)
        self.ctx = np.zeros(N_CTX)
        self.ws = np.zeros(workspace_size(self.rec.shape[1]))
        self.k = 0
        self.event, self.step_index = EV_OK, 0
        L = self.loop
        # the arguments of python_period, built once: only k and the noise row change per call
        self._args = [self.xp, 0, self.n_periods, self.sub, sc.dt, sc.record_every, self.rec, self.acc, L.plant_true,
                      L.env, L.ap, L.ref, L.con, L.sp, self.ss, self.noise[0], self.hold, self.ctx, self.ws]
        self._call()

    def _call(self) -> int:
        k = self.k
        if k < self.n_periods and k - self.noise_start >= self.noise.shape[0]:
            self.noise_start = k
            self.noise = _sensor.noise_block(self.rng, min(self.chunk, self.n_periods - k))
        args = self._args
        args[1] = k
        args[15] = self.noise[min(k - self.noise_start, self.noise.shape[0] - 1)]
        ev, step = python_period(*args)
        self.event, self.step_index = ev, step
        return self.event

    @property
    def done(self) -> bool:
        """The last period has run or the loop stopped."""
        return self.k >= self.n_periods or self.event != EV_OK

    @property
    def t(self) -> float:
        return self.k * self.sub * self.scenario.dt

    def start_actuator(self, u1: float, u2: float) -> None:
        """Start the actuator lag at the first applied command (as the compiled loop does)."""
        sc = self.scenario
        for i, (u, lo, hi, step, tc) in enumerate(zip((u1, u2), sc.plant.u_min, sc.plant.u_max, sc.actuator.dac_step,
                                                      sc.actuator.time_constant)):
            if tc > 0:
                a = saturation(u, lo, hi)
                self.xp[4 + i] = step * math.floor(a / step + 0.5) if step > 0 else a

    def advance(self, u1: float, u2: float, signals=None) -> int:
        """Hold ``(u1, u2)`` over the current period, then measure at the next instant; the event code."""
        h = self.hold
        h[0] = u1
        h[1] = u2
        if signals is not None:
            h[2:2 + self.n_sig] = signals
        h[2 + self.n_sig:6 + self.n_sig] = self.ctx[1:5]
        self.k += 1
        return self._call()

    def result(self, status: str | None = None, wall_time: float = 0.0, names=None, message: str | None = None):
        """The :class:`~heli2dof.sim.simulate.SimulationResult` of what has run."""
        from .simulate import finish

        return finish(self.scenario, self.rec, self.acc, self.event, self.step_index, 0.0, wall_time,
                      names if names is not None else self.loop.names[:N_LOOP], status=status, message=message,
                      stopped=not (self.k >= self.n_periods and self.event == EV_OK))
