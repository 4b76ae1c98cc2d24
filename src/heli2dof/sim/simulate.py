"""The simulator: one entry point, :func:`simulate`.

It composes the components of a scenario (plant with actuator, sensor, the controller
named by ``controller.law`` in :data:`heli2dof.controllers.registry.LAWS`), runs the
compiled loop of :mod:`heli2dof.sim.loop` in the mode ``loop.mode`` in chunks (so that a
progress callback can report between them), and returns a :class:`SimulationResult`.

* An initial state outside the controller's barrier domain is refused before the run
  (:class:`InfeasibleInitialCondition`, naming axis, value and bounds).
* A run ends with one of :data:`STATUSES`: ``completed``; ``barrier_singular`` (the
  controller's barrier became singular: the state left its domain, and a barrier law cannot
  act there; axis, time and amount kept on the result); ``out_of_range`` (a plant angle left
  the rig's range ``plant.pitch_range`` / ``plant.yaw_range``, whatever the controller);
  ``diverged`` (a non-finite value); ``controller_error``. Every status but ``completed``
  stops the run at that step; the signals recorded before it are kept, with no NaN.
* Whether the output constraint held over the constrained period ``[T_x, T_y)`` is separate
  from the status and the same for every controller: :attr:`SimulationResult.constraint_met`,
  :attr:`SimulationResult.window_violation`, :attr:`SimulationResult.window_first_violation`
  (from the true state at every plant step).
* A run is a pure function of its scenario: the sensor noise is drawn from ``seed``.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..components import actuator as _actuator
from ..components import sensor as _sensor
from ..controllers.base import (
    EV_CONTROLLER_ERROR, EV_DIVERGED, EV_OK, EV_RANGE_PITCH, EV_RANGE_YAW, EV_VIOLATED_PITCH, EV_VIOLATED_YAW, N_CTX,
    S_OWN, S_U1, S_U2,
)
from ..controllers.base import ControllerSpec
from ..controllers.registry import LAWS
from ..errors import InfeasibleInitialCondition
from ..codes import AXES  # re-exported: sim.results and readers import it from here
from ..model.thrust import THRUST_MODES
from ..scenario.config import Scenario
from ..scenario.signals import constrained_period  # noqa: F401 - re-exported
from .loop import (
    ACC_FIRST, ACC_TUBE, ACC_WINDOW, ACC_WINDOW_NONE, LOOP_SIGNALS, N_LOOP, N_PLANT_STATE, O_E11, O_E12, O_OMEGA, O_QF1, O_QF2, O_QG1, O_QG2,
    continuous_workspace_size, evaluate_continuous, integrate_continuous, integrate_sampled, new_accumulator, observe,
    workspace_size,
)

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
        :attr:`message` says what); a real-time run (:mod:`heli2dof.rig`) also ``"safety_stop"``
        (:attr:`message` the reason). Not whether the output constraint held: see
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


@dataclass(frozen=True)
class Loop:
    """The composed loop of one scenario: every array the compiled kernels read."""

    scenario: Scenario
    spec: ControllerSpec
    p: np.ndarray
    work: np.ndarray
    plant_true: np.ndarray
    env: np.ndarray
    ap: np.ndarray
    ref: np.ndarray
    con: np.ndarray
    sp: np.ndarray
    names: tuple = field(default=())

    @property
    def n_sig(self) -> int:
        return len(self.spec.signals)

    def context(self, t: float, xp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(ctx, row)`` at ``(t, xp)`` with the true state as the measurement."""
        ctx = np.zeros(N_CTX)
        row = np.zeros(N_LOOP + self.n_sig)
        observe(float(t), np.ascontiguousarray(xp[:N_PLANT_STATE], dtype=np.float64), self.ref, self.con, self.env,
                row, ctx)
        return ctx, row


