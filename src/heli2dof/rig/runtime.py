"""The real-time runner: any controller heli2dof runs, at ``loop.rate``, against a rig interface.

Every period ``k`` has the absolute deadline ``t_0 + k h`` on the monotonic clock
(``time.perf_counter``; ``h = 1 / loop.rate``), so a long run does not drift. The runner sleeps
until :data:`SPIN_S` before the deadline, then spins to it (``time.sleep`` alone overshoots by
tens of microseconds), and then: reads the encoders, runs the sensor's software part (the
velocity filter and the delay of ``[sensor]``; the quantisation and noise are the rig's), checks
the measurement (:mod:`.supervisor`), computes the command, checks and clips it, writes it.
Per period it records ``rt_late`` (start against the deadline, s: the jitter), ``rt_compute``
(read, compute and write, s) and ``rt_miss`` (1 when the work of period ``k`` ended after the
deadline of period ``k + 1``).

Overrun policy: the last command stays on the rig (the DAC holds it) until the next one is
written, and a period whose deadline is already a full period past when the runner gets to it is
skipped, not run late: the runner resumes at the latest deadline that has passed, counts every
skipped period as a miss (``skipped_periods``), and keeps the absolute grid (no catching up, no
drift); a compiled law's state is carried over the skipped time (forward Euler with its last
rate, as each step). ``rig.watchdog`` misses in a row stop the run. With a rig interface whose read waits for
the board's own sample clock (``paced``: Quanser's task-based reader) the runner does not sleep
and never skips (the board paces the loop); it only times.

The garbage collector is kept out of the loop (``gc.collect``, ``gc.freeze``, ``gc.disable``
before the first period; restored after). Every exit, a trip, a rig error, the controller
raising, Ctrl-C, SIGTERM or any other exception, goes through ``safe_stop`` (zero volts,
motors disabled) and ``close`` with SIGINT and SIGTERM blocked while they run.

Long: run - the real-time period is one frame of local variables on purpose (no calls or attribute
lookups between the read and the write), and its try/finally is what guarantees zero volts.
"""

from __future__ import annotations

import gc
import math
import signal
import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..components.sensor import SP_Q1, SP_Q2, SP_STD1, SP_STD2, initial_state, sense
from ..controllers.base import C_PSI, C_PSI_DOT, C_RECORD, C_THETA, C_THETA_DOT, N_CTX, S_OWN
from ..layout import (
    CTX_Y, CTX_Y_DOT, MEAS_Y1, MEAS_Y1_DOT, MEAS_Y2, MEAS_Y2_DOT, XP_PSI, XP_PSI_DOT, XP_THETA, XP_THETA_DOT, XP_X1,
)
from ..controllers.registry import LAWS
from ..controllers.user import BuiltinController, ControllerError, Observation, instantiate
from ..model.plant import saturation
from ..scenario.config import Scenario
from ..scenario.files import override
from ..sim.loop import (LOOP_SIGNALS, N_LOOP, N_PLANT_STATE, O_D1, O_D2, O_SU1, O_SU2, O_U1, O_U2, O_V1, O_V2, O_Y1,
                        O_Y1_DOT, O_Y2, O_Y2_DOT, observe)
from ..sim.simulate import STATUSES, SimulationResult, as_sampled, compose
from .io import RigError
from .supervisor import SafetyTrip, Supervisor

#: The runner sleeps until this long before a deadline, then spins, s.
SPIN_S = 3e-4
#: Per-period timing columns added to trajectory.csv.
TIMING_COLUMNS = ("rt_late", "rt_compute", "rt_miss")
#: Status of a run the supervisor (or an interrupt, or a failure) stopped.
SAFETY_STOP = "safety_stop"
#: Status of a run that ran its whole duration: the simulator's own name for it.
COMPLETED = STATUSES[0]


@dataclass
class RigRun:
    """What a real-time run gives: the result (files as ``heli2dof run``), its timing metrics, and
    the interrupt to re-raise once the files are written (Ctrl-C: exit 130, SIGTERM: 143)."""

    result: SimulationResult
    timing: dict
    reason: str | None = None
    interrupt: BaseException | None = None
    io_errors: list = field(default_factory=list)


def timing_metrics(late: np.ndarray, compute: np.ndarray, missed: int, periods: int, skipped: int, rate: float) -> dict:
    """The keys metrics.json adds for a real-time run (seconds; None where no period ran)."""
    def pct(a, q):
        return float(np.percentile(a, q)) if a.size else None

    return {
        "rate_hz": rate,
        "periods": int(periods),
        "deadline_misses": int(missed),
        "skipped_periods": int(skipped),
        "deadline_miss_fraction": missed / periods if periods else None,
        "jitter_p50_s": pct(late, 50),
        "jitter_p99_s": pct(late, 99),
        "jitter_max_s": float(late.max()) if late.size else None,
        "compute_p50_s": pct(compute, 50),
        "compute_p99_s": pct(compute, 99),
        "compute_max_s": float(compute.max()) if compute.size else None,
    }


