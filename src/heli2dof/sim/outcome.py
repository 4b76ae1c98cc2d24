"""How a run ended and what it recorded: :class:`SimulationResult`, the statuses, and the
result built from the compiled kernels' record (:func:`result_from_record`).

Shared by the whole-run driver (:mod:`heli2dof.sim.simulate`) and the period-at-a-time one
(:mod:`heli2dof.sim.stepper`), which both record into the same ``rec`` / ``acc`` arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..controllers.base import (
    EV_CONTROLLER_ERROR, EV_DIVERGED, EV_OK, EV_RANGE_PITCH, EV_RANGE_YAW, EV_VIOLATED_PITCH, EV_VIOLATED_YAW,
)
from ..layout import ACC_FIRSTS, ACC_TUBES, ACC_WINDOW_NONE, ACC_WINDOWS, AXES, LOOP_SIGNALS
from ..scenario.config import Scenario
from ..scenario.signals import constrained_period  # noqa: F401 - re-exported

#: How a run ended (README, "Statuses"). Every one but ``completed`` stopped the run early.
STATUSES = ("completed", "barrier_singular", "out_of_range", "diverged", "controller_error", "safety_stop")
#: The statuses of a run that stopped before its duration: not a completed run, whatever its scores.
STOPPED = STATUSES[1:]
#: The status of a run that ran to its end (the others say why it stopped early): what ``--strict`` asks for.
COMPLETED = STATUSES[0]
#: Names written before these statuses (files of older versions): ``ok`` is ``completed``, and
#: ``constraint_violated`` was what a singular barrier was called (it said nothing about the
#: output constraint). Read with :func:`status_name`; only the new names are written.
LEGACY_STATUSES = {"ok": "completed", "constraint_violated": "barrier_singular"}
_STATUS = {EV_OK: "completed", EV_VIOLATED_PITCH: "barrier_singular", EV_VIOLATED_YAW: "barrier_singular",
           EV_DIVERGED: "diverged", EV_CONTROLLER_ERROR: "controller_error", EV_RANGE_PITCH: "out_of_range",
           EV_RANGE_YAW: "out_of_range"}
_EVENT_AXIS = {EV_VIOLATED_PITCH: 0, EV_VIOLATED_YAW: 1, EV_RANGE_PITCH: 0, EV_RANGE_YAW: 1}


def status_name(status: str) -> str:
    """The current name of a status read from a file (old names mapped, see :data:`LEGACY_STATUSES`)."""
    return LEGACY_STATUSES.get(status, status)


@dataclass(frozen=True)
class SimulationResult:
    """Recorded signals of one run and how it ended.

    Attributes
    ----------
    scenario : Scenario
        The configuration that produced it.
    t : numpy.ndarray
        Sample times, s.
    signals : numpy.ndarray
        Shape ``(n_samples, len(names))``, columns named by :attr:`names`.
    status : str
        One of :data:`STATUSES`: ``"completed"``, ``"barrier_singular"`` (the controller's
        barrier became singular: its state left the barrier's domain), ``"out_of_range"`` (a
        plant angle left ``plant.pitch_range`` / ``plant.yaw_range``), ``"diverged"`` or
        ``"controller_error"`` (a Python controller raised or returned an invalid command;
        :attr:`message` says what); ``"safety_stop"`` for a run its safety supervisor ended: a
        real-time run (:mod:`heli2dof.rig`), or a gymnasium episode ended at a constraint violation
        (:mod:`heli2dof.envs`); :attr:`message` says why. Not whether the output constraint held: see
        :attr:`constraint_met`.
    event_time : float or None
        When a run that did not complete stopped, s.
    event_axis : str or None
        ``"pitch"`` or ``"yaw"``: the singular barrier's axis, or the angle out of range.
    event_amount : float or None
        For ``barrier_singular``: by how much the barrier's domain was left (omega z1 beyond
        Q_f or -Q_g), rad; for ``out_of_range``: the angle that left the range, rad.
    wall_time : float
        Seconds spent integrating.
    names : tuple of str
        The loop's signals (:data:`heli2dof.sim.loop.LOOP_SIGNALS`), then the controller's own.
    worst_tube_violation : tuple of float
        Per axis, the largest amount by which ``omega z1`` left ``(-Q_g, Q_f)`` at any plant
        step of the run (0 if never): the tube a barrier enforces, which in terms of z1 is
        ``(-Q_g/omega, Q_f/omega)`` outside ``[T_x, T_y)`` (wider while omega < 1).
    window_violation : tuple of (float or None)
        Per axis, over the plant steps in ``[T_x, T_y)`` (omega = 1), the largest amount by
        which the true error z1 left ``(-Q_g, Q_f)`` (0 if never; None if no step was there).
    window_first_violation : tuple of (float or None)
        Per axis, the first plant-step time in ``[T_x, T_y)`` with z1 on or outside
        ``-Q_g``/``Q_f`` (None if none).
    message : str or None
        For ``controller_error``: what the controller did.
    controller : str or None
        The Python controller that ran (``PATH.py:NAME``), None for a built-in law.
    controller_times : tuple of float
        Seconds per solve of a controller that times its work (the MPC), the whole solve.
    controller_solver_times : tuple of float
        The solver's own share of each solve, s (IPOPT's wall time, the QP solver's call);
        the rest of ``controller_times`` is Python and the model's evaluation.
    controller_fallbacks : int
        Solves that did not converge, where the previous solution shifted was applied.
    traceback : str or None
        For ``controller_error`` raised by the user's code: its full traceback (file and line).
    streamed_end_time : float or None
        When the samples were streamed (``simulate(..., on_rows=...)``) and not kept: the time
        of the last one (None if there was none).
    """

    scenario: Scenario
    t: np.ndarray
    signals: np.ndarray
    status: str
    event_time: float | None = None
    event_axis: str | None = None
    event_amount: float | None = None
    wall_time: float = 0.0
    names: tuple = LOOP_SIGNALS
    worst_tube_violation: tuple = (0.0, 0.0)
    window_violation: tuple = (None, None)
    window_first_violation: tuple = (None, None)
    message: str | None = None
    controller: str | None = None
    controller_times: tuple = ()
    controller_solver_times: tuple = ()
    controller_fallbacks: int = 0
    traceback: str | None = None
    streamed_end_time: float | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        """A signal by name (``"t"``, ``"theta"``, ``"e11"``, ``"u1"``, ..., ``"EF1"``, ``"EG2"``)."""
        if name == "t":
            return self.t
        if name in ("EF1", "EF2"):
            return self[f"Qf{name[-1]}"] + self.scenario.constraint.state_margin
        if name in ("EG1", "EG2"):
            return -self[f"Qg{name[-1]}"] - self.scenario.constraint.state_margin
        try:
            return self.signals[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no signal {name!r}; known: {', '.join(self.columns)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    @property
    def completed(self) -> bool:
        """The run reached its duration (status ``completed``)."""
        return self.status == "completed"

    @property
    def constraint_met(self) -> bool | None:
        """Whether the true output constraint ``-Q_g < z1 < Q_f`` held at every plant step of the
        constrained period ``[T_x, min(T_y, duration))``, the same for every controller.

        ``False`` as soon as one step violated it (even if the run stopped later); ``None``
        (undecided) when there is no constrained period within the run, or the run stopped
        before its end without a violation until then (before T_x: nothing was tested);
        ``True`` otherwise.
        """
        period = constrained_period(self.scenario)
        if period is None:
            return None
        end = period[1]
        if any(w is not None and f is not None for w, f in zip(self.window_violation, self.window_first_violation)):
            return False
        if self.status != "completed" and (self.event_time is None or self.event_time < end):
            return None
        return True

    @property
    def violation_axis(self) -> str | None:
        """Deprecated: the axis of a ``barrier_singular`` stop (use :attr:`event_axis`)."""
        return self.event_axis if self.status == "barrier_singular" else None

    @property
    def violation_amount(self) -> float | None:
        """Deprecated: the amount of a ``barrier_singular`` stop (use :attr:`event_amount`)."""
        return self.event_amount if self.status == "barrier_singular" else None

    @property
    def end_time(self) -> float:
        """Time of the last recorded sample."""
        if self.t.size:
            return float(self.t[-1])
        return self.streamed_end_time or 0.0

    @property
    def columns(self) -> tuple[str, ...]:
        """Every signal name, in :meth:`to_dict` order: ``t``, the recorded :attr:`names`, then the bounds
        ``EF1``, ``EF2`` (``Qf`` plus the state margin) and ``EG1``, ``EG2`` (``-Qg`` minus it)."""
        return ("t", *self.names, "EF1", "EF2", "EG1", "EG2")

    def to_dict(self) -> dict[str, np.ndarray]:
        """Every signal as a name -> array mapping (the columns of :meth:`to_frame`)."""
        return {name: self[name] for name in self.columns}

    def to_frame(self):
        """The signals as a pandas DataFrame (pandas is optional; import it yourself)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_frame() needs pandas; use to_dict() without it") from exc
        return pd.DataFrame(self.to_dict())

    def plot(self, path=None, **kwargs):
        """Figure laid out like Fig. 3-5 of the paper; see :func:`heli2dof.sim.figures.plot_run`."""
        from .figures import plot_run

        return plot_run(self, path=path, **kwargs)




