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
from typing import Callable

import numpy as np

from ..components import sensor as _sensor
from ..controllers.base import EV_CONTROLLER_ERROR, EV_OK
from ..controllers.registry import LAWS
from ..errors import InfeasibleInitialCondition
from ..interrupts import raise_if_delivered
from ..codes import AXES  # noqa: F401 - re-exported: sim.results and readers import it from here
from ..layout import CTX_MEAS, CTX_Y, CTX_Y_DOT, N_CTX, N_HOLD_FIXED, N_LOOP, N_MEAS, S_OWN
from ..scenario.config import Scenario
from .compose import (  # noqa: F401 (re-exported: the public names of this module before the split)
    ComposedLoop, as_sampled, compose, initial_plant, initial_state, require_scenario, start_controller,
)
from .loop import (
    continuous_workspace_size, evaluate_continuous, integrate_continuous, integrate_sampled, new_accumulator,
    workspace_size,
)
from .outcome import (  # noqa: F401 (re-exported)
    COMPLETED, LEGACY_STATUSES, STATUSES, STOPPED, STREAM_ROWS, SimulationResult, constrained_period,
    result_from_record, status_name, stream_chunk, valid_rows,
)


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
        does not grow with its length (:class:`heli2dof.sim.metrics.MetricsAccumulator`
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
    keep = on_rows is None
    chunk_seconds = _chunk_seconds(scenario, chunk_seconds, progress, keep)
    acc = new_accumulator()
    xp = initial_plant(scenario)
    ctx0, row0 = loop.context(0.0, xp)
    run = _run_continuous if scenario.loop.mode == "continuous" else _run_sampled
    start = _time.perf_counter()
    rec, event, step, amount = run(loop, acc, xp, ctx0, row0, chunk_seconds, progress, on_rows)
    wall = _time.perf_counter() - start
    return result_from_record(scenario, rec if keep else rec[:0], acc, int(event), int(step), amount, wall,
                              loop.names, kept=keep)



def _chunk_seconds(sc: Scenario, chunk_seconds: float, progress, keep: bool) -> float:
    """Simulated time per compiled call: the whole run when nobody watches (each call costs ~0.1 ms
    of dispatch), at most ``STREAM_ROWS`` rows when the rows are streamed."""
    if progress is None:
        chunk_seconds = sc.duration
    if not keep:  # the chunks are bounded in rows, whatever the run's length
        chunk_seconds = min(chunk_seconds, STREAM_ROWS * sc.record_every * sc.dt)
    return chunk_seconds


def _run_continuous(loop: ComposedLoop, acc, xp, ctx0, row0, chunk_seconds, progress, on_rows):
    """The continuous loop in chunks; ``(rec, event, step, amount)``."""
    sc = loop.scenario
    n_total, every, dt, keep = sc.n_steps, sc.record_every, sc.dt, on_rows is None
    chunk = max(1, int(round(chunk_seconds / dt)))
    rec = np.zeros((n_total // every + 1 if keep else chunk // every + 2, N_LOOP + loop.n_sig))
    y = np.concatenate([xp, start_controller(loop, xp, ctx0, row0)])
    ws = np.zeros(continuous_workspace_size(y.shape[0], rec.shape[1], loop.n_sig))
    i = 0
    while True:
        raise_if_delivered()  # a Ctrl-C whose KeyboardInterrupt was lost still stops the run here
        stop = min(i + chunk, n_total)
        first = 0 if keep else -(-i // every)
        event, step, amount = integrate_continuous(loop.spec.law, y, i, stop, n_total, dt, every, rec, first, acc,
                                                   loop.model, loop.p, loop.work, loop.n_sig, ws)
        if not keep:
            stream_chunk(on_rows, rec, first, i, stop, n_total, every, dt, event, step)
        if progress is not None:
            progress(min(step, n_total) * dt, sc.duration)
        if event != EV_OK or stop == n_total:
            return rec, event, step, amount
        i = stop


def _run_sampled(loop: ComposedLoop, acc, xp, ctx0, row0, chunk_seconds, progress, on_rows):
    """The sampled loop in chunks of control periods; ``(rec, event, step, amount)``."""
    sc = loop.scenario
    n_total, every, dt, keep = sc.n_steps, sc.record_every, sc.dt, on_rows is None
    sub = sc.substeps
    n_periods = n_total // sub
    rng = np.random.default_rng(sc.seed)
    ss = _sensor.initial_state(loop.sp, xp)
    chunk = max(1, int(round(chunk_seconds * sc.loop.rate)))
    rec = np.zeros((n_total // every + 1 if keep else chunk * sub // every + 2, N_LOOP + loop.n_sig))
    noise = _sensor.noise_block(rng, min(chunk, n_periods) or 1)
    meas = np.zeros(N_MEAS)
    _sensor.sense(xp, loop.sp, ss.copy(), noise[0], meas)  # what the controller sees at t = 0
    ctx0[CTX_MEAS] = meas
    xc = start_controller(loop, xp, ctx0, row0)
    hold = np.zeros(N_HOLD_FIXED + loop.n_sig)
    ctx = np.zeros(N_CTX)
    sig = np.zeros(S_OWN + loop.n_sig)
    ws = np.zeros(workspace_size(rec.shape[1], xc.shape[0]))
    period = 0
    while True:
        raise_if_delivered()
        stop = min(period + chunk, n_periods)
        first = 0 if keep else -(-(period * sub) // every)
        event, step, amount = integrate_sampled(loop.spec.law, xp, xc, period, stop, n_periods, sub, dt, every, rec,
                                                first, acc, loop.model, loop.p, loop.work, loop.sp, ss, noise, hold,
                                                ctx, sig, ws)
        if not keep:
            stream_chunk(on_rows, rec, first, period * sub, stop * sub, n_total, every, dt, event, step)
        if progress is not None:
            progress(min(step, n_total) * dt, sc.duration)
        if event != EV_OK or stop == n_periods:
            return rec, event, step, amount
        period = stop
        noise = _sensor.noise_block(rng, min(chunk, n_periods - period))


def simulate_python(scenario: Scenario, controller, *, progress=None, chunk_seconds: float = 1.0,
                    name: str | None = None, on_rows=None) -> SimulationResult:
    """:func:`simulate` with a Python controller (see there); ``name`` labels it in the result."""
    from ..controllers.user import instantiate
    from ..errors import ScenarioError
    from ..interrupts import handling_signals

    require_scenario(scenario)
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
        raise_if_delivered()
        while True:
            stepper.advance(u1, u2, list(extra.values()))
            if stepper.k % every == 0:
                raise_if_delivered()
                if progress is not None:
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
        ctx[CTX_Y] = obs.y
        ctx[CTX_Y_DOT] = obs.y_dot
        return Observation(ctx, preview)

    return preview



#: The law kernels as first-class function values with their address looked up once (:func:`_law_value`).
_LAW_VALUES: dict = {}


def _law_value(law):
    """``law`` (a numba dispatcher of ``LAW_SIGNATURE``) as a value whose compiled address is looked
    up once: passed as the dispatcher itself, numba resolves the compile result and the wrapper
    address on every call (about 50 us of the 72 us of one :func:`evaluate` measured here, which
    ``solve_ivp`` calls some 10^5 times per adaptive check). The same compiled function is called,
    so the results are the same. Falls back to ``law`` itself where the lookup is not possible."""
    v = _LAW_VALUES.get(law)
    if v is None:
        from numba.core.types.function_type import WrapperAddressProtocol
        from numba.experimental.function_type import _get_wrapper_address

        from ..controllers.base import LAW_SIGNATURE

        class _Law(WrapperAddressProtocol):
            def __init__(self, addr):
                self._addr = addr

            def __wrapper_address__(self):
                return self._addr

            def signature(self):
                return LAW_SIGNATURE

        try:
            v = _Law(_get_wrapper_address(law, LAW_SIGNATURE))
        except Exception:  # not a compiled law of that signature: numba's own conversion, per call
            v = law
        _LAW_VALUES[law] = v
    return v


def evaluate(scenario_or_loop, t: float, y: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """``(event, dy, row)`` of the continuous loop at ``(t, y)``; ``row`` over the loop's ``names``."""
    loop = scenario_or_loop if isinstance(scenario_or_loop, ComposedLoop) else compose(scenario_or_loop)
    y = np.ascontiguousarray(y, dtype=np.float64)
    dy = np.zeros_like(y)
    row = np.zeros(N_LOOP + loop.n_sig)
    sig = np.zeros(S_OWN + loop.n_sig)
    ctx = np.zeros(N_CTX)
    ev = evaluate_continuous(_law_value(loop.spec.law), float(t), y, loop.plant_true, loop.env, loop.ap, loop.ref, loop.con,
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

__all__ = ["simulate", "SimulationResult", "constrained_period", "STATUSES", "STOPPED", "status_name",
           "InfeasibleInitialCondition", "initial_state", "compose", "evaluate", "closed_loop_rhs", "output_at"]