def compose(scenario: Scenario) -> Loop:
    """The components of ``scenario`` as the arrays of the compiled loop."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"expected a heli2dof.Scenario (see heli2dof.load_scenario), got {type(scenario).__name__}")
    sc = scenario
    spec = LAWS[sc.controller.law]
    pl = sc.plant
    env = np.array([*pl.u_min, *pl.u_max, sc.disturbance.scale, sc.disturbance.phase,
                    float(THRUST_MODES.index(pl.thrust)), pl.thrust_gain, *pl.dead_zone,
                    *pl.pitch_range, *pl.yaw_range], dtype=np.float64)
    h = 1.0 / sc.loop.rate if sc.loop.mode == "sampled" else sc.dt
    return Loop(scenario=sc, spec=spec, p=np.ascontiguousarray(spec.parameters(sc), dtype=np.float64),
                work=np.zeros(max(1, spec.work_size(sc))), plant_true=pl.true.vector(), env=env,
                ap=_actuator.parameters(sc.actuator), ref=sc.reference.vector(), con=sc.constraint.vector(),
                sp=_sensor.parameters(sc.sensor, h), names=(*LOOP_SIGNALS, *spec.signals))


def _infeasible(loop: Loop, ev: int, row: np.ndarray, x1) -> InfeasibleInitialCondition:
    axis = ev - EV_VIOLATED_PITCH
    z = row[(O_E11, O_E12)[axis]]
    qf, qg = row[(O_QF1, O_QF2)[axis]], row[(O_QG1, O_QG2)[axis]]
    om = row[O_OMEGA]
    if loop.scenario.controller.barrier == "atvblf":
        widen = loop.scenario.controller.atvblf_wide * (1.0 - om)
        if widen > 0:
            where = (f"the wide ATVBLF bounds are active from t = 0: z1 must lie in (-(Q_g(0) + wide (1 - omega(0))), "
                     f"Q_f(0) + wide (1 - omega(0))) = ({-qg - widen:.6g}, {qf + widen:.6g})")
        else:
            where = f"the ATVBLF bounds are active from t = 0: z1 must lie in (-Q_g(0), Q_f(0)) = ({-qg:.6g}, {qf:.6g})"
    else:
        where = (f"omega(0) z1 = {om * z:.6g} must lie in (-Q_g(0), Q_f(0)) = ({-qg:.6g}, {qf:.6g}); "
                 "change initial.x1, constraint.T_x or the bounds")
    return InfeasibleInitialCondition(
        f"initial {AXES[axis]} error z1 = {z:.6g} rad (x1 = {x1[axis]:.6g}) is outside the barrier's domain: {where}")


def _initial_plant(sc: Scenario) -> np.ndarray:
    xp = np.zeros(N_PLANT_STATE)
    xp[0:2] = sc.initial.x1
    xp[2:4] = sc.initial.x2
    return xp


def _start(loop: Loop, xp: np.ndarray, ctx0: np.ndarray, row0: np.ndarray) -> np.ndarray:
    """The controller's initial state, and the actuator lag started at the first applied command."""
    sc = loop.scenario
    try:
        xc = np.ascontiguousarray(loop.spec.initial_state(sc, ctx0, loop.p), dtype=np.float64)
    except ValueError as exc:
        if len(exc.args) == 2 and exc.args[0] in (EV_VIOLATED_PITCH, EV_VIOLATED_YAW):
            raise _infeasible(loop, exc.args[0], row0, sc.initial.x1) from None
        raise
    if any(tc > 0 for tc in sc.actuator.time_constant):
        sig = np.zeros(S_OWN + loop.n_sig)
        loop.spec.law(ctx0, loop.p, xc.copy(), np.zeros_like(xc), sig, loop.work)
        xp[4:6] = _actuator.first_applied(sc, float(sig[S_U1]), float(sig[S_U2]))
    return xc


def initial_state(scenario: Scenario, loop: Loop | None = None) -> np.ndarray:
    """The continuous loop's state at t = 0, ``y = [xp, xc]`` (plant with actuator, controller).

    Raises :class:`InfeasibleInitialCondition` when the initial error is outside the
    controller's barrier domain.
    """
    loop = compose(scenario) if loop is None else loop
    xp = _initial_plant(scenario)
    ctx0, row0 = loop.context(0.0, xp)
    xc = _start(loop, xp, ctx0, row0)
    return np.concatenate([xp, xc])


