"""The reproduction study: which of the paper's claims hold, under which conditions, and why.

Section IV claims, for each case: (C1) the outputs respect the constraints during the
prescribed period; (C2) the errors stay bounded; (C3) they converge near zero; (C4) the
transitions between unconstrained and constrained phases are smooth; (C5) all of this
"even when subjected to saturation". :func:`claims` turns a run into a verdict per claim
by the rules of :mod:`heli2dof.analysis.rules`, stated once there and printed in docs/REPRODUCTION.md.

Causes of a failure are separated by runs anyone can repeat (:func:`numerics`,
:func:`controller_table`) and by the controller-free checks of
:mod:`heli2dof.analysis.feasibility`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..scenario.config import Scenario
from ..sim.simulate import SimulationResult, simulate

# The claim rules and their thresholds live in heli2dof.analysis.rules (stated once, quoted by the reports).
from .rules import BOUNDED_RAD, CLAIM_RULES as RULES, CONVERGED_RAD, TRANSITION_WINDOW, claims  # noqa: E402,F401


# ------------------------------------------------------------------------ causes
def adaptive_check(sc: Scenario, t_end: float, max_nfev: int = 300_000, rtol: float = 1e-8) -> dict:
    """Integrate the same closed loop with scipy's LSODA and a terminal event on the barrier.

    Returns how far it got: ``{"t_reached", "event_time", "axis", "status", "nfev", "min_margin"}``.
    Close to the barrier's singularity the closed loop becomes very stiff; the evaluation
    budget ``max_nfev`` bounds the work, and the result then says how close it got.
    """
    from scipy.integrate import solve_ivp

    from ..controllers.base import EV_OK
    from ..sim.loop import O_MARGIN1, O_MARGIN2
    from ..sim.simulate import compose, evaluate, initial_state

    loop = compose(sc)
    i1, i2 = O_MARGIN1, O_MARGIN2
    state = {"nfev": 0, "t": 0.0, "margin": math.inf, "outside": None}

    class Budget(Exception):
        pass

    def f(t, y):
        state["nfev"] += 1
        if state["nfev"] > max_nfev:
            raise Budget
        ev, dy, out = evaluate(loop, float(t), y)
        if ev != EV_OK:
            state["outside"] = (float(t), "pitch" if out[i1] <= 0 else "yaw")
            raise FloatingPointError
        state["t"] = max(state["t"], float(t))
        state["margin"] = min(state["margin"], out[i1], out[i2])
        return dy

    def margin(ax):
        def g(t, y):
            _, _, out = evaluate(loop, float(t), y)
            return out[i1 if ax == 0 else i2]
        g.terminal, g.direction = True, -1
        return g

    def out_of_range(ax, side):  # the rig's range stops the RK4 loop too (plant.pitch_range, plant.yaw_range)
        bound = (sc.plant.pitch_range, sc.plant.yaw_range)[ax][side]

        def g(t, y):
            return (bound - y[ax]) if side == 1 else (y[ax] - bound)
        g.terminal, g.direction = True, -1
        return g

    ranges = [(ax, side) for ax in (0, 1) for side in (0, 1)
              if math.isfinite((sc.plant.pitch_range, sc.plant.yaw_range)[ax][side])]
    res = {"method": f"LSODA rtol={rtol:g} atol={rtol * 1e-2:g}", "t_end": t_end}
    try:
        sol = solve_ivp(f, (0.0, t_end), initial_state(sc, loop), method="LSODA", rtol=rtol, atol=rtol * 1e-2,
                        events=[margin(0), margin(1), *[out_of_range(ax, side) for ax, side in ranges]])
        names = [("barrier_singular", "pitch"), ("barrier_singular", "yaw"),
                 *[("out_of_range", ("pitch", "yaw")[ax]) for ax, _ in ranges]]
        hit = [(float(te[0]), st, ax) for (st, ax), te in zip(names, sol.t_events) if te.size]
        if hit:
            t_hit, st, ax = min(hit)
            res.update(status=st, event_time=t_hit, axis=ax)
        else:
            res.update(status="completed" if sol.success else "failed", event_time=None, axis=None)
        res["t_reached"] = float(sol.t[-1])
        res["final_state"] = sol.y[:4, -1].tolist()
    except FloatingPointError:
        t_out, ax = state["outside"]
        res.update(status="barrier_singular", event_time=t_out, axis=ax, t_reached=t_out)
    except Budget:
        res.update(status="budget_exhausted", event_time=None, axis=None, t_reached=state["t"])
    res["nfev"] = state["nfev"]
    res["min_margin"] = float(state["margin"])
    return res


def numerics(sc: Scenario, dts=(1e-3, 2.5e-4, 1e-4), adaptive_until: float | None = None) -> dict:
    """The same scenario at smaller RK4 steps and with an adaptive solver."""
    rows = []
    for dt in dts:
        k = max(1, int(round(0.01 / dt)))
        r = simulate(replace(sc, dt=dt, record_every=k))
        fin = r.t >= r.t[-1] - 5
        rows.append({"dt": dt, "status": r.status, "event_time": r.event_time, "axis": r.event_axis,
                     "max_abs_error": [float(np.abs(r["e11"]).max()), float(np.abs(r["e12"]).max())],
                     "final_max_abs_error": [float(np.abs(r["e11"][fin]).max()), float(np.abs(r["e12"][fin]).max())],
                     # Theta, Psi at t = 5 s, or at the last sample when the run stopped before 5 s
                     "state_time": float(r.t[min(int(round(5.0 / (k * dt))), r.t.size - 1)]),
                     "state_at_5s": [float(r[n][min(int(round(5.0 / (k * dt))), r.t.size - 1)])
                                     for n in ("theta", "psi")]})
    base = rows[0]
    t_end = adaptive_until if adaptive_until is not None else (
        min(sc.duration, base["event_time"] + 0.5) if base["event_time"] is not None else min(sc.duration, 5.0))
    return {"rk4": rows, "adaptive": adaptive_check(sc, t_end)}


def controller_table(sc: Scenario) -> list[dict]:
    """The case with each observer input, with and without saturation."""
    from .metrics import compute

    rows = []
    for mode in ("commanded", "applied"):
        for sat in (True, False):
            v = replace(sc, controller=replace(sc.controller, do_input=mode))
            if not sat:
                v = replace(v, plant=replace(v.plant, u_min=(-math.inf, -math.inf), u_max=(math.inf, math.inf)))
            r = simulate(v)
            m = compute(r)
            rows.append({"do_input": mode, "saturation": sat, "status": r.status, "event_time": r.event_time,
                         "axis": r.event_axis, "max_abs_error": m["max_abs_error"],
                         "final_max_abs_error": m["final_max_abs_error"], "max_abs_u": m["max_abs_u"],
                         "max_abs_Dhat": [float(np.abs(r["Dhat1"]).max()), float(np.abs(r["Dhat2"]).max())],
                         "claims": claims(r)})
    return rows


def numerics_verdict(n: dict) -> tuple[bool, list[str]]:
    """Are the numerics excluded as a cause? Same status at every step, event times within
    2 ms, maximum errors within 1 %, and the adaptive solver agreeing; with the facts."""
    rows, a = n["rk4"], n["adaptive"]
    ev = [r["event_time"] for r in rows]
    same_status = len({r["status"] for r in rows}) == 1
    emax = np.array([r["max_abs_error"] for r in rows])
    rel_err = float(np.max(np.abs(emax - emax[-1]) / np.maximum(np.abs(emax[-1]), 1e-12)))
    s5 = np.array([r["state_at_5s"] for r in rows])
    d5 = float(np.abs(s5 - s5[-1]).max())
    facts = [f"the status is {rows[0]['status']} at every step" if same_status else "the status changes with dt",
             f"the maximum errors agree within {100 * rel_err:.2g} %"]
    agree = same_status and rel_err <= 0.01
    if rows[0]["event_time"] is not None:
        t_ad = a["event_time"] if a["event_time"] is not None else a["t_reached"]
        facts.append(f"the event times agree within {max(ev) - min(ev):.2g} s, and the adaptive solver's "
                     f"{'event' if a['event_time'] is not None else 'last time reached'} is within "
                     f"{abs(t_ad - rows[-1]['event_time']):.2g} s of the finest step's")
        agree = agree and max(ev) - min(ev) <= 2e-3 and abs(t_ad - rows[-1]["event_time"]) <= 2e-3
    else:
        facts.append(f"Theta, Psi at {rows[-1]['state_time']:.4g} s differ by at most {d5:.2g} rad across the steps")
        if a.get("final_state") is not None and a["t_reached"] >= 5.0 - 1e-9:
            d_ad = float(np.abs(np.array(a["final_state"][:2]) - s5[-1]).max())
            facts.append(f"and by {d_ad:.2g} rad from the adaptive solver")
            agree = agree and a["status"] == rows[-1]["status"] and d_ad <= 0.01 * max(1.0, float(emax[-1].max()))
    return agree, facts
