"""What every controller is to the loop: one compiled law with a fixed signature, and a spec.

A controller component owns its state ``xc``, its parameter vector ``p`` and its recorded
signals; the loop (:mod:`heli2dof.sim.loop`) owns the plant, the sensor and the clock. The
two meet in one call, the same in both loop modes::

    event = law(ctx, p, xc, dxc, sig, work)

``ctx``
    What the controller may know at time ``t`` (read only): the measured state, the
    reference x_d and its derivatives, the constraint omega, Q_f, Q_g and their rates,
    and the saturation limits; indices ``C_*`` of :mod:`heli2dof.layout`. In the continuous loop the
    "measurement" is the true state at every RK4 stage; in the sampled loop it is the
    sensor's output at the sampling instant.
``p``
    The controller's parameters (gains, nominal plant, network), built once per run by
    its spec's ``parameters(scenario)``.
``xc``, ``dxc``
    Its state and the state's time derivative, which the law writes. The continuous loop
    integrates ``dxc`` with the plant by RK4; the sampled loop advances ``xc`` once per
    control period by forward Euler, ``xc += h dxc`` (how a fixed-step discrete
    controller on a rig is coded), from the sampled measurement.
``sig``
    Outputs (``S_*``): the commanded voltages u (before saturation), the amount by which
    a barrier's domain was left when the law returns a violation, and from ``S_OWN`` the
    controller's own recorded signals (named by the spec).
``work``
    Scratch of the spec's ``work_size``.

The return value is ``EV_OK``; ``EV_VIOLATED_PITCH``/``EV_VIOLATED_YAW`` when a barrier law
is asked to act outside its barrier's domain (it cannot: its barrier is infinite there),
which stops the run (status ``barrier_singular``: the barrier became singular, which is not
by itself a violation of the output constraint). Laws without a barrier never return one.

Laws are passed to the loop as numba first-class functions with the explicit signature
:data:`LAW_SIGNATURE`: the loop kernels then compile once and come from numba's on-disk
cache in every new process (a dispatcher argument or a closure would recompile), at the
cost of one indirect call (~10 ns) per evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from numba import types

#: numba signature of every control law.
LAW_SIGNATURE = types.int64(types.float64[::1], types.float64[::1], types.float64[::1], types.float64[::1],
                            types.float64[::1], types.float64[::1])

# The layouts of ctx (C_*) and sig (S_*) live in heli2dof.layout; re-exported here.
from ..layout import (  # noqa: F401
    C_OMEGA, C_OMEGA_DOT, C_PSI, C_PSI_DOT, C_QF1, C_QF1_DOT, C_QF2, C_QF2_DOT, C_QG1, C_QG1_DOT, C_QG2, C_QG2_DOT,
    C_RECORD, C_T, C_THETA, C_THETA_DOT, C_UMAX1, C_UMAX2, C_UMIN1, C_UMIN2, C_XD1, C_XD2, C_XD_DDOT1, C_XD_DDOT2,
    C_XD_DOT1, C_XD_DOT2, N_CTX, S_AMOUNT, S_OWN, S_U1, S_U2,
)

# Event codes (shared with the loop). EV_VIOLATED_*: the law's barrier domain was left (the
# barrier became singular; the names are kept for the compiled laws that return them).
EV_OK, EV_VIOLATED_PITCH, EV_VIOLATED_YAW, EV_DIVERGED = 0, 1, 2, 3
#: A controller outside the compiled code raised or returned an invalid command.
EV_CONTROLLER_ERROR = 4
#: The plant's pitch / yaw angle left the rig's physical range (``plant.pitch_range``,
#: ``plant.yaw_range``): the loop stops there, whatever the controller.
EV_RANGE_PITCH, EV_RANGE_YAW = 5, 6


@dataclass(frozen=True)
class ControllerSpec:
    """A controller component as the loop and the registry see it.

    Attributes
    ----------
    law : numba function
        The compiled law with :data:`LAW_SIGNATURE`.
    signals : tuple of str
        Names of ``sig[S_OWN:]``, recorded in trajectory.csv.
    parameters : callable
        ``parameters(scenario) -> float64 array``: the vector ``p``.
    n_states : callable
        ``n_states(scenario) -> int``.
    initial_state : callable
        ``initial_state(scenario, ctx0, p) -> float64 array``: ``xc(0)`` given the
        context at t = 0 (some states start at a value of the law, e.g. alpha_M(0) = alpha(0)).
    work_size : callable
        ``work_size(scenario) -> int``.
    barrier : callable
        ``barrier(scenario) -> bool``: does the law stop at a barrier?
    python : callable or None
        For a controller that is not a compiled law (the MPC): its Python factory
        (:mod:`heli2dof.controllers.user`), run in the sampled loop; ``law`` is then unused.
    """

    name: str
    law: object
    signals: tuple[str, ...]
    parameters: Callable
    n_states: Callable
    initial_state: Callable
    work_size: Callable
    barrier: Callable
    python: object = None
