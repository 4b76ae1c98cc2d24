"""What Theorem 1 guarantees: the gain conditions (57), the free constants of the proof, and the
sets (58)-(62) against a run.

The conditions, derived from the proof (47)-(56) rather than copied
-------------------------------------------------------------------
With ``V3 = V2 + tr(W~^T Lambda_W^-1 W~)/2 + D~^T D~/2 + rho^T rho/2`` (48) and the law (45)
(reading ``beta e1``, NOTES 1.5), the observer (25)-(26) and the adaptive law (46), the cross
terms ``e2^T D~`` and ``e2^T M_D^-1 W~^T H`` cancel and what is left is bounded by Young's
inequality term by term:

* ``e1``: ``-e1^T k1 e1``. Condition (a): ``lambda_min(k1) > 0``.
* ``e2``: ``-e2^T k2 e2`` from (47), ``+ |e2|^2 / (2 tau)`` from (50) and ``+ |e2|^2 / 2`` from
  (51). Condition (b): ``lambda_min(k2) > (1/tau + 1) / 2``; "``1/tau + I``" of (54)/(57) is read
  as ``(1/tau) I + I``.
* ``W~``: ``-sigma_W/2 |W~|^2`` from (53) and ``+ |W~|^2 / (2 Xi)`` from (31). Condition (c):
  ``sigma_W > 1/Xi``.
* ``D~``: ``-D~^T M_D D~ + |D~|^2 / 2`` from (30) (read as the bound on ``D~^T D'``; the
  printed ``D~^T D~'`` is a typo) ``+ Xi Upsilon^2 |D~|^2 / 2`` from (31). Condition (d):
  ``lambda_min(M_D) > (1 + Xi Upsilon^2) / 2``, with ``||H(X)|| <= Upsilon``.
* ``rho``: V3 contains ``rho^T rho'`` with ``rho' = -rho/tau + Y`` (41), i.e. ``-|rho|^2 / tau``,
  and the bounds (50) and (52) add ``|rho|^2 / (2 tau) + |rho|^2 / 2``. The printed (49) writes
  the factor as ``(e2^T - rho)`` and (54)/(57) end with ``lambda_min[(1/tau + I)/2] > 0``,
  which holds for every tau > 0 and does not follow from (49) with either sign. Reading
  adopted: the factor is ``(e2 + rho)^T``, which leaves ``-(1/(2 tau) - 1/2) |rho|^2``.
  Condition (e): ``1/tau > 1`` (``tau < 1`` s). The printed form is reported too.

``a`` of (55) is then the smallest of ``2 lambda_min(k1)``, ``2 (lambda_min(k2) - (1/tau + 1)/2)``,
``(sigma_W - 1/Xi) / lambda_max(Lambda_W^-1)``, ``2 (lambda_min(M_D) - (1 + Xi Upsilon^2)/2)`` and
``1/tau - 1`` (the last by the reading of (e)); ``C = sigma_W/2 ||W*||^2 + D_bar^2/2 + Y_bar^2``
(56), and ``N = 2 (V3(0) + C/a)``.

Free constants, chosen to make the conditions as easy as possible
------------------------------------------------------------------
* ``Upsilon``: the smallest bound on ``||H(X)||`` over all of R^8, computed from the network
  (:func:`upsilon`). For the paper's collinear centres ``c_q = v_q (1, ..., 1)`` the exact
  supremum is one-dimensional.
* ``Xi``: (c) needs ``Xi > 1/sigma_W`` and (d) needs ``Xi < (2 lambda_min(M_D) - 1)/Upsilon^2``;
  both can hold iff ``lambda_min(M_D) > (1 + Upsilon^2/sigma_W)/2``. Where they can, ``Xi`` is
  the value in that interval that maximises ``a`` (the smallest sets); where they cannot,
  ``Xi = 1/sigma_W``, the end at which (d) is easiest, and (c) then fails at equality. The
  paper's own ``Xi = 1`` (Section IV) is reported as well.
* ``W*``: any fixed weight matrix satisfies (19) with a bounded eta; ``W* = 0`` is used, so
  ``W~ = W_hat`` and the compound disturbance (21) is the whole lumped term
  ``D = x2' - B - N u`` (nominal B, N; commanded u), computable from a run.

The sets, against a run
-----------------------
``D_bar`` (a bound on ``||D'||``) and ``Y_bar`` (on ``||Y|| = ||alpha'||``, since (41) with
``alpha_M' = -rho/tau`` gives ``Y = -alpha'``) are constants the proof asserts on a compact set
it does not construct; here they are the largest values sampled along the run (finite
differences of the recorded signals). That is an *under*-estimate of the theorem's constants,
so the radii reported are the smallest the theorem could promise for this run, and a
measured error above them contradicts the theorem's premises on that run.

Scope: Theorem 1 is about the paper's law, ``controller.law = "backstepping"`` with the RBF
basis, the barrier (18), the observer and the network; anything else is refused. The proof
is written for the observer fed the commanded input (21), (26); with ``do_input = "applied"``
(27) gains the term ``M_D N delta(u)`` whenever the input saturates, which the proof does not
cover; this is stated in the notes.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ScenarioError, TheoryError  # noqa: F401 - TheoryError re-exported

#: Xi printed in Section IV.
PAPER_XI = 1.0


def check_scope(sc) -> None:
    """Refuse a scenario whose controller is not the paper's law (TheoryError, names the key), or whose
    true plant's thrust is not linear (InputError: the bounds on Delta N assume it)."""
    from ..model.thrust import require_linear

    require_linear(sc.plant, "theory")
    c = sc.controller
    if c.law != "backstepping":
        raise TheoryError(f"controller.law = {c.law!r}: Theorem 1 is about the paper's law (45), "
                          "controller.law = \"backstepping\"")
    bad = [f"{k} = {v!r}" for k, v, ok in (("controller.basis", c.basis, "rbf"),
                                             ("controller.barrier", c.barrier, "time_shift"),
                                             ("controller.observer", c.observer, True),
                                             ("controller.network", c.network, True)) if v != ok]
    if bad:
        raise TheoryError(", ".join(bad) + ": Theorem 1 is about the paper's law (RBF network, barrier (18), "
                          "observer and network on); this is a variant it does not cover")


