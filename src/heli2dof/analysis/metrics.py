"""Run metrics: tracking errors, constraint events, saturation and control effort.

All metrics are computed from the recorded samples of a :class:`SimulationResult`
(every ``record_every``-th step) over the part of the run that was simulated; a run
that stopped early is measured up to its last valid sample. Errors are the tracking
errors ``z1 = x1 - x_d`` (the paper's ``e11``, ``e12`` in the figures). Values are
per axis ``[pitch, yaw]``; a metric that does not apply is ``None`` (``null`` in JSON),
never NaN.
"""

from __future__ import annotations

import math

import numpy as np

from ..sim.simulate import SimulationResult

#: Window length of ``final_max_abs_error``, s.
FINAL_WINDOW = 5.0
#: Band of the error settling time: |e1| stays below it from the settling time on, rad.
SETTLING_BAND = 0.01
#: Start of the "steady" window of ``iae_steady``, after the start-up transient, s.
STEADY_FROM = 5.0


def _pair(a, b) -> list[float]:
    return [float(a), float(b)]


def _integral(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.trapezoid(y, t)) if t.size > 1 else 0.0


def compute(result: SimulationResult) -> dict:
    """The metrics of one run as a JSON-ready dictionary.

    Keys: ``scenario``, ``status``, ``message`` (what a Python controller did wrong, for
    ``controller_error``), ``controller`` (the Python controller, None for a built-in law), ``end_time``, ``first_violation_time``,
    ``violation_axis``, ``violation_amount``, ``diverged_time``, ``max_abs_error``,
    ``max_abs_error_constrained`` (over ``[T_x, T_y)``, ``None`` when that window is
    empty or not reached), ``rmse``, ``final_max_abs_error`` (last 5 s simulated),
    ``saturation_fraction`` (share of samples with the commanded input beyond a bound),
    ``max_abs_u`` (commanded), ``control_energy`` (integral of ``S(u)^2``, V^2 s),
    ``iae``, ``ise``, ``itae`` (integrals of ``|e|``, ``e^2``, ``t |e|``), ``iae_steady`` (IAE
    from 5 s on, after the start-up transient; ``None`` if the run ends before), ``settling_time``
    (from when on ``|e1| < 0.01`` rad; ``None`` if never, or the run stopped),
    ``worst_violation`` (the largest amount by which ``omega z1`` left ``(-Q_g, Q_f)`` at any
    plant step, rad, 0 if never: whatever the controller, the scenario's constraint),
    ``violation_steps`` (steps outside the scenario's constraint, estimated from the
    recorded samples, plus the one that ends a run), ``total_variation_u`` (sum of
    ``|S(u)|`` changes between samples, V: chattering), ``error_total_variation`` (rad:
    oscillation of e1), ``wall_time``.
    """
    sc = result.scenario
    t = result.t
    e1, e2 = result["e11"], result["e12"]
    u1, u2 = result["u1"], result["u2"]
    lo, hi = sc.plant.u_min, sc.plant.u_max
    tx, ty = sc.constraint.T_x, sc.constraint.T_y
    window = (t >= tx) & (t < ty)
    final = t >= t[-1] - FINAL_WINDOW if t.size else t.astype(bool)

    outside = (result["margin1"] <= 0) | (result["margin2"] <= 0)
    steady = t >= STEADY_FROM

    def maxabs(v, mask=None):
        v = v if mask is None else v[mask]
        return float(np.abs(v).max()) if v.size else None

    out = {
        "scenario": sc.name,
        "status": result.status,
        "message": result.message,
        "controller": result.controller,
        "end_time": result.end_time,
        "duration": sc.duration,
        "first_violation_time": result.event_time if result.status == "constraint_violated" else None,
        "violation_axis": result.violation_axis,
        "violation_amount": result.violation_amount,
        "diverged_time": result.event_time if result.status == "diverged" else None,
        "max_abs_error": _pair(maxabs(e1), maxabs(e2)),
        "max_abs_error_constrained": (_pair(maxabs(e1, window), maxabs(e2, window)) if window.any() else None),
        "rmse": _pair(math.sqrt(np.mean(e1 ** 2)), math.sqrt(np.mean(e2 ** 2))),
        "final_max_abs_error": _pair(maxabs(e1, final), maxabs(e2, final)),
        "saturation_fraction": _pair(np.mean((u1 > hi[0]) | (u1 < lo[0])), np.mean((u2 > hi[1]) | (u2 < lo[1]))),
        "max_abs_u": _pair(maxabs(u1), maxabs(u2)),
        "control_energy": _pair(_integral(result["su1"] ** 2, t), _integral(result["su2"] ** 2, t)),
        "iae": _pair(_integral(np.abs(e1), t), _integral(np.abs(e2), t)),
        "ise": _pair(_integral(e1 ** 2, t), _integral(e2 ** 2, t)),
        "itae": _pair(_integral(t * np.abs(e1), t), _integral(t * np.abs(e2), t)),
        "iae_steady": (_pair(_integral(np.abs(e1[steady]), t[steady]), _integral(np.abs(e2[steady]), t[steady]))
                       if steady.sum() > 1 else None),
        "settling_time": [_settling(e, t, result.status) for e in (e1, e2)],
        "worst_violation": _pair(*result.worst_violation),
        "violation_steps": int(outside.sum()) * sc.record_every + (1 if result.status == "constraint_violated" else 0),
        "total_variation_u": _pair(np.abs(np.diff(result["su1"])).sum(), np.abs(np.diff(result["su2"])).sum()),
        "error_total_variation": _pair(np.abs(np.diff(e1)).sum(), np.abs(np.diff(e2)).sum()),
        "wall_time": result.wall_time,
    }
    if out["first_violation_time"] is None and outside.any():  # controllers without a barrier keep running
        k = int(np.argmax(outside))
        out["first_violation_time"] = float(t[k])
        out["violation_axis"] = "pitch" if result["margin1"][k] <= 0 else "yaw"
    _assert_no_nan(out)
    return out


def _settling(e: np.ndarray, t: np.ndarray, status: str) -> float | None:
    """Time from which |e| stays below SETTLING_BAND to the end of a completed run."""
    if status != "ok" or not t.size:
        return None
    above = np.flatnonzero(np.abs(e) >= SETTLING_BAND)
    if above.size == 0:
        return 0.0
    if above[-1] == t.size - 1:
        return None
    return float(t[above[-1] + 1])


def _assert_no_nan(obj, key="metrics") -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _assert_no_nan(v, f"{key}.{k}")
    elif isinstance(obj, list):
        for v in obj:
            _assert_no_nan(v, key)
    elif isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"internal error: {key} is {obj}; metrics must be finite or None")
