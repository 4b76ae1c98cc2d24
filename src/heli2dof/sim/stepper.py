"""The sampled loop driven one control period at a time from Python.

:class:`Stepper` is what runs a Python controller (:mod:`heli2dof.controllers.user`) and
the gymnasium environment (:mod:`heli2dof.envs`): each :meth:`Stepper.advance` is one
compiled call (:func:`heli2dof.sim.loop.python_period`) that holds the command over the
period, integrates the plant at ``dt``, records, and measures at the next sampling
instant. Plant, sensor, actuator, noise stream and recording are the compiled loop's, so a
built-in law driven from Python gives the compiled sampled run (tested).
"""

from __future__ import annotations

import numpy as np

from ..components import sensor as _sensor
from ..controllers.base import EV_OK, EV_RANGE_PITCH, EV_RANGE_YAW
from ..layout import CTX_MEAS, H_OWN, H_U1, H_U2, N_CTX, N_HOLD_FIXED, N_LOOP, N_MEAS, XP_LAG, XP_THETA
from ..scenario.config import Scenario
from .compose import compose, initial_plant
from .loop import new_accumulator, python_period, workspace_size
from .outcome import STREAM_ROWS, result_from_record, stream_rows, valid_rows

#: The parameters of python_period, in order (tests/test_sim_parts.py checks them against it); the
#: positions of the three that change between calls (the rest are the run's arrays, passed as they are).
PERIOD_ARGS = ("xp", "k", "n_periods", "substeps", "dt", "record_every", "rec", "row0", "acc", "plant_true", "env",
               "ap", "ref", "con", "sp", "ss", "noise", "hold", "ctx", "ws")