def upsilon(sc, step: float = 1e-4) -> float:
    """An upper bound on ``sup_X ||H(X)||`` over R^8 for the scenario's RBF network.

    With collinear centres ``c_q = v_q 1`` and ``X = s 1 + X_perp``,
    ``||X - c_q||^2 = ||X_perp||^2 + n (s - v_q)^2``, so
    ``||H||^2 = exp(-2 ||X_perp||^2 / iota^2) f(s)``, ``f(s) = sum_q exp(-2 n (s - v_q)^2 / iota^2)``,
    and the supremum is ``sqrt(max_s f)``. ``f`` is maximised on a grid of spacing ``step``
    over the centres' range and the grid maximum is raised by ``L step / 2`` with
    ``L = nodes sqrt(2 kappa / e)`` a Lipschitz constant of ``f`` (``kappa = 2 n / iota^2``), so the
    value returned is a rigorous upper bound, within ``L step / 2`` of the supremum.
    """
    n = sc.network
    centres = n.centres()
    dim = centres.shape[1]
    v = centres[:, 0]
    kappa = 2.0 * dim / n.variance
    s = np.arange(v.min(), v.max() + step, step)  # f is largest inside the hull of the centres
    f = np.zeros_like(s)
    for vq in v:
        f += np.exp(-kappa * (s - vq) ** 2)
    lip = v.size * math.sqrt(2.0 * kappa / math.e)  # max |d/ds exp(-k (s-v)^2)| = sqrt(2k/e)
    bound = float(f.max()) + lip * step / 2
    return math.sqrt(min(bound, float(v.size)))  # ||H||^2 <= nodes always


def _rates(sc, xi: float, ups: float) -> dict:
    """The five terms of a (55) for given Xi and Upsilon (the last by reading (e))."""
    c, o, n = sc.controller, sc.observer, sc.network
    tau = c.tau
    return {"e1": 2 * min(c.k1), "e2": 2 * (min(c.k2) - 0.5 * (1 / tau + 1)),
            "W": (n.sigma - 1 / xi) * n.gain, "D": 2 * (min(o.M_D) - 0.5 * (1 + xi * ups ** 2)),
            "rho": 1 / tau - 1}


def choose_xi(sc, ups: float) -> tuple[float, bool, str]:
    """Xi making (c) and (d) as easy as possible: ``(xi, joint_feasible, how)``."""
    lo = 1.0 / sc.network.sigma if sc.network.sigma > 0 else math.inf
    hi = (2 * min(sc.observer.M_D) - 1) / ups ** 2
    if not lo < hi:
        return lo, False, (f"no Xi satisfies (c) and (d) together: (c) needs Xi > 1/sigma_W = {lo:.4g}, (d) needs "
                           f"Xi < (2 lambda_min(M_D) - 1)/Upsilon^2 = {hi:.4g}; Xi = 1/sigma_W, where (d) is easiest")
    grid = lo + (hi - lo) * np.linspace(1e-6, 1 - 1e-6, 20001)
    a = np.array([min(r["W"], r["D"]) for r in (_rates(sc, x, ups) for x in grid)])
    xi = float(grid[int(np.argmax(a))])
    return xi, True, (f"Xi in ({lo:.4g}, {hi:.4g}) satisfies (c) and (d); Xi = {xi:.4g} maximises the decay rate a "
                      "of (55)")


