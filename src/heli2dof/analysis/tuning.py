"""The stated, reproducible tuning procedures of the PID, LQR and sliding-mode baselines.

**Matched bandwidth** (:func:`matched_pid`, :func:`matched_lqr`; what ``heli2dof compare``
and docs/COMPARISON.md use as ``pid`` and ``lqr``). Per case, at the closed-loop bandwidth
the proposed controller is given in that case, so that neither side gets faster gains:

* the proposed controller's linearised error dynamics near z = 0 have their poles at
  ``-k1`` and ``-k2`` per axis ((38), (45); beta ~ 1 near z = 0), so its bandwidth on
  axis i is ``w_i = max(k1_i, k2_i)`` (15 rad/s in case 1, 60 in case 2, 50 in case 3);
* **PID**: a triple closed-loop pole per axis at ``-w_i`` (``kp = 3 w^2``, ``ki = w^3``,
  ``kd = 3 w``, on the decoupled acceleration-level loop);
* **LQR**: the weights of the training procedure below (their shape), all scaled by one
  factor found by bisection so that the largest |pole| of the linearised closed loop with
  integral action equals ``max_i w_i``;
* **sliding mode** (SMC): a double closed-loop pole per axis at ``-w_i`` inside the boundary
  layer (:func:`smc_gains`).

Nothing is simulated; the gains are computed when a comparison runs, from the scenario's
own k1, k2, so they cannot drift from the procedure.

**Training** (``heli2dof tune``, the gains in the scenarios' ``[pid]``, ``[lqr]`` and
``[smc]`` sections, compared as ``pid_trained``, ``lqr_trained`` and ``smc_trained``):

* **Training scenario** ``train`` (shipped): not one of the compared cases. Reference
  amplitude 0.4, offset 0.2, steepness 1, transitions at 5 s and 15 s, 20 s long,
  starting 0.05 rad off the reference; the same plant, uncertainty, disturbance and
  +-24 V saturation as every case.
* **Cost**: the integral of squared tracking error of both axes (ISE) over the run, plus
  ``1e-6`` times the integral of ``S(u)^2`` (a tie-breaker against needless effort); a
  run that diverges costs ``1e6``.
* **Bandwidth bound**: closed-loop poles no faster than :data:`MAX_BANDWIDTH` = 60 rad/s,
  the largest gain the paper uses (k = 60, case 2). It does not bind: the cost rises above
  the poles found (about 8.2 and 11.1 rad/s for PID, LQR bandwidth about 10 rad/s), and
  the search without it returns the same gains.
* **PID** is parametrised by one triple closed-loop pole per axis (on the decoupled
  acceleration-level loop): ``kp = 3 w^2``, ``ki = w^3``, ``kd = 3 w``, ``w <= 60``.
* **SMC** is parametrised like the PID, by one pole ``w <= 60`` per axis (:func:`smc_gains`):
  a double closed-loop pole at ``-w`` inside the boundary layer, with ``lam = w`` (the sliding
  surface ``s = e' + w e``) and the reaching dynamics ``s' = -(k + eta / phi) s = -w s`` split
  equally between the proportional reaching gain ``k = w / 2`` and the switching term
  ``eta / phi = w / 2``; the switching gain ``eta`` is the bound of the disturbance's
  acceleration (:data:`~heli2dof.model.plant.DISTURBANCE_BOUND` times ``disturbance.scale``),
  the textbook condition that the switching term dominates the disturbance (Slotine and Li,
  Applied Nonlinear Control, 1991, Sec. 7.1), so ``phi = 2 eta / w``.
* **LQR**: ``r = 1`` fixed, ``q_angle``, ``q_rate``, ``q_integral`` searched; a gain whose
  linearised closed loop has a pole faster than 60 rad/s is penalised.
* **Search**: Nelder-Mead (scipy) on the logarithms, from ``w = (6, 6)`` and
  ``q = (100, 1, 100)``, ``xatol = 1e-3``, ``fatol = 1e-7``, at most 400 evaluations.
  Deterministic: the same inputs give the same gains.

A test checks that the shipped trained gains are a local minimum of the same cost.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from ..scenario.config import PID, Scenario
from ..sim.metrics import _trapezoid

MAX_BANDWIDTH = 60.0
#: Convergence tolerance of the search on the cost (Nelder-Mead ``fatol``).
FATOL = 1e-7
PID_START = (6.0, 6.0)
#: The SMC search starts where the PID's does (the same procedure).
SMC_START = PID_START
LQR_START = (100.0, 1.0, 100.0)


def smc_gains(w, sc: Scenario):
    """Sliding-mode gains with a double pole at ``-w`` per axis inside the boundary layer:
    ``lam = w``, ``k = w / 2``, ``eta = DISTURBANCE_BOUND * disturbance.scale``, ``phi = 2 eta / w``
    (``phi = 1`` where ``eta = 0``: the switching term is then absent and phi has no effect)."""
    from ..model.plant import DISTURBANCE_BOUND
    from ..scenario.config import SMC

    w = (float(w[0]), float(w[1]))
    eta = tuple(abs(sc.disturbance.scale) * b for b in DISTURBANCE_BOUND)
    phi = tuple(2.0 * e / wi if e > 0 else 1.0 for e, wi in zip(eta, w))
    return SMC(lam=w, k=(w[0] / 2, w[1] / 2), eta=eta, phi=phi)


def pid_gains(w) -> PID:
    """Triple pole at -w per axis: kp = 3 w^2, ki = w^3, kd = 3 w."""
    w1, w2 = float(w[0]), float(w[1])
    return PID(kp=(3 * w1 ** 2, 3 * w2 ** 2), ki=(w1 ** 3, w2 ** 3), kd=(3 * w1, 3 * w2))


def lqr_bandwidth(sc: Scenario) -> float:
    """Largest |pole| of the linearised closed loop with the scenario's LQR gain."""
    from ..controllers.linear import linearise

    p = sc.plant.nominal.vector()
    return _bandwidth(p, *linearise(p, sc.lqr.theta0), sc.lqr)


