"""A scenario composed into the arrays of the compiled loop, and the loop's state at t = 0.

Shared by the whole-run driver (:mod:`heli2dof.sim.simulate`), the period-at-a-time one
(:mod:`heli2dof.sim.stepper`) and the digital twin (:mod:`heli2dof.rig.twin`): the plant with
its actuator, the sensor, the reference, the constraint and the controller named by
``controller.law`` in :data:`heli2dof.controllers.registry.LAWS`, each as the vector its
kernels read (layouts in :mod:`heli2dof.layout`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..components import actuator as _actuator
from ..components import sensor as _sensor
from ..controllers.base import ControllerSpec
from ..controllers.registry import LAWS
from ..errors import BarrierDomainError, InfeasibleInitialCondition, RequestError
from ..layout import (
    AXES, M_AP, M_CON, M_ENV, M_PLANT, M_REF, N_MODEL, ENV_DIST_PHASE, ENV_DIST_SCALE, ENV_DZ1, ENV_DZ2, ENV_PITCH_MAX, ENV_PITCH_MIN, ENV_THRUST,
    ENV_THRUST_GAIN, ENV_UMAX1, ENV_UMAX2, ENV_UMIN1, ENV_UMIN2, ENV_YAW_MAX, ENV_YAW_MIN, LOOP_SIGNALS, N_CTX,
    N_ENV_PARAMS, N_LOOP, N_PLANT_STATE, O_E11, O_E12, O_OMEGA, O_QF1, O_QF2, O_QG1, O_QG2, S_OWN, S_U1, S_U2,
    XP_LAG, XP_X1, XP_X2,
)
from ..model.thrust import THRUST_MODES
from ..scenario.config import Scenario
from .observation import observe


@dataclass(frozen=True)
class ComposedLoop:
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
        """The number of the controller's own signals (its spec's ``signals``), recorded after the loop's."""
        return len(self.spec.signals)

    @property
    def model(self) -> tuple:
        """The run's fixed vectors as the loop's entry points take them (``M_*`` of :mod:`heli2dof.layout`)."""
        model = [None] * N_MODEL
        model[M_PLANT], model[M_ENV], model[M_AP], model[M_REF], model[M_CON] = (
            self.plant_true, self.env, self.ap, self.ref, self.con)
        return tuple(model)

    def context(self, t: float, xp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(ctx, row)`` at ``(t, xp)`` with the true state as the measurement."""
        ctx = np.zeros(N_CTX)
        row = np.zeros(N_LOOP + self.n_sig)
        observe(float(t), np.ascontiguousarray(xp[:N_PLANT_STATE], dtype=np.float64), self.ref, self.con, self.env,
                row, ctx)
        return ctx, row


def require_scenario(scenario) -> None:
    """:class:`~heli2dof.errors.RequestError` unless ``scenario`` is a :class:`Scenario`."""
    if not isinstance(scenario, Scenario):
        raise RequestError(f"expected a heli2dof.Scenario (see heli2dof.load_scenario), got {type(scenario).__name__}")


def environment(sc: Scenario) -> np.ndarray:
    """The vector ``env`` (``ENV_*``) of a scenario."""
    pl = sc.plant
    env = np.zeros(N_ENV_PARAMS)
    env[[ENV_UMIN1, ENV_UMIN2]] = pl.u_min
    env[[ENV_UMAX1, ENV_UMAX2]] = pl.u_max
    env[ENV_DIST_SCALE] = sc.disturbance.scale
    env[ENV_DIST_PHASE] = sc.disturbance.phase
    env[ENV_THRUST] = float(THRUST_MODES.index(pl.thrust))
    env[ENV_THRUST_GAIN] = pl.thrust_gain
    env[[ENV_DZ1, ENV_DZ2]] = pl.dead_zone
    env[[ENV_PITCH_MIN, ENV_PITCH_MAX]] = pl.pitch_range
    env[[ENV_YAW_MIN, ENV_YAW_MAX]] = pl.yaw_range
    return env


def compose(scenario: Scenario) -> ComposedLoop:
    """The components of ``scenario`` as the arrays of the compiled loop."""
    require_scenario(scenario)
    sc = scenario
    spec = LAWS[sc.controller.law]
    h = 1.0 / sc.loop.rate if sc.loop.mode == "sampled" else sc.dt
    return ComposedLoop(scenario=sc, spec=spec, p=np.ascontiguousarray(spec.parameters(sc), dtype=np.float64),
                        work=np.zeros(max(1, spec.work_size(sc))), plant_true=sc.plant.true.vector(),
                        env=environment(sc), ap=_actuator.parameters(sc.actuator), ref=sc.reference.vector(),
                        con=sc.constraint.vector(), sp=_sensor.parameters(sc.sensor, h),
                        names=(*LOOP_SIGNALS, *spec.signals))


def _infeasible(loop: ComposedLoop, axis: int, row: np.ndarray, x1) -> InfeasibleInitialCondition:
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


def initial_plant(sc: Scenario) -> np.ndarray:
    """The plant component's state ``xp`` at t = 0 (``initial.x1``, ``initial.x2``; the lag at 0)."""
    xp = np.zeros(N_PLANT_STATE)
    xp[XP_X1] = sc.initial.x1
    xp[XP_X2] = sc.initial.x2
    return xp


def start_controller(loop: ComposedLoop, xp: np.ndarray, ctx0: np.ndarray, row0: np.ndarray) -> np.ndarray:
    """The controller's initial state, and the actuator lag (in ``xp``) started at the first
    applied command. :class:`InfeasibleInitialCondition` when the law cannot act at t = 0."""
    sc = loop.scenario
    try:
        xc = np.ascontiguousarray(loop.spec.initial_state(sc, ctx0, loop.p), dtype=np.float64)
    except BarrierDomainError as exc:
        raise _infeasible(loop, AXES.index(exc.axis), row0, sc.initial.x1) from None
    if any(tc > 0 for tc in sc.actuator.time_constant):
        sig = np.zeros(S_OWN + loop.n_sig)
        loop.spec.law(ctx0, loop.p, xc.copy(), np.zeros_like(xc), sig, loop.work)
        xp[XP_LAG] = _actuator.first_applied(sc, float(sig[S_U1]), float(sig[S_U2]))
    return xc


def initial_state(scenario: Scenario, loop: ComposedLoop | None = None) -> np.ndarray:
    """The continuous loop's state at t = 0, ``y = [xp, xc]`` (plant with actuator, controller).

    Raises :class:`InfeasibleInitialCondition` when the initial error is outside the
    controller's barrier domain.
    """
    loop = compose(scenario) if loop is None else loop
    xp = initial_plant(scenario)
    ctx0, row0 = loop.context(0.0, xp)
    xc = start_controller(loop, xp, ctx0, row0)
    return np.concatenate([xp, xc])


def as_sampled(scenario: Scenario) -> Scenario:
    """The scenario in the sampled loop (unchanged if it is already)."""
    if scenario.loop.mode == "sampled":
        return scenario
    from ..scenario.files import override

    return override(scenario, {"loop.mode": "sampled"})