def conditions(sc, xi: float, ups: float) -> list[dict]:
    """The conditions (57): ``{name, formula, required, actual, holds}``; holds iff actual > required."""
    c, o, n = sc.controller, sc.observer, sc.network
    tau = c.tau
    rows = [
        ("(a) e1", "lambda_min(k1) > 0", 0.0, min(c.k1)),
        ("(b) e2", "lambda_min(k2) > (1/tau + 1)/2", 0.5 * (1 / tau + 1), min(c.k2)),
        ("(c) W", "sigma_W > 1/Xi", 1 / xi, n.sigma),
        ("(d) D", "lambda_min(M_D) > (1 + Xi Upsilon^2)/2", 0.5 * (1 + xi * ups ** 2), min(o.M_D)),
        ("(e) rho", "1/tau > 1 (derived; printed: lambda_min[(1/tau + 1)/2] > 0, true for any tau > 0)", 1.0, 1 / tau),
    ]
    return [{"name": nm, "formula": f, "required": float(r), "actual": float(a), "holds": bool(a > r)}
            for nm, f, r, a in rows]


def _norm(a, b):
    return np.sqrt(np.asarray(a) ** 2 + np.asarray(b) ** 2)


def run_bounds(sc, res, xi: float, ups: float) -> dict:
    """The radii of (58)-(62) with the constants sampled along ``res``, against the run's errors."""
    from ..model.plant import plant_terms

    a = min(_rates(sc, xi, ups).values())
    t = res["t"]
    p = sc.plant.nominal.vector()
    th, ps, thd, psd = res["theta"], res["psi"], res["theta_dot"], res["psi_dot"]
    terms = np.array([plant_terms(p, *x) for x in zip(th, ps, thd, psd)])
    b1, b2, n11, n12, n21, n22 = terms.T
    u1, u2 = res["u1"], res["u2"]
    # x2' of the true plant at each sample, then D = x2' - B - N u (W* = 0, commanded u)
    pt = sc.plant.true.vector()
    tt = np.array([plant_terms(pt, *x) for x in zip(th, ps, thd, psd)])
    acc1 = tt[:, 0] + tt[:, 2] * res["v1"] + tt[:, 3] * res["v2"] + res["d1"]
    acc2 = tt[:, 1] + tt[:, 4] * res["v1"] + tt[:, 5] * res["v2"] + res["d2"]
    d1 = acc1 - b1 - n11 * u1 - n12 * u2
    d2 = acc2 - b2 - n21 * u1 - n22 * u2
    dt1, dt2 = d1 - res["Dhat1"], d2 - res["Dhat2"]
    ok = t.size >= 2
    d_bar = float(np.max(_norm(np.gradient(d1, t), np.gradient(d2, t)))) if ok else math.nan
    y_bar = float(np.max(_norm(np.gradient(res["alpha1"], t), np.gradient(res["alpha2"], t)))) if ok else math.nan
    e1n, e2n = _norm(res["xi1"], res["xi2"]), _norm(res["e21"], res["e22"])
    dtn = _norm(dt1, dt2)
    w0 = sc.network.W0
    w_tr0 = 2 * sc.network.nodes * w0 ** 2 / sc.network.gain  # tr(W~^T Lambda^-1 W~) at 0, W~(0) = W0
    v3_0 = 0.5 * (e1n[0] ** 2 + e2n[0] ** 2 + dtn[0] ** 2 + w_tr0)  # rho(0) = 0 by (40)
    c_const = 0.5 * d_bar ** 2 + y_bar ** 2  # (56) with W* = 0
    n_const = 2 * (v3_0 + c_const / a)
    r = math.sqrt(n_const)
    measured = {"e1": float(e1n.max()), "e2": float(e2n.max()), "W": float(np.max(res["W_norm"])),
                "D": float(dtn.max())}
    radius = {"e1": r, "e2": r, "W": math.sqrt(n_const * sc.network.gain), "D": r}
    sets = {k: {"radius": radius[k], "measured_max": measured[k], "inside": bool(measured[k] <= radius[k])}
            for k in radius}
    if res.status == "barrier_singular":  # the run stops where omega z1 reaches a bound: xi -> infinity there
        sets["e1"].update(inside=False, unbounded_at_event=True,
                          note="measured_max is over the recorded samples; at the event xi is unbounded")
    return {"a": a, "C": c_const, "V3_0": float(v3_0), "N": n_const, "D_bar_run": d_bar, "Y_bar_run": y_bar,
            "W_star": "0 (any fixed W* satisfies (19); W* = 0 makes W~ = W_hat)",
            "constants": "D_bar, Y_bar sampled along the run (under-estimates of the theorem's constants)",
            "sets": sets,
            "run_status": res.status, "run_event_time": res.event_time}