def _bandwidth(p, A, B, q) -> float:
    """Largest |pole| of the closed loop with integral action of the linearisation ``(A, B)`` and
    the LQR weights ``q`` (the linearisation does not depend on the weights: computed once)."""
    from ..controllers.linear import lqr_gain

    Aa = np.zeros((6, 6))
    Aa[:4, :4] = A
    Aa[4:, :2] = np.eye(2)
    Ba = np.vstack([B, np.zeros((2, 2))])
    K = lqr_gain(p, q.q_angle, q.q_rate, q.q_integral, q.r, q.theta0, linear=(A, B))
    return float(np.abs(np.linalg.eigvals(Aa - Ba @ K)).max())


def cost(sc: Scenario) -> float:
    """ISE of both axes + 1e-6 * integral of S(u)^2; 1e6 for a run that does not complete."""
    from ..sim.simulate import simulate

    r = simulate(sc)
    if r.status != "completed":
        return 1e6
    t = r.t
    ise = _trapezoid(r["e11"] ** 2 + r["e12"] ** 2, t)
    effort = _trapezoid(r["su1"] ** 2 + r["su2"] ** 2, t)
    return ise + 1e-6 * effort


def with_pid(sc: Scenario, w) -> Scenario:
    """The scenario with the PID law and the gains of poles ``w`` (:func:`pid_gains`)."""
    return replace(sc, controller=replace(sc.controller, law="pid"), pid=pid_gains(w))


def with_smc(sc: Scenario, w) -> Scenario:
    """The scenario with the sliding-mode law and the gains of poles ``w`` (:func:`smc_gains`)."""
    return replace(sc, controller=replace(sc.controller, law="smc"), smc=smc_gains(w, sc))


def with_lqr(sc: Scenario, q) -> Scenario:
    """The scenario with the LQR law and weights ``q = (q_angle, q_rate, q_integral)``."""
    return replace(sc, controller=replace(sc.controller, law="lqr"),
                   lqr=replace(sc.lqr, q_angle=float(q[0]), q_rate=float(q[1]), q_integral=float(q[2])))


