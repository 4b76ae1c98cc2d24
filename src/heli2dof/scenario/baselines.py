"""The configuration sections of the rig owners' controllers: ``[pid]``, ``[lqr]``, ``[smc]``, ``[mpc]``.

Sections of :class:`heli2dof.scenario.config.Scenario` (and importable from there), validated on
construction as every section is (:mod:`heli2dof.scenario.coerce`). The proposed controller's
own sections (``[controller]``, ``[observer]``, ``[network]``) are in :mod:`heli2dof.scenario.config`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..model.plant import DISTURBANCE_BOUND
from .coerce import Pair, _check, _finite, _normalise, _positive


@dataclass(frozen=True)
class PID:
    """Per-axis PID of :mod:`heli2dof.controllers.linear` (acceleration units: 1/s^2, 1/s^3, 1/s).

    Defaults: the result of the tuning procedure of :mod:`heli2dof.analysis.tuning` (triple
    poles at 8.2346 and 11.0532 rad/s).
    """

    kp: Pair = (203.42591148000002, 366.51969072)
    ki: Pair = (558.3770035577361, 1350.4051484887682)
    kd: Pair = (24.7038, 33.1596)

    def __post_init__(self) -> None:
        _normalise(self)
        _positive(self, "kp", "kd")
        _finite(self, "ki")
        _check(all(v >= 0 for v in self.ki), "ki", f"must be >= 0, got {self.ki!r}")


@dataclass(frozen=True)
class LQR:
    """LQR with integral action of :mod:`heli2dof.controllers.linear`: weights and operating point.

    Defaults: the result of the tuning procedure of :mod:`heli2dof.analysis.tuning`.
    """

    q_angle: float = 578.4201
    q_rate: float = 0.9897
    q_integral: float = 47993609.9646
    r: float = 1.0
    theta0: float = 0.0

    def __post_init__(self) -> None:
        _normalise(self)
        _positive(self, "q_angle", "q_rate", "q_integral", "r")
        _finite(self, "theta0")


#: The MPC's solution methods (``mpc.method``).
MPC_METHODS = ("ipopt", "rti")


@dataclass(frozen=True)
class SMC:
    """Sliding-mode control on the nominal model (:mod:`heli2dof.controllers.linear`, law ``smc``):
    per axis ``lam`` (1/s, the sliding surface s = e' + lam e), ``k`` (1/s, the proportional
    reaching gain), ``eta`` (rad/s^2, the switching gain) and ``phi`` (rad/s, the boundary layer).

    Defaults: the result of the tuning procedure of :mod:`heli2dof.analysis.tuning`
    (``heli2dof tune``; double poles at 22.1924 and 29.8695 rad/s, switching gain the disturbance bound).
    """

    lam: Pair = (22.1924, 29.8695)
    k: Pair = (11.0962, 14.93475)
    eta: Pair = DISTURBANCE_BOUND
    phi: Pair = (0.01802418846091455, 0.020087380103450007)

    def __post_init__(self) -> None:
        _normalise(self)
        _positive(self, "lam", "k", "phi")
        _finite(self, "eta")
        _check(all(v >= 0 for v in self.eta), "eta", f"must be >= 0, got {self.eta!r}")


@dataclass(frozen=True)
class MPC:
    """The preview controller ``controller.law = "mpc"`` (:mod:`heli2dof.controllers.mpc`).

    ``rate`` Hz (a divisor of ``loop.rate``); prediction ``horizon`` s in nodes of ``step`` s;
    weights on the tracking error, the velocity error, the input (relative to the limit) and
    the constraint's slack (L1 per node, L-infinity over the horizon); ``gain_margin``: the
    fraction of input authority the plan gives up (robust tightening; the default 0.2 is the
    size of the default uncertainty's input-gain error, 18 %, rounded up: a stated bound,
    not a fit); IPOPT's ``max_iter`` and ``tol``. ``method``: ``"ipopt"`` (the NLP solved to
    convergence at every sample) or ``"rti"`` (real-time iteration: one Gauss-Newton SQP step
    per sample on a condensed QP solved by DAQP, :mod:`heli2dof.controllers.mpc_rti`; its
    first solve iterates up to ``max_iter`` steps).
    """

    method: str = "ipopt"
    rate: float = 50.0
    horizon: float = 1.2
    step: float = 0.04
    w_error: float = 1000.0
    w_rate: float = 1.0
    w_input: float = 0.01
    w_slack: float = 1.0e4
    w_slack_max: float = 1.0e5
    gain_margin: float = 0.2
    max_iter: int = 50
    tol: float = 1e-6

    def __post_init__(self) -> None:
        _normalise(self)
        _check(self.method in MPC_METHODS, "method",
               f"must be one of {', '.join(repr(x) for x in MPC_METHODS)}, got {self.method!r}")
        _positive(self, "rate", "horizon", "step", "tol")
        for name in ("w_error", "w_rate", "w_input", "w_slack", "w_slack_max"):
            v = getattr(self, name)
            _check(math.isfinite(v) and v >= 0, name, f"must be finite and >= 0, got {v!r}")
        _check(math.isfinite(self.gain_margin) and 0.0 <= self.gain_margin < 1.0, "gain_margin",
               f"must be in [0, 1), got {self.gain_margin!r}")
        _check(self.horizon >= self.step - 1e-12, "horizon",
               f"must be at least one step ({self.step:g} s), got {self.horizon!r}",
               {"step": f"must be at most the horizon ({self.horizon:g} s), got {self.step!r}"})
        _check(isinstance(self.max_iter, int) and not isinstance(self.max_iter, bool) and self.max_iter >= 1,
               "max_iter", f"must be an integer >= 1, got {self.max_iter!r}")