_ARG_PERIOD, _ARG_ROW0, _ARG_NOISE = (PERIOD_ARGS.index(name) for name in ("k", "row0", "noise"))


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
    on_rows : callable, optional
        As in :func:`~heli2dof.sim.simulate.simulate`: the recorded rows are handed on in chunks
        of at most ``STREAM_ROWS`` rows instead of being kept.

    Attributes
    ----------
    k : int
        The control period the loop has reached (``t = k h``), as the period index ``k`` of
        :mod:`heli2dof.sim.loop`; the recording interval is ``scenario.record_every`` throughout.
    ctx : numpy.ndarray
        The controller's context at ``t_k`` (layout ``C_*`` of :mod:`heli2dof.layout`).
    """

    def __init__(self, scenario: Scenario, n_sig: int = 0, chunk_periods: int = 1000, on_rows=None):
        assert scenario.loop.mode == "sampled", "the stepper runs the sampled loop"
        self.scenario = sc = scenario
        self.loop = compose(sc)
        self.sub = sc.substeps
        self.n_periods = sc.n_steps // self.sub
        self.n_sig = n_sig
        self.on_rows = on_rows
        self.row0 = 0  # index of the row in rec[0]
        every = sc.record_every
        rows = sc.n_steps // every + 1 if on_rows is None else max(STREAM_ROWS, self.sub // every + 2)
        self.rec = np.zeros((rows, N_LOOP + n_sig))
        self.acc = new_accumulator()
        self.xp = initial_plant(sc)
        self.ss = _sensor.initial_state(self.loop.sp, self.xp)
        self.rng = np.random.default_rng(sc.seed)
        self.chunk = chunk_periods
        self.noise = _sensor.noise_block(self.rng, min(self.chunk, self.n_periods) or 1)
        self.noise_start = 0
        self.hold = np.zeros(N_HOLD_FIXED + n_sig)
        self.ctx = np.zeros(N_CTX)
        self.ws = np.zeros(workspace_size(self.rec.shape[1]))
        self.k = 0
        self.event, self.step_index = EV_OK, 0
        # the arguments of python_period, built once: only k, the noise row and (streaming) row0 change
        L = self.loop
        given = {"xp": self.xp, "k": 0, "n_periods": self.n_periods, "substeps": self.sub, "dt": sc.dt,
                 "record_every": every, "rec": self.rec, "row0": 0, "acc": self.acc, "plant_true": L.plant_true,
                 "env": L.env, "ap": L.ap, "ref": L.ref, "con": L.con, "sp": L.sp, "ss": self.ss,
                 "noise": self.noise[0], "hold": self.hold, "ctx": self.ctx, "ws": self.ws}
        self._args = [given[name] for name in PERIOD_ARGS]
        self._call()

    def _flush(self, end: int) -> None:
        """Hand rows ``row0 .. end - 1`` to ``on_rows``; rec[0] then holds row ``end``."""
        if end > self.row0:
            stream_rows(self.on_rows, self.rec[:end - self.row0], self.row0, self.scenario.record_every,
                        self.scenario.dt)
        self.row0 = end
        self._args[_ARG_ROW0] = end

    def _call(self) -> int:
        k = self.k
        if k < self.n_periods and k - self.noise_start >= self.noise.shape[0]:
            self.noise_start = k
            self.noise = _sensor.noise_block(self.rng, min(self.chunk, self.n_periods - k))
        if self.on_rows is not None and k > 0:
            every = self.scenario.record_every
            s0 = (k - 1) * self.sub  # this call records the rows of period k - 1 (and the final one)
            if k * self.sub // every - self.row0 + 1 > self.rec.shape[0]:
                self._flush(-(-s0 // every))
        args = self._args
        args[_ARG_PERIOD] = k
        args[_ARG_NOISE] = self.noise[min(k - self.noise_start, self.noise.shape[0] - 1)]
        ev, step = python_period(*args)
        self.event, self.step_index = ev, step
        return self.event

    @property
    def done(self) -> bool:
        """The last period has run or the loop stopped."""
        return self.k >= self.n_periods or self.event != EV_OK

    @property
    def t(self) -> float:
        """Time of the current sampling instant, s: ``k`` control periods of ``substeps`` steps of ``dt``."""
        return self.k * self.sub * self.scenario.dt

    def start_actuator(self, u1: float, u2: float) -> None:
        """Start the actuator lag at the first applied command (as the compiled loop does)."""
        from ..components.actuator import first_applied

        if any(tc > 0 for tc in self.scenario.actuator.time_constant):
            self.xp[XP_LAG] = first_applied(self.scenario, u1, u2)

    def advance(self, u1: float, u2: float, signals=None) -> int:
        """Hold ``(u1, u2)`` over the current period, then measure at the next instant; the event code."""
        hold = self.hold
        hold[H_U1] = u1
        hold[H_U2] = u2
        m = H_OWN + self.n_sig  # the held measurement follows the signals
        if signals is not None:
            hold[H_OWN:m] = signals
        hold[m:m + N_MEAS] = self.ctx[CTX_MEAS]
        self.k += 1
        return self._call()

    def result(self, status: str | None = None, wall_time: float = 0.0, names=None, message: str | None = None,
               controller: str | None = None):
        """The :class:`~heli2dof.sim.simulate.SimulationResult` of what has run."""
        stopped = not (self.k >= self.n_periods and self.event == EV_OK)
        names = names if names is not None else self.loop.names[:N_LOOP]
        # the angle that left the rig's range (the plant state stays where the loop stopped)
        ranged = self.event in (EV_RANGE_PITCH, EV_RANGE_YAW)
        amount = float(self.xp[XP_THETA + (self.event - EV_RANGE_PITCH)]) if ranged else 0.0
        sc = self.scenario
        if self.on_rows is None:
            return result_from_record(sc, self.rec, self.acc, self.event, self.step_index, amount, wall_time, names,
                                      status=status, message=message, stopped=stopped, controller=controller)
        self._flush(max(self.row0, valid_rows(sc.n_steps, sc.record_every, self.event, self.step_index, stopped)))
        return result_from_record(sc, self.rec[:0], self.acc, self.event, self.step_index, amount, wall_time, names,
                                  status=status, message=message, stopped=stopped, controller=controller, kept=False)