def wait_until(deadline: float, clock=time.perf_counter, sleep=time.sleep, spin: float = SPIN_S) -> None:
    """Sleep until ``spin`` before ``deadline``, then spin to it."""
    left = deadline - clock()
    if left > spin:
        sleep(left - spin)
    while clock() < deadline:
        pass


class _Blocked:
    """SIGINT and SIGTERM held back (delivered on exit) while the rig is made safe."""

    def __enter__(self):
        self.on = threading.current_thread() is threading.main_thread()
        if self.on:
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        return self

    def __exit__(self, *exc):
        if self.on:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)


def _controller(sc: Scenario, controller, label):
    if controller is not None:
        return (controller if callable(getattr(controller, "step", None)) and not isinstance(controller, type)
                else instantiate(controller, sc, label)), label
    spec = LAWS[sc.controller.law]
    factory = spec.python if spec.python is not None else BuiltinController
    return instantiate(factory, sc, sc.controller.law), sc.controller.law


def _pair(u, t: float) -> tuple[float, float]:
    """The controller's command as two floats (non-finite ones pass: the supervisor trips on them)."""
    try:
        u1, u2 = u
        return float(u1), float(u2)
    except Exception:
        raise ControllerError(f"step() at t = {t:.6g} s returned {u!r}; expected a sequence of two numbers") from None


