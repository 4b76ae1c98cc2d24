"""The closed-loop simulator: one entry point, :func:`simulate`.

It integrates the whole closed loop (plant, observer, filter, weights) with fixed-step
RK4 in the compiled kernel :func:`heli2dof.closed_loop.integrate`, in chunks so that a
progress callback can report between them, and returns a :class:`SimulationResult`.

* An initial state outside the barrier's domain is refused before the run
  (:class:`InfeasibleInitialCondition`, naming axis, value and bounds).
* Leaving the domain stops the run with status ``constraint_violated`` (time, axis and
  amount kept on the result); a non-finite state stops it with ``diverged``. The
  signals recorded before the event are kept, and they contain no NaN.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .closed_loop import (
    EV_DIVERGED, EV_OK, EV_VIOLATED_PITCH, EV_VIOLATED_YAW, N_OUT, O_ALPHA1, O_ALPHA2,
    O_OMEGA, O_QF1, O_QF2, O_QG1, O_QG2, OUTPUT_NAMES, Y_ALPHA_M, Y_VARRHO, Y_W,
    evaluate, integrate,
)
from .config import Scenario

AXES = ("pitch", "yaw")
STATUSES = ("ok", "constraint_violated", "diverged")


class InfeasibleInitialCondition(ValueError):
    """The initial tracking error lies outside the barrier's domain at t = 0."""


@dataclass(frozen=True)
class SimulationResult:
    """Recorded signals of one run and how it ended.

    Attributes
    ----------
    scenario : Scenario
        The configuration that produced it.
    signals : numpy.ndarray
        Shape ``(n_samples, len(names))``; columns named by :attr:`names`; the first
        column of :meth:`time` is ``t``.
    status : str
        ``"ok"``, ``"constraint_violated"`` or ``"diverged"``.
    event_time : float or None
        Time of the violation or divergence.
    violation_axis : str or None
        ``"pitch"`` or ``"yaw"`` for a violation.
    violation_amount : float or None
        By how much ``theta = omega z`` left ``(-Q_g, Q_f)``, rad.
    wall_time : float
        Seconds spent integrating.
    """

    scenario: Scenario
    t: np.ndarray
    signals: np.ndarray
    status: str
    event_time: float | None = None
    violation_axis: str | None = None
    violation_amount: float | None = None
    wall_time: float = 0.0

    names = OUTPUT_NAMES

    def __getitem__(self, name: str) -> np.ndarray:
        """A signal by name (``"t"``, ``"theta"``, ``"e11"``, ``"u1"``, ..., ``"EF1"``, ``"EG2"``)."""
        if name == "t":
            return self.t
        if name in ("EF1", "EF2"):
            return self[f"Qf{name[-1]}"] + self.scenario.constraint.state_margin
        if name in ("EG1", "EG2"):
            return -self[f"Qg{name[-1]}"] - self.scenario.constraint.state_margin
        try:
            return self.signals[:, OUTPUT_NAMES.index(name)]
        except ValueError:
            raise KeyError(f"no signal {name!r}; known: t, {', '.join(OUTPUT_NAMES)}, EF1, EF2, EG1, EG2") from None

    @property
    def end_time(self) -> float:
        """Time of the last recorded sample."""
        return float(self.t[-1]) if self.t.size else 0.0

    @property
    def columns(self) -> tuple[str, ...]:
        return ("t", *OUTPUT_NAMES, "EF1", "EF2", "EG1", "EG2")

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
        """Figure laid out like Fig. 3-5 of the paper; see :func:`heli2dof.plots.plot_run`."""
        from .plots import plot_run

        return plot_run(self, path=path, **kwargs)