def analyse(sc, res=None, run: bool = True) -> dict:
    """Everything ``heli2dof theory`` reports, as the content of theory.json.

    ``res``: a run of ``sc`` to compare the sets with (simulated here when None and ``run``).
    """
    check_scope(sc)
    ups = upsilon(sc)
    xi, joint, how = choose_xi(sc, ups)
    conds = conditions(sc, xi, ups)
    guaranteed = all(c["holds"] for c in conds)
    paper = conditions(sc, PAPER_XI, ups)
    notes = [how]
    if sc.controller.do_input == "applied":
        notes.append("the proof is written for the observer fed the commanded input ((21), (26)); with do_input = "
                     "\"applied\" its (27) gains M_D N delta(u) whenever the input saturates, which the proof does not "
                     "cover: (57) is reported, but the theorem's conclusion is not established for this observer")
    out = {"scenario": sc.name, "theorem": "Theorem 1 (Section III): (57) => closed-loop signals semiglobally uniformly bounded, errors in "
                                          "(58)-(62)",
           "conditions": conds, "guaranteed": guaranteed,
           "free_constants": {"Xi": xi, "Upsilon": ups, "Upsilon_squared": ups ** 2,
                              "chosen": "to make (57) as easy to meet as possible: Upsilon the smallest bound on "
                                        "||H(X)|| over R^8 for this network; Xi as stated in notes",
                              "joint_c_d_feasible": joint,
                              "M_D_needed_for_any_Xi": 0.5 * (1 + ups ** 2 / sc.network.sigma)},
           "conditions_with_paper_xi": {"Xi": PAPER_XI, "conditions": paper,
                                        "all_hold": all(c["holds"] for c in paper)},
           "rates_of_a": _rates(sc, xi, ups), "bounds": None, "notes": notes}
    if guaranteed and (res is not None or run):
        if res is None:
            from ..sim.simulate import simulate

            res = simulate(sc)
        b = run_bounds(sc, res, xi, ups)
        out["bounds"] = b
        if res.status != "completed":
            notes.append(f"(57) holds, yet the run ends {res.status} at t = {res.event_time:.4g} s: the barrier value "
                         "e1 = xi is unbounded there, contrary to (58). The premises the proof asserts without "
                         "construction (||D'|| <= D_bar and ||Y|| <= Y_bar on a compact set containing the "
                         "trajectory; D contains N delta(u)) fail on this run")
        elif not all(s["inside"] for s in b["sets"].values()):
            notes.append("a measured error exceeds its set although (57) holds: the premises fail on this run")
    elif not guaranteed:
        failed = [c["name"] for c in conds if not c["holds"]]
        notes.append(f"(57) fails ({', '.join(failed)}): Theorem 1 does not apply and promises nothing; a of (55) "
                     f"is {min(_rates(sc, xi, ups).values()):.4g} <= 0, so the sets (58)-(62) are not defined")
    return out


def table(j: dict) -> list[str]:
    """Plain-text lines of the conditions table (for the command line)."""
    lines = [f"{'condition':<10} {'formula':<42} {'required >':>12} {'actual':>10}  holds"]
    for c in j["conditions"]:
        f = c["formula"].split(" (derived")[0]
        lines.append(f"{c['name']:<10} {f:<42} {c['required']:>12.5g} {c['actual']:>10.5g}  {c['holds']}")
    return lines


def case_report(sc, res, fair, res_fair) -> dict:
    """For ``heli2dof reproduce``: Theorem 1 on a case as printed and on its fair variant (with
    their runs), and the window certificates around the case's transitions."""
    from .convexity import transition_certificates

    return {"literal": analyse(sc, res), "fair": analyse(fair, res_fair),
            "windows": transition_certificates(sc)}