def run(scenario: Scenario, io, controller=None, label: str | None = None, clock=time.perf_counter,
        sleep=time.sleep) -> RigRun:
    """Run ``scenario``'s controller (or ``controller``, a Python controller factory or object, as
    ``--controller``) in real time against the rig interface ``io`` (:mod:`heli2dof.rig.io`).

    The scenario runs in the sampled loop at ``loop.rate`` for ``duration``; one row is recorded
    per period (``record_every`` becomes the period). Returns a :class:`RigRun`; never leaves the
    motors on (module docstring).
    """
    sc = as_sampled(scenario)
    sub = sc.substeps
    sc = override(sc, {"record_every": sub})
    h = sub * sc.dt
    n_periods = sc.n_steps // sub
    loop = compose(sc)
    obj, label = _controller(sc, controller, label)
    signals_of = getattr(obj, "signals", None)
    builtin = isinstance(obj, BuiltinController)
    if builtin:
        own = obj.sig[S_OWN:]
        extra = dict.fromkeys(obj.spec.signals, 0.0)
    sp = loop.sp.copy()
    sp[[SP_Q1, SP_Q2, SP_STD1, SP_STD2]] = 0.0  # quantisation and noise are the rig's own
    sup = Supervisor(sc.rig)
    xm = np.zeros(N_PLANT_STATE)
    meas = np.zeros(4)
    zero2 = np.zeros(2)
    ctx = np.zeros(N_CTX)
    row = np.zeros(N_LOOP)
    late = np.zeros(n_periods)
    comp = np.zeros(n_periods)
    miss = np.zeros(n_periods)
    index = np.zeros(n_periods, dtype=np.int64)  # the period of each row (skipped periods have none)
    rows = None
    names: tuple = ()
    ss = None
    done = skipped = 0
    k = k_last = 0
    reason = interrupt = None
    event_time = None
    errors: list[str] = []

    def preview(t, o):
        ctx_t, _ = loop.context(t, xm)
        ctx_t[CTX_Y] = o.y
        ctx_t[CTX_Y_DOT] = o.y_dot
        return Observation(ctx_t, preview)

    # Compile (or load from numba's cache) the kernels the loop calls from Python, before the clock starts.
    xw = np.zeros(N_PLANT_STATE)
    xw[XP_X1] = sc.initial.x1
    sense(xw, sp, initial_state(sp, xw), zero2, meas)
    observe(0.0, xw, loop.ref, loop.con, loop.env, row, ctx)
    gc_was = gc.isenabled()
    try:
        io.open()
        gc.collect()
        gc.freeze()
        gc.disable()
        io.start(sc.loop.rate)  # the rig's clock (the twin's t = 0) starts here: the first period follows at once
        t0 = clock()
        while k < n_periods:
            deadline = t0 + k * h
            if not io.paced:
                wait_until(deadline, clock, sleep)
            start = clock()
            if not io.paced and k > 0:
                behind = int((start - t0) // h)
                if behind > k:  # overrun: skip to the latest deadline that has passed; the rig holds the command
                    behind = min(behind, n_periods)
                    skipped += behind - k
                    for _ in range(behind - k):
                        sup.period(k * h, True)
                    k = behind
                    if k >= n_periods:
                        break
                    deadline = t0 + k * h
            tk = k * h
            y, y_dot = io.read(k, tk)
            if io.paced:
                start = clock()  # the board's sample has arrived: the period starts now
            sup.measurement(tk, y, y_dot)
            xm[XP_THETA], xm[XP_PSI] = y
            xm[XP_THETA_DOT], xm[XP_PSI_DOT] = y_dot
            if ss is None:
                ss = initial_state(sp, xm)
            sense(xm, sp, ss, zero2, meas)  # velocity filter and delay, as the simulator's sensor
            observe(tk, xm, loop.ref, loop.con, loop.env, row, ctx)
            ctx[C_THETA] = meas[MEAS_Y1]
            ctx[C_PSI] = meas[MEAS_Y2]
            ctx[C_THETA_DOT] = meas[MEAS_Y1_DOT]
            ctx[C_PSI_DOT] = meas[MEAS_Y2_DOT]
            ctx[C_RECORD] = 1.0
            try:
                if builtin:  # a compiled law: straight from ctx (the same law and Euler update)
                    if k == 0:
                        obj.reset_ctx(ctx)
                    elif k - k_last > 1:  # skipped periods: its state goes on over the time that passed
                        obj.xc += (k - k_last - 1) * h * obj.dxc  # (forward Euler, as each step; a Python
                        #                                            controller sees obs.t and does its own)
                    u1, u2 = obj.step_ctx(ctx)
                else:
                    obs = Observation(ctx, preview)
                    if k == 0 and callable(getattr(obj, "reset", None)):
                        obj.reset(obs)
                    u1, u2 = _pair(obj.step(obs), tk)
                    extra = {} if signals_of is None else {str(a): float(b) for a, b in dict(signals_of()).items()}
            except ControllerError as exc:
                raise SafetyTrip(f"controller error: {exc}") from None
            except Exception as exc:  # the controller's own code raised: stop safely, say what
                raise SafetyTrip(f"controller error: {type(exc).__name__} at t = {tk:.6g} s: {exc}") from None
            v1, v2 = sup.command(tk, u1, u2)
            io.write(k, tk, v1, v2)
            end = clock()
            if rows is None:  # first period: the controller's signals are known now
                names = tuple(extra)
                rows = np.zeros((n_periods, N_LOOP + len(names) + len(TIMING_COLUMNS)))
            r = rows[done]
            r[:N_LOOP] = row
            r[O_U1] = u1
            r[O_U2] = u2
            r[O_SU1] = r[O_V1] = saturation(v1, sc.plant.u_min[0], sc.plant.u_max[0])
            r[O_SU2] = r[O_V2] = saturation(v2, sc.plant.u_min[1], sc.plant.u_max[1])
            r[O_D1] = r[O_D2] = 0.0  # not measured on a rig
            r[O_Y1] = meas[MEAS_Y1]
            r[O_Y2] = meas[MEAS_Y2]
            r[O_Y1_DOT] = meas[MEAS_Y1_DOT]
            r[O_Y2_DOT] = meas[MEAS_Y2_DOT]
            if builtin:
                r[N_LOOP:N_LOOP + own.shape[0]] = own
            else:
                for j, v in enumerate(extra.values()):
                    r[N_LOOP + j] = v
            la, co, mi = start - deadline, end - start, 1.0 if end > deadline + h else 0.0
            late[done] = la
            comp[done] = co
            miss[done] = mi
            index[done] = k
            k_last = k
            r[-3] = la
            r[-2] = co
            r[-1] = mi
            done += 1
            sup.period(tk, mi > 0)
            k += 1
    except SafetyTrip as exc:
        reason, event_time = str(exc), k * h
    except RigError as exc:
        reason, event_time = str(exc), k * h
    except KeyboardInterrupt as exc:
        term = type(exc).__name__ == "Terminated"
        reason, event_time = ("terminated (SIGTERM)" if term else "interrupted (Ctrl-C)"), k * h
        interrupt = exc
    finally:
        with _Blocked():
            try:
                errors += io.safe_stop()
            finally:
                io.close()
                errors += getattr(io, "close_errors", [])
                gc.unfreeze()
                if gc_was:
                    gc.enable()
    if reason is not None and errors:
        reason += "; " + "; ".join(errors)
    width = N_LOOP + len(names) + len(TIMING_COLUMNS)
    data = rows[:done] if rows is not None else np.zeros((0, width))
    good = np.all(np.isfinite(data), axis=1)
    if not good.all():  # a NaN never reaches a result file (a rig does not send one; be sure)
        data = data[:int(np.argmin(good))]
    res = SimulationResult(
        scenario=sc, t=index[:data.shape[0]] * h, signals=data.copy(),
        status=COMPLETED if reason is None else SAFETY_STOP, event_time=event_time, message=reason,
        wall_time=float(comp[:done].sum()), names=(*LOOP_SIGNALS, *names, *TIMING_COLUMNS),
        controller=label,
        controller_times=tuple(float(x) for x in (getattr(obj, "solve_times", None) or ())),
        controller_fallbacks=int(getattr(obj, "fallbacks", 0) or 0))
    periods = done + skipped
    timing = timing_metrics(late[:done], comp[:done], int(miss[:done].sum()) + skipped, periods, skipped, sc.loop.rate)
    timing["io"] = getattr(io, "name", type(io).__name__)
    timing["safety_reason"] = reason
    return RigRun(res, timing, reason, interrupt, errors)