def initial_state(scenario: Scenario, args: tuple | None = None) -> np.ndarray:
    """The full closed-loop state at t = 0 (plant, varrho, alpha_M, W_hat).

    ``varrho(0) = D_hat0 - M_D x2(0)`` so that ``D_hat(0) = D_hat0`` (NOTES 1.4), and
    ``alpha_M(0) = alpha(0)`` (40); for PID and LQR these slots hold the error integrators,
    which start at 0. Raises :class:`InfeasibleInitialCondition` when the
    initial error is outside the barrier's domain. ``args`` are the scenario's
    :meth:`~heli2dof.config.Scenario.kernel_arguments`, if already computed.
    """
    args = scenario.kernel_arguments() if args is None else args
    nodes = scenario.network.nodes
    y = np.zeros(Y_W + 2 * nodes)
    y[0:2] = scenario.initial.x1
    y[2:4] = scenario.initial.x2
    md = np.asarray(scenario.observer.M_D)
    y[Y_VARRHO:Y_VARRHO + 2] = np.asarray(scenario.observer.D_hat0) - md * y[2:4]
    y[Y_W:] = scenario.network.W0
    ev, _, out = evaluate(0.0, y, *args)
    if ev in (EV_VIOLATED_PITCH, EV_VIOLATED_YAW):
        axis = ev - EV_VIOLATED_PITCH
        z = out[OUTPUT_NAMES.index("e11") + axis]
        qf, qg = out[(O_QF1, O_QF2)[axis]], out[(O_QG1, O_QG2)[axis]]
        om = out[O_OMEGA]
        if scenario.controller.barrier == "atvblf":
            where = f"the ATVBLF bounds are active from t = 0: z1 must lie in (-Q_g(0), Q_f(0)) = ({-qg:.6g}, {qf:.6g})"
        else:
            where = (f"omega(0) z1 = {om * z:.6g} must lie in (-Q_g(0), Q_f(0)) = ({-qg:.6g}, {qf:.6g}); "
                     "change initial.x1, constraint.T_x or the bounds")
        raise InfeasibleInitialCondition(
            f"initial {AXES[axis]} error z1 = {z:.6g} rad (x1 = {y[axis]:.6g}) is outside the barrier's domain: {where}")
    if scenario.controller.law == "backstepping":
        y[Y_ALPHA_M] = out[O_ALPHA1]
        y[Y_ALPHA_M + 1] = out[O_ALPHA2]
    else:  # PID / LQR: y[4:6] are the error integrators, starting at 0
        y[Y_VARRHO:Y_W] = 0.0
    return y


def simulate(scenario: Scenario, *, progress: Callable[[float, float], None] | None = None,
             chunk_seconds: float = 1.0) -> SimulationResult:
    """Simulate the closed loop of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        Complete configuration.
    progress : callable, optional
        Called as ``progress(t, duration)`` after each chunk of simulated time.
    chunk_seconds : float
        Simulated time per compiled call between progress reports.

    Returns
    -------
    SimulationResult
    """
    from .limits import check_simulation_request  # argument kinds and resource limits, before any work

    scenario = check_simulation_request(scenario, progress=progress, chunk_seconds=chunk_seconds)
    args = scenario.kernel_arguments()
    y = initial_state(scenario, args)
    n_total = scenario.n_steps
    k = scenario.record_every
    dt = scenario.dt
    rec = np.zeros((n_total // k + 1, N_OUT))
    chunk = max(1, int(round(chunk_seconds / dt)))
    event, step, amount = EV_OK, n_total, 0.0
    start = _time.perf_counter()
    i = 0
    while True:
        stop = min(i + chunk, n_total)
        event, step, amount = integrate(y, i, stop, n_total, dt, k, rec, *args)
        if progress is not None:
            progress(min(step, n_total) * dt, scenario.duration)
        if event != EV_OK or stop == n_total:
            break
        i = stop
    wall = _time.perf_counter() - start
    if event == EV_OK:
        n_rows = n_total // k + 1
    else:
        n_rows = (step - 1) // k + 1 if step > 0 else 0
    signals = rec[:n_rows].copy()
    t = np.arange(n_rows) * (k * dt)
    status = {EV_OK: "ok", EV_VIOLATED_PITCH: "constraint_violated", EV_VIOLATED_YAW: "constraint_violated",
              EV_DIVERGED: "diverged"}[event]
    result = SimulationResult(
        scenario=scenario, t=t, signals=signals, status=status,
        event_time=None if event == EV_OK else step * dt,
        violation_axis=AXES[event - EV_VIOLATED_PITCH] if event in (EV_VIOLATED_PITCH, EV_VIOLATED_YAW) else None,
        violation_amount=float(amount) if event in (EV_VIOLATED_PITCH, EV_VIOLATED_YAW) else None,
        wall_time=wall,
    )
    assert np.all(np.isfinite(signals)), "internal error: a non-finite value reached the recorded signals"
    return result


def closed_loop_rhs(scenario: Scenario):
    """``f(t, y)`` of the closed loop for use with ``scipy.integrate.solve_ivp``.

    Raises ``FloatingPointError`` where the state leaves the barrier's domain.
    """
    args = scenario.kernel_arguments()

    def f(t, y):
        ev, dy, _ = evaluate(float(t), np.ascontiguousarray(y, dtype=np.float64), *args)
        if ev != EV_OK:
            raise FloatingPointError(f"closed loop left the barrier's domain at t = {t}")
        return dy

    return f


def output_at(scenario: Scenario, t: float, y: np.ndarray) -> dict[str, float]:
    """The recorded signals at one point ``(t, y)``, by name."""
    _, _, out = evaluate(float(t), np.ascontiguousarray(y, dtype=np.float64), *scenario.kernel_arguments())
    return dict(zip(OUTPUT_NAMES, out.tolist()))


__all__ = ["simulate", "SimulationResult", "InfeasibleInitialCondition", "initial_state",
           "closed_loop_rhs", "output_at"]