def _search(make, start, max_evals: int, log=None):
    from scipy.optimize import minimize

    seen = {"n": 0}

    def f(logg):
        seen["n"] += 1
        try:
            sc = make(np.exp(logg))
            bw = lqr_bandwidth(sc) if sc.controller.law == "lqr" else max(np.exp(logg))
            c = cost(sc) + (1e3 * (bw / MAX_BANDWIDTH - 1.0) ** 2 + 1.0 if bw > MAX_BANDWIDTH else 0.0)
        except (ValueError, FloatingPointError):
            c = 1e6
        if log and seen["n"] % 50 == 0:
            log(f"  {seen['n']} evaluations, cost {c:.6g}")
        return c

    res = minimize(f, np.log(np.asarray(start, float)), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": FATOL, "maxfev": max_evals})
    return np.exp(res.x), float(res.fun), seen["n"]


def tune(train: Scenario | None = None, max_evals: int = 400, log=print) -> dict:
    """Run the procedure; returns the tuned ``PID``, ``LQR`` and ``SMC`` and the costs."""
    from ..scenario import files as scenario

    train = train if train is not None else scenario.load("train")
    log("tuning PID on the training scenario ...")
    w, c_pid, n_pid = _search(lambda g: with_pid(train, g), PID_START, max_evals, log)
    log("tuning LQR on the training scenario ...")
    q, c_lqr, n_lqr = _search(lambda q: with_lqr(train, q), LQR_START, max_evals, log)
    log("tuning SMC on the training scenario ...")
    w_smc, c_smc, n_smc = _search(lambda g: with_smc(train, g), SMC_START, max_evals, log)
    w = np.minimum(np.round(w, 4), MAX_BANDWIDTH)
    w_smc = np.minimum(np.round(w_smc, 4), MAX_BANDWIDTH)
    pid = pid_gains(w)
    lqr = replace(train.lqr, q_angle=round(float(q[0]), 4), q_rate=round(float(q[1]), 4),
                  q_integral=round(float(q[2]), 4))
    return {"pid": pid, "pid_poles": [float(w[0]), float(w[1])], "lqr": lqr,
            "lqr_bandwidth": lqr_bandwidth(with_lqr(train, [lqr.q_angle, lqr.q_rate, lqr.q_integral])),
            "smc": smc_gains(w_smc, train), "smc_poles": [float(w_smc[0]), float(w_smc[1])],
            "pid_cost": c_pid, "lqr_cost": c_lqr, "smc_cost": c_smc,
            "pid_evaluations": n_pid, "lqr_evaluations": n_lqr, "smc_evaluations": n_smc,
            "start_smc_cost": cost(with_smc(train, SMC_START)),
            "start_pid_cost": cost(with_pid(train, PID_START)), "start_lqr_cost": cost(with_lqr(train, LQR_START))}


def is_local_minimum(sc_with_gains: Scenario, which: str, rel: float = 0.1) -> tuple[bool, float, list]:
    """Does scaling any one tuned parameter by ``1 +- rel`` (within the bandwidth bound) not lower the
    cost by more than the search's own convergence tolerance :data:`FATOL`?"""
    base = cost(sc_with_gains)
    worse = []
    if which == "pid":
        g = [math.sqrt(v / 3.0) for v in sc_with_gains.pid.kp]  # the poles w
        make = lambda v: with_pid(sc_with_gains, v)  # noqa: E731
    elif which == "smc":
        g = list(sc_with_gains.smc.lam)  # the poles w
        make = lambda v: with_smc(sc_with_gains, v)  # noqa: E731
    else:
        q = sc_with_gains.lqr
        g = [q.q_angle, q.q_rate, q.q_integral]
        make = lambda v: with_lqr(sc_with_gains, v)  # noqa: E731
    for i in range(len(g)):
        for s in (1 - rel, 1 + rel):
            v = list(g)
            v[i] *= s
            cand = make(v)
            bw = lqr_bandwidth(cand) if which == "lqr" else max(v)
            if bw <= MAX_BANDWIDTH * (1 + 1e-9):  # only admissible neighbours count
                worse.append(cost(cand))
    return all(w >= base - FATOL for w in worse), base, worse


def proposed_bandwidth(sc: Scenario) -> tuple[float, float]:
    """Per-axis bandwidth of the proposed controller: ``max(k1_i, k2_i)``, rad/s."""
    k1, k2 = sc.controller.k1, sc.controller.k2
    return (max(k1[0], k2[0]), max(k1[1], k2[1]))


def matched_pid(sc: Scenario) -> PID:
    """PID with a triple pole at the proposed controller's bandwidth, per axis."""
    return pid_gains(proposed_bandwidth(sc))


def matched_smc(sc: Scenario):
    """Sliding mode with a double pole at the proposed controller's bandwidth, per axis (:func:`smc_gains`)."""
    return smc_gains(proposed_bandwidth(sc), sc)


def matched_lqr(sc: Scenario, rtol: float = 1e-6):
    """The scenario's LQR weights scaled so that the LQR bandwidth equals ``max`` of
    :func:`proposed_bandwidth`; returns the :class:`~heli2dof.scenario.config.LQR` section."""
    return _matched_lqr(max(proposed_bandwidth(sc)), sc.lqr, sc.plant.nominal, rtol)


@lru_cache(maxsize=64)
def _matched_lqr(target: float, q0, nominal, rtol: float):
    """:func:`matched_lqr` on its inputs (hashable, frozen): the many-run comparisons configure the
    same matched LQR once per draw, and the bisection is the same each time."""
    from ..controllers.linear import linearise

    p = nominal.vector()
    A, B = linearise(p, q0.theta0)

    def bw(log_s):
        s = math.exp(log_s)
        return _bandwidth(p, A, B, replace(q0, q_angle=q0.q_angle * s, q_rate=q0.q_rate * s,
                                          q_integral=q0.q_integral * s))

    lo, hi = math.log(1e-8), math.log(1e12)
    if not bw(lo) < target < bw(hi):
        raise ValueError(f"LQR bandwidth {target} rad/s is outside what scaling the weights reaches")
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        if bw(mid) < target:
            lo = mid
        else:
            hi = mid
    s = math.exp(0.5 * (lo + hi))
    return replace(q0, q_angle=q0.q_angle * s, q_rate=q0.q_rate * s, q_integral=q0.q_integral * s)


__all__ = ["matched_pid", "matched_lqr", "matched_smc", "smc_gains", "with_smc", "SMC_START", "proposed_bandwidth", "tune", "cost", "with_pid", "with_lqr", "is_local_minimum", "pid_gains", "lqr_bandwidth",
           "MAX_BANDWIDTH", "PID_START", "LQR_START"]
