"""Safety metrics over a set of runs, as safe-control-gym reports them for every controller.

The definitions follow safe-control-gym's ``MetricExtractor``
(``safe_control_gym/experiments/base_experiment.py``), with one stated difference in the
failure rate; they are the only definitions of these metrics in heli2dof (every table that
shows them calls these functions):

* **failure rate**: the share of runs that *failed*: a run fails when it violated the
  constraint (:func:`violated`: its ``worst_violation``, the largest amount by which the true
  error ``z1`` left ``(-Q_g, Q_f)`` at any plant step of the constrained period ``[T_x, T_y)``
  (:mod:`heli2dof.analysis.metrics`), is above zero on either axis) **or** it stopped before its
  duration (:func:`stopped`: any ``status`` but ``completed``: out of the rig's range, diverged,
  a singular barrier, a safety stop). safe-control-gym counts ``any(constraint_violation)`` per
  episode, its constraint active over the whole episode; here the constraint is judged on
  ``[T_x, T_y)`` only, so a run that stops before ``T_x`` (or inside it, before its first
  violation) would read as safe although it never got there. A stopped run is a failure, as in
  every success rate of the reports (and as an episode that safe-control-gym ends at a
  violation is one); :func:`stopped_count` says how many of the failures were stops;
* **violating samples per run**: the mean (and standard deviation, population) over runs of
  ``violation_steps`` (there: the per-episode sum of violation flags);
* **RMSE**: per run the root-mean-square tracking error ``rmse`` (per axis), averaged over
  runs (there: ``sqrt(mean(mse))`` per episode, then the mean); a stopped run's is over its
  samples before the stop;
* **worst-case RMSE**: the mean of the worst half of the runs' RMSEs (there:
  ``compute_cvar(rmse, 0.5, lower_range=False)``, the largest ``int(0.5 N)`` values); with
  fewer than two runs there is no worst half (safe-control-gym raises) and it is None.

Each function takes the metrics dictionaries of :func:`heli2dof.analysis.metrics.compute`
(one per run; only ``status``, ``worst_violation``, ``violation_steps`` and ``rmse`` are read).
"""

from __future__ import annotations

import numpy as np

#: The share of runs whose RMSEs the worst-case RMSE averages (safe-control-gym's 0.5).
WORST_CASE_SHARE = 0.5


def _runs(metrics) -> list:
    runs = list(metrics)
    if not runs:
        raise ValueError("safety metrics need at least one run")
    return runs


def violated(m: dict) -> bool:
    """Did this run leave the constraint at any plant step, on either axis?"""
    wv = m["worst_violation"]
    return wv is not None and any(v > 0.0 for v in wv)  # NaN > 0 is False: no step in [T_x, T_y)


def stopped(m: dict) -> bool:
    """Did this run stop before its duration (any status but ``completed``)?"""
    return m["status"] != "completed"


def failed(m: dict) -> bool:
    """The failure of the failure rate: the run violated the constraint or stopped early."""
    return violated(m) or stopped(m)


def failure_rate(metrics) -> float:
    """The share of runs that failed (:func:`failed`: a violation or a stop), in [0, 1]."""
    runs = _runs(metrics)
    return sum(failed(m) for m in runs) / len(runs)


def stopped_count(metrics) -> int:
    """How many of the runs stopped before their duration (each one a failure)."""
    return sum(stopped(m) for m in _runs(metrics))


def violation_steps_per_run(metrics) -> tuple[float, float]:
    """Mean and (population) standard deviation over runs of the violating steps per run."""
    v = np.array([m["violation_steps"] for m in _runs(metrics)], dtype=float)
    return float(v.mean()), float(v.std())


def mean_rmse(metrics) -> list[float]:
    """Per axis [pitch, yaw], the runs' RMSE averaged over runs, rad."""
    r = np.array([m["rmse"] for m in _runs(metrics)], dtype=float)
    return [float(x) for x in r.mean(axis=0)]


def worst_case_rmse(metrics, share: float = WORST_CASE_SHARE) -> list[float] | None:
    """Per axis, the mean of the largest ``int(share * N)`` run RMSEs (the conditional value at
    risk of safe-control-gym's ``worst_case_rmse_at_0.5``); None when that is no run at all."""
    r = np.array([m["rmse"] for m in _runs(metrics)], dtype=float)
    k = int(share * r.shape[0])
    if k < 1:
        return None
    return [float(x) for x in np.sort(r, axis=0)[-k:].mean(axis=0)]


def safety_summary(metrics) -> dict:
    """All of the above for one controller's runs: ``runs``, ``stopped``, ``failure_rate``,
    ``violation_steps_mean``, ``violation_steps_std``, ``rmse_mean``, ``worst_case_rmse``."""
    runs = _runs(metrics)
    vm, vs = violation_steps_per_run(runs)
    return {"runs": len(runs), "stopped": stopped_count(runs), "failure_rate": failure_rate(runs),
            "violation_steps_mean": vm,
            "violation_steps_std": vs, "rmse_mean": mean_rmse(runs), "worst_case_rmse": worst_case_rmse(runs)}