#: Rows per chunk handed to ``on_rows`` (memory of a run that keeps no trajectory, whatever its length).
STREAM_ROWS = 2000


def valid_rows(n_total: int, every: int, event: int, step: int, stopped: bool) -> int:
    """How many recorded rows (every ``every``-th plant step from step 0) a run of ``n_total`` steps
    holds: all of them when it completed, else those strictly before the step of its event."""
    if not stopped:
        return n_total // every + 1
    return (step - 1) // every + 1 if step > 0 else 0


def stream_chunk(on_rows, rec, first, s0, s1, n_total, every, dt, event, step) -> None:
    """Hand the rows a chunk recorded (plant steps ``[s0, s1)``, and ``s1`` when it is the last) to
    ``on_rows(t, rows)``; ``rec[0]`` holds row ``first``."""
    end = (n_total // every if s1 == n_total else (s1 - 1) // every) + 1
    event, step = int(event), int(step)
    end = min(end, valid_rows(n_total, every, event, step, event != EV_OK))
    if end > first:
        stream_rows(on_rows, rec[:end - first], first, every, dt)


def stream_rows(on_rows, rows, first, every, dt) -> None:
    """``on_rows(t, rows)`` for recorded rows ``first, first + 1, ...`` (``every`` plant steps of
    ``dt`` apart), cut before the first non-finite one."""
    bad = ~np.all(np.isfinite(rows), axis=1)
    if bad.any():  # defensive, as in result_from_record(): never hand on a non-finite row
        rows = rows[:int(np.argmax(bad))]
    on_rows(np.arange(first, first + rows.shape[0]) * (every * dt), rows)


def result_from_record(sc: Scenario, rec: np.ndarray, acc: np.ndarray, event: int, step: int, amount: float,
                       wall: float, names: tuple, status: str | None = None, message: str | None = None,
                       stopped: bool | None = None, controller: str | None = None,
                       kept: bool = True) -> SimulationResult:
    """The result of a run from the kernels' record (``rec`` rows, ``acc`` accumulator, the
    ``(event, step, amount)`` they returned): the rows before an event, never a non-finite one
    (none when the rows were handed on instead of ``kept``)."""
    every = sc.record_every
    if stopped is None:
        stopped = event != EV_OK
    n_valid = valid_rows(sc.n_steps, every, event, step, stopped)
    n_rows = n_valid if kept else 0
    signals = rec[:n_rows].copy()
    bad = ~np.all(np.isfinite(signals), axis=1)
    if bad.any():  # defensive: the kernels stop before a non-finite row; never let one through
        n_rows = int(np.argmax(bad))
        signals = signals[:n_rows]
        event, step, stopped = EV_DIVERGED, n_rows * every, True
    t = np.arange(n_rows) * (every * sc.dt)
    status = status or _STATUS[event]
    axis = _EVENT_AXIS.get(event) if status in ("barrier_singular", "out_of_range") else None
    tube = acc[ACC_TUBES]
    window = tuple(None if not (math.isfinite(v) and v > ACC_WINDOW_NONE) else max(0.0, float(v))
                   for v in acc[ACC_WINDOWS])
    first = tuple(float(v) if v >= 0.0 else None for v in acc[ACC_FIRSTS])
    return SimulationResult(
        scenario=sc, t=t, signals=signals, status=status,
        event_time=step * sc.dt if stopped else None,
        event_axis=AXES[axis] if axis is not None else None,
        event_amount=float(amount) if axis is not None else None,
        wall_time=wall, names=tuple(names),
        worst_tube_violation=tuple(float(v) for v in tube) if np.all(np.isfinite(tube)) else (0.0, 0.0),
        window_violation=window, window_first_violation=first,
        message=message, controller=controller,
        streamed_end_time=None if kept or n_valid == 0 else (n_valid - 1) * every * sc.dt,
    )