def simulate(scenario: Scenario, *, controller=None, progress: Callable[[float, float], None] | None = None,
             chunk_seconds: float = 1.0, on_rows: Callable[[np.ndarray, np.ndarray], None] | None = None
             ) -> SimulationResult:
    """Simulate the closed loop of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        Complete configuration; ``loop.mode`` selects the continuous or the sampled loop.
    controller : callable or object, optional
        A Python controller (:mod:`heli2dof.controllers.user`): a class or factory called
        with the scenario, or an object with ``step``. It replaces ``controller.law`` and runs
        in the sampled loop at ``loop.rate`` (a continuous scenario is switched to sampled).
    progress : callable, optional
        Called as ``progress(t, duration)`` after each chunk of simulated time.
    chunk_seconds : float
        Simulated time per compiled call between progress reports.
    on_rows : callable, optional
        Streams the recorded samples instead of keeping them: called as ``on_rows(t, rows)``
        after each compiled call with that chunk's sample times and rows (columns
        :attr:`SimulationResult.names`, at most :data:`STREAM_ROWS` rows; the arrays are
        reused, so copy what you keep). The result then holds no samples, and a run's memory
        does not grow with its length (:class:`heli2dof.analysis.metrics.MetricsAccumulator`
        computes the metrics this way).

    Returns
    -------
    SimulationResult
    """
    from .limits import check_simulation_request  # argument kinds and resource limits, before any work

    scenario = check_simulation_request(scenario, progress=progress, chunk_seconds=chunk_seconds, on_rows=on_rows)
    if controller is not None:
        return simulate_python(scenario, controller, progress=progress, chunk_seconds=chunk_seconds, on_rows=on_rows)
    spec = LAWS[scenario.controller.law] if isinstance(scenario, Scenario) else None
    if spec is not None and spec.python is not None:  # a law that is not compiled (the MPC)
        return simulate_python(scenario, spec.python, progress=progress, chunk_seconds=chunk_seconds,
                               name=scenario.controller.law, on_rows=on_rows)
    loop = compose(scenario)
    sc = scenario
    n_total = sc.n_steps
    k = sc.record_every
    dt = sc.dt
    width = N_LOOP + loop.n_sig
    keep = on_rows is None
    if progress is None:  # one compiled call when nobody watches: each call costs ~0.1 ms of dispatch
        chunk_seconds = sc.duration
    if not keep:  # the chunks are bounded in rows, whatever the run's length
        chunk_seconds = min(chunk_seconds, STREAM_ROWS * k * dt)
    acc = new_accumulator()
    xp = _initial_plant(sc)
    ctx0, row0 = loop.context(0.0, xp)
    start = _time.perf_counter()
    if sc.loop.mode == "continuous":
        chunk = max(1, int(round(chunk_seconds / dt)))
        rec = np.zeros((n_total // k + 1 if keep else chunk // k + 2, width))
        y = np.concatenate([xp, _start(loop, xp, ctx0, row0)])
        ws = np.zeros(continuous_workspace_size(y.shape[0], rec.shape[1], loop.n_sig))
        i = 0
        while True:
            stop = min(i + chunk, n_total)
            first = 0 if keep else -(-i // k)
            event, step, amount = integrate_continuous(loop.spec.law, y, i, stop, n_total, dt, k, rec, first, acc,
                                                       loop.plant_true, loop.env, loop.ap, loop.ref, loop.con,
                                                       loop.p, loop.work, loop.n_sig, ws)
            if not keep:
                _stream(on_rows, rec, first, i, stop, n_total, k, dt, event, step)
            if progress is not None:
                progress(min(step, n_total) * dt, sc.duration)
            if event != EV_OK or stop == n_total:
                break
            i = stop
    else:
        sub = sc.substeps
        n_periods = n_total // sub
        rng = np.random.default_rng(sc.seed)
        ss = _sensor.initial_state(loop.sp, xp)
        chunk = max(1, int(round(chunk_seconds * sc.loop.rate)))
        rec = np.zeros((n_total // k + 1 if keep else chunk * sub // k + 2, width))
        noise = _sensor.noise_block(rng, min(chunk, n_periods) or 1)
        meas = np.zeros(4)
        _sensor.sense(xp, loop.sp, ss.copy(), noise[0], meas)  # what the controller sees at t = 0
        ctx0[1:5] = meas
        xc = _start(loop, xp, ctx0, row0)
        hold = np.zeros(6 + loop.n_sig)
        ctx = np.zeros(N_CTX)
        sig = np.zeros(S_OWN + loop.n_sig)
        ws = np.zeros(workspace_size(rec.shape[1], xc.shape[0]))
        kk = 0
        while True:
            stop = min(kk + chunk, n_periods)
            first = 0 if keep else -(-(kk * sub) // k)
            event, step, amount = integrate_sampled(loop.spec.law, xp, xc, kk, stop, n_periods, sub, dt, k, rec,
                                                    first, acc, loop.plant_true, loop.env, loop.ap, loop.ref, loop.con,
                                                    loop.p, loop.work, loop.sp, ss, noise, hold, ctx, sig, ws)
            if not keep:
                _stream(on_rows, rec, first, kk * sub, stop * sub, n_total, k, dt, event, step)
            if progress is not None:
                progress(min(step, n_total) * dt, sc.duration)
            if event != EV_OK or stop == n_periods:
                break
            kk = stop
            noise = _sensor.noise_block(rng, min(chunk, n_periods - kk))
    wall = _time.perf_counter() - start
    if not keep:
        return finish(sc, rec[:0], acc, int(event), int(step), amount, wall, loop.names, kept=False)
    return finish(sc, rec, acc, int(event), int(step), amount, wall, loop.names)


#: Rows per chunk handed to ``on_rows`` (memory of a run that keeps no trajectory, whatever its length).
STREAM_ROWS = 2000


def _valid_rows(n_total: int, k: int, event: int, step: int, stopped: bool) -> int:
    """How many recorded rows (every ``k``-th step from step 0) a run holds: all of them when it
    completed, else those strictly before the step of its event."""
    if not stopped:
        return n_total // k + 1
    return (step - 1) // k + 1 if step > 0 else 0


def _stream(on_rows, rec, first, s0, s1, n_total, k, dt, event, step) -> None:
    """Hand the rows a chunk recorded (plant steps ``[s0, s1)``, and ``s1`` when it is the last) to
    ``on_rows(t, rows)``; ``rec[0]`` holds row ``first``."""
    end = (n_total // k if s1 == n_total else (s1 - 1) // k) + 1
    event, step = int(event), int(step)
    end = min(end, _valid_rows(n_total, k, event, step, event != EV_OK))
    if end > first:
        _stream_rows(on_rows, rec[:end - first], first, k, dt)


def _stream_rows(on_rows, rows, first, k, dt) -> None:
    bad = ~np.all(np.isfinite(rows), axis=1)
    if bad.any():  # defensive, as in finish(): never hand on a non-finite row
        rows = rows[:int(np.argmax(bad))]
    on_rows(np.arange(first, first + rows.shape[0]) * (k * dt), rows)


def as_sampled(scenario: Scenario) -> Scenario:
    """The scenario in the sampled loop (unchanged if it is already)."""
    if scenario.loop.mode == "sampled":
        return scenario
    from ..scenario.files import override

    return override(scenario, {"loop.mode": "sampled"})


def simulate_python(scenario: Scenario, controller, *, progress=None, chunk_seconds: float = 1.0,
                    name: str | None = None, on_rows=None) -> SimulationResult:
    """:func:`simulate` with a Python controller (see there); ``name`` labels it in the result."""
    from ..controllers.user import instantiate
    from ..errors import ScenarioError
    from ..interrupts import handling_signals

    if not isinstance(scenario, Scenario):
        raise TypeError(f"expected a heli2dof.Scenario (see heli2dof.load_scenario), got {type(scenario).__name__}")
    sc = as_sampled(scenario)
    label = name or getattr(controller, "__name__", type(controller).__name__)
    with handling_signals():  # a KeyboardInterrupt the user's code raises is its failure, not a Ctrl-C
        try:
            is_object = callable(getattr(controller, "step", None)) and not isinstance(controller, type)
        except BaseException as exc:
            from ..interrupts import format_user_error, from_user

            if not from_user(exc):
                raise
            raise ScenarioError(f"{label}: looking up its step method failed: {format_user_error(exc)[0]}") from None
        obj = controller if is_object else instantiate(controller, sc, label)
        return _run_python(sc, obj, label, progress, chunk_seconds, on_rows)


def _run_python(sc: Scenario, obj, label: str, progress, chunk_seconds: float, on_rows) -> SimulationResult:
    """The sampled loop driven by the Python controller ``obj``: a failure of the user's code at any
    call (any ``BaseException`` but a delivered signal) ends the run as ``controller_error`` with
    the samples before it, its message naming the last frame and its traceback in the result."""
    from ..controllers.user import ControllerError, Observation, command
    from ..interrupts import format_user_error, from_user, last_frame
    from .loop import N_LOOP
    from .stepper import Stepper

    start = _time.perf_counter()
    stepper = Stepper(sc, n_sig=0, on_rows=on_rows)  # measures at t = 0; rebuilt below if it has signals
    preview = _previewer(stepper)
    obs = Observation(stepper.ctx, preview)
    message, names, trace = None, (), None
    try:
        signals_of = getattr(obj, "signals", None)
        reset = getattr(obj, "reset", None)
        if callable(reset):
            reset(obs)
        u1, u2 = command(obj.step(obs), 0.0)
        extra = _signals(signals_of, 0.0)
        names = tuple(extra)
        if names:
            stepper = Stepper(sc, n_sig=len(names), on_rows=on_rows)  # the same measurement at t = 0
        stepper.start_actuator(u1, u2)
        every = max(1, int(round(chunk_seconds * sc.loop.rate)))
        while True:
            stepper.advance(u1, u2, list(extra.values()))
            if stepper.k % every == 0 and progress is not None:
                progress(stepper.t, sc.duration)
            if stepper.done:
                break
            obs = Observation(stepper.ctx, preview)
            u1, u2 = command(obj.step(obs), obs.t)
            extra = _signals(signals_of, obs.t, names)
        status = None
    except ControllerError as exc:
        message, status = str(exc), "controller_error"
        if exc.__cause__ is not None:
            trace = format_user_error(exc.__cause__)[1]
    except BaseException as exc:  # the user's code raised: the run stops there, the samples before it are kept
        if not from_user(exc):
            raise
        trace, where = format_user_error(exc)[1], last_frame(exc)
        message = f"{type(exc).__name__} at t = {obs.t:.6g} s: {exc}" + (f" ({where})" if where else "")
        status = "controller_error"
    st = stepper
    if status == "controller_error":
        st.event, st.step_index = EV_CONTROLLER_ERROR, st.k * st.sub
    if progress is not None:
        progress(min(st.t, sc.duration), sc.duration)
    all_names = (*st.loop.names[:N_LOOP], *names)
    r = st.result(status=status, wall_time=_time.perf_counter() - start, names=all_names, message=message,
                  controller=label)
    if trace is not None:
        from dataclasses import replace

        r = replace(r, traceback=trace)
    try:
        times = getattr(obj, "solve_times", None)  # a controller that times its own work (the MPC)
        if times:
            from dataclasses import replace

            r = replace(r, controller_times=tuple(float(x) for x in times),
                        controller_solver_times=tuple(float(x) for x in getattr(obj, "solver_times", ())),
                        controller_fallbacks=int(getattr(obj, "fallbacks", 0)))
    except BaseException as exc:  # not part of the run: ignore a user's attribute that cannot be read
        if not from_user(exc):
            raise
    return r


def _signals(signals_of, t: float, names: tuple | None = None) -> dict:
    from ..controllers.user import ControllerError

    if signals_of is None:
        return {}
    try:
        out = dict(signals_of())
        out = {str(k): float(v) for k, v in out.items()}
    except BaseException as exc:
        from ..interrupts import format_user_error, from_user

        if not from_user(exc):
            raise
        raise ControllerError(f"signals() at t = {t:.6g} s: {format_user_error(exc)[0]}") from exc
    if names is not None and tuple(out) != names:
        raise ControllerError(f"signals() at t = {t:.6g} s returned keys {list(out)}, expected {list(names)}")
    if not all(math.isfinite(v) for v in out.values()):
        raise ControllerError(f"signals() at t = {t:.6g} s returned a non-finite value: {out}")
    return out


def _previewer(stepper):
    """``preview(t, obs)``: an Observation at a future ``t`` with the present measurement."""
    from ..controllers.user import Observation

    loop = stepper.loop

    def preview(t: float, obs):
        ctx, _ = loop.context(t, stepper.xp)
        ctx[1:3] = obs.y
        ctx[3:5] = obs.y_dot
        return Observation(ctx, preview)

    return preview


def finish(sc: Scenario, rec: np.ndarray, acc: np.ndarray, event: int, step: int, amount: float, wall: float,
           names: tuple, status: str | None = None, message: str | None = None, stopped: bool | None = None,
           controller: str | None = None, kept: bool = True) -> SimulationResult:
    """The result of a run from the kernels' record: the rows before an event, never a non-finite one
    (none when the rows were handed on instead of ``kept``)."""
    k = sc.record_every
    if stopped is None:
        stopped = event != EV_OK
    n_valid = _valid_rows(sc.n_steps, k, event, step, stopped)
    n_rows = n_valid if kept else 0
    signals = rec[:n_rows].copy()
    bad = ~np.all(np.isfinite(signals), axis=1)
    if bad.any():  # defensive: the kernels stop before a non-finite row; never let one through
        n_rows = int(np.argmax(bad))
        signals = signals[:n_rows]
        event, step, stopped = EV_DIVERGED, n_rows * k, True
    t = np.arange(n_rows) * (k * sc.dt)
    status = status or _STATUS[event]
    axis = _EVENT_AXIS.get(event) if status in ("barrier_singular", "out_of_range") else None
    tube = acc[ACC_TUBE:ACC_TUBE + 2]
    window = tuple(None if not (math.isfinite(v) and v > ACC_WINDOW_NONE) else max(0.0, float(v))
                   for v in acc[ACC_WINDOW:ACC_WINDOW + 2])
    first = tuple(float(v) if v >= 0.0 else None for v in acc[ACC_FIRST:ACC_FIRST + 2])
    return SimulationResult(
        scenario=sc, t=t, signals=signals, status=status,
        event_time=step * sc.dt if stopped else None,
        event_axis=AXES[axis] if axis is not None else None,
        event_amount=float(amount) if axis is not None else None,
        wall_time=wall, names=tuple(names),
        worst_tube_violation=(float(tube[0]), float(tube[1])) if np.all(np.isfinite(tube)) else (0.0, 0.0),
        window_violation=window, window_first_violation=first,
        message=message, controller=controller,
        streamed_end_time=None if kept or n_valid == 0 else (n_valid - 1) * k * sc.dt,
    )


def evaluate(scenario_or_loop, t: float, y: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """``(event, dy, row)`` of the continuous loop at ``(t, y)``; ``row`` over the loop's ``names``."""
    loop = scenario_or_loop if isinstance(scenario_or_loop, Loop) else compose(scenario_or_loop)
    y = np.ascontiguousarray(y, dtype=np.float64)
    dy = np.zeros_like(y)
    row = np.zeros(N_LOOP + loop.n_sig)
    sig = np.zeros(S_OWN + loop.n_sig)
    ctx = np.zeros(N_CTX)
    ev = evaluate_continuous(loop.spec.law, float(t), y, loop.plant_true, loop.env, loop.ap, loop.ref, loop.con,
                             loop.p, loop.work, sig, dy, row, ctx)
    return int(ev), dy, row


def closed_loop_rhs(scenario: Scenario):
    """``f(t, y)`` of the continuous loop for use with ``scipy.integrate.solve_ivp``.

    Raises ``FloatingPointError`` where the state leaves the controller's barrier domain.
    """
    loop = compose(scenario)

    def f(t, y):
        ev, dy, _ = evaluate(loop, t, y)
        if ev != EV_OK:
            raise FloatingPointError(f"closed loop left the barrier's domain at t = {t}")
        return dy

    return f


def output_at(scenario: Scenario, t: float, y: np.ndarray) -> dict[str, float]:
    """The recorded signals at one point ``(t, y)`` of the continuous loop, by name."""
    loop = compose(scenario)
    _, _, row = evaluate(loop, t, y)
    return dict(zip(loop.names, row.tolist()))


__all__ = ["simulate", "SimulationResult", "constrained_period", "STATUSES", "STOPPED", "status_name", "InfeasibleInitialCondition", "initial_state", "compose", "evaluate",
           "closed_loop_rhs", "output_at"]
