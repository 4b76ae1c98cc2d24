"""Every rule that turns runs into a verdict, stated once: the reports quote this module.

Two families:

* **Claim rules C1-C5** (:func:`claims`) decide, per run, the claims of Section IV for
  docs/REPRODUCTION.md.
* **Comparison rules** (:func:`better`, :func:`dominance`, :func:`dominance_runs`, :func:`is_inert`,
  :func:`fig6_verdict`, :func:`fig7_start`, :func:`fig7_verdict`) decide Fig. 6, Fig. 7,
  the ablations and the PID/LQR comparison for docs/COMPARISON.md.

Each rule carries a note (:data:`FIXED`) of *when* it was fixed relative to the results it
decides, because a rule chosen after seeing a result could have been chosen to fit it.
The notes are printed with the rules in both documents.
"""

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------------ thresholds
#: Practical bound for "bounded" (C2): larger than any excursion of x_d from its mean, rad.
BOUNDED_RAD = 1.0
#: "Near zero" (C3): the largest error over the last 5 s simulated, rad.
CONVERGED_RAD = 0.01
#: Half-width of the window around T_x and T_y examined for C4, s.
TRANSITION_WINDOW = 2.0
#: A difference between two controllers is material when a metric is at least 5 % lower.
MATERIAL = 0.05
#: An approximator is inert when removing it changes the IAE by less than this on both axes.
INERT = MATERIAL
#: Early window of the Fig. 7 multi-start comparison: IAE over [0, EARLY_WINDOW] s.
EARLY_WINDOW = 5.0
#: Fractions of the admissible bound (k_b = Q_f(0) above, k_a = Q_g(0) below) at which the
#: Fig. 7 starts place the initial error, on each axis in turn (the other on the reference).
START_FRACTIONS = (-0.8, -0.4, 0.4, 0.8)
#: Significance level of the paired tests of the many-run dominance rule (two-sided).
ALPHA = 0.05
#: Number of paired draws (start, disturbance phase) of the many-run dominance rule.
DOMINANCE_DRAWS = 8
#: Width added to the ATVBLF bounds outside the constrained period (wide-bound variant), rad:
#: the C2 bound, so that no start that C2 would call bounded is refused.
ATVBLF_WIDE = BOUNDED_RAD

#: When each rule was fixed, relative to the results it decides.
FIXED = {
    "C1-C5": "written with the first reproduction study (commit 3686e7c), in the same commit as the results they "
             "decide, so not blind to them; unchanged since, except C1 for a run without a constrained period "
             "(T_y <= T_x), which said 'holds' and is 'n/a' since issue 13, after the review pointed at case 3 "
             "as printed (pitch error 76 rad with C1 'holds'); C5 then judges the C1-C3 that apply. C1 changed "
             "again in issue 17, after the second review showed it called a singular barrier before T_x (case 1 "
             "at 4.51 s, case1_applied at 9.84 s) a failed constraint although the constraint was never "
             "violated: C1 is now decided from the true constraint fields (constraint_met, worst_violation at "
             "every plant step of [T_x, T_y)) for every controller alike, and a run that ends before T_x is "
             "undecided, as the rule always said; the statuses were renamed in the same change "
             "(constraint_violated -> barrier_singular, ok -> completed, and out_of_range added), which C2-C4 "
             "follow without a change of verdict",
    "MATERIAL": "the 5 % materiality threshold was fixed with the comparison controllers (commit 7d02c81), before "
                "any comparison result was written",
    "INERT": "fixed in issue 13 after the review had reported that at the printed sigma_W = 2 the proposed method, FLS "
             "and no network agree to 1e-6 in IAE; set equal to MATERIAL (no new number) before the sensitivity "
             "grid and the new FLS were run",
    "FIG7": "multi-start rule, START_FRACTIONS, EARLY_WINDOW (= the metrics' existing 5 s start-up window) and "
            "ATVBLF_WIDE (= BOUNDED_RAD) fixed in issue 13 before any multi-start run; the review had reported one "
            "start (z0 = +0.05) and the on-reference results",
    "FIG6_WINDOW": "issue 17, after the second review had shown that max |e| over the whole run is decided by the "
                   "initial error (0.2 rad in yaw at t = 0), which no controller can change: the max |e| part of the "
                   "Fig. 6 rule is judged over [T_x, T_y) since; chosen after seeing that result, no new number",
    "FIG7_INERT": "issue 17, after the second review had shown that from the printed start both barriers are inert and "
                  "the two laws agree within 1 % of IAE, a case the rule then called refuted: a Fig. 7 comparison is "
                  "untestable when both barrier controllers are inert against the barrier-free law, by the Fig. 6 "
                  "inertness rule (INERT, no new number); chosen after seeing that result",
    "DOMINANCE_RUNS": "issue 17, after the review had pointed out that every dominance verdict rested on one "
                      "deterministic run: DOMINANCE_DRAWS = 8 (the issue's minimum), the draw pattern and ALPHA = 0.05 "
                      "(the conventional level) fixed before any many-run comparison was run; the single-run rule is "
                      "kept and reported beside it. The materiality part (median ratio beyond MATERIAL, the single-run "
                      "rule's threshold) was added after the first full run, which found energy differences below "
                      "1 % significant on all 8 draws and so called a trade-off what no single run calls material",
    "SMC": "issue 17: the sliding-mode baseline is parametrised like the PID (one pole per axis) and tuned by the same "
           "two procedures (matched bandwidth, Nelder-Mead on `train`) before any comparison with it was run; the "
           "review had reported a hand-written SMC beating the proposed controller on case1_fair",
    "FLS_SCALED": "issue 17, after the review had shown the FLS inert because its gains are scaled for the RBF basis: "
                  "the scaling rule (basis-norm ratio along the reference, keeping Lambda_W sigma_W) was fixed before "
                  "the scaled FLS was run",
    "BASELINE": "matched-bandwidth tuning and the dominance rule fixed in issue 13 before the new PID/LQR runs; the "
                "review had reported PID at 60 rad/s winning on error",
}

CLAIM_RULES = {
    "C1": "the true output constraint -Q_g < e1 < Q_f holds at every plant step of [T_x, min(T_y, duration)) "
          "(constraint_met, for every controller alike; a singular barrier is not by itself a violation); "
          "**fails** as soon as one step violates it, even if the run stopped afterwards; **n/a** when "
          "T_y <= T_x (no constrained period: there is nothing to respect, and a completed run says nothing "
          "about the constraint); **undecided** when the run ended before T_x, or stopped inside the period "
          "without a violation until then, or the period starts after the run",
    "C2": f"the run completes and max |e1| <= {BOUNDED_RAD:g} rad on both axes; a run that stopped (barrier "
          "singular, which means xi, the paper's e1, is unbounded; angle out of the rig's range; diverged; "
          "controller error) fails",
    "C3": f"max |e1| over the last 5 s of a completed run <= {CONVERGED_RAD:g} rad on both axes; undecided when "
          "the run stopped",
    "C4": f"for each transition time T in {{T_x, T_y}} inside (0, duration): the run passes T + "
          f"{TRANSITION_WINDOW:g} s without stopping and max |e1| within {TRANSITION_WINDOW:g} s of T stays "
          "strictly below the tightest bound min(Q_f, Q_g); fails when its barrier becomes singular at or after "
          f"T - {TRANSITION_WINDOW:g} s; n/a without a transition",
    "C5": "the command exceeds a saturation bound at some sample, and every one of C1-C3 that applies holds "
          "(holds); some fails (fails); undecided when the input never saturates or none fails but some is "
          "undecided",
}

COMPARISON_RULES = {
    "better": f"a metric is better when it is at least {100 * MATERIAL:g} % lower on both axes ('both'), on "
              "none ('neither') or on one ('mixed')",
    "inert": f"an approximator is inert when the run without it (`no_network`) has an IAE within "
             f"{100 * INERT:g} % of the run with it on both axes",
    "fig6": "Fig. 6 (proposed better than FLS, with consistently smaller errors): **untestable** when both the RBF "
            "network and the FLS are inert (then the two controllers are one controller); otherwise **confirmed** "
            "when IAE (whole run) and max |e| over the constrained period [T_x, T_y) are both better, **refuted** when "
            "neither is better, **undecided** otherwise or when a run does not complete. max |e| is judged over "
            "[T_x, T_y), not the whole run, because over the whole run it is the initial error, which no controller "
            "can change, and [T_x, T_y) is where the paper's 'consistently smaller errors' and its constraint "
            "matter; without a constrained period (T_y <= T_x) that part is n/a and the verdict undecided",
    "fig7": f"Fig. 7 (proposed converges faster, with smaller oscillations, than ATVBLF), from starts with the "
            f"initial error at the fractions {', '.join(f'{f:+g}' for f in START_FRACTIONS)} of the admissible "
            "bound, on each axis in turn (the other on the reference): on the started axis, 'faster' when the "
            f"settling time (|e1| < 0.01 rad from then on) and the IAE over [0, {EARLY_WINDOW:g}] s are both at "
            f"least {100 * MATERIAL:g} % lower, 'smaller oscillations' when the error total variation is. A start is "
            f"**inert** when both barrier controllers have an IAE within {100 * INERT:g} % of the barrier-free "
            "backstepping law (`no_barrier`) on both axes (the rule `inert` applied to the barriers): then the two "
            "are one controller there. The claim is **untestable** when every start is inert; otherwise each part "
            "is confirmed when it holds at every start, refuted when at none, mixed otherwise, and the claim is "
            "confirmed when both parts are, refuted when either is, undecided otherwise",
    "ablation": "a component **matters** when the run without it has a material IAE increase on both axes, more "
                "violation steps, or does not complete while the proposed does; **better without it** when the IAE "
                "falls materially on both axes",
    "baseline": "A **dominates** B when A is better (5 %, both axes) in at least one of IAE, control energy and "
                "total variation of S(u), B in none, and A has no more violation steps; otherwise the two are a "
                "**trade-off** (no winner is named)",
    "dominance_runs": f"over {DOMINANCE_DRAWS} paired draws (draw k: disturbance phase 2 pi k / {DOMINANCE_DRAWS} "
                      f"rad; initial error at t = 0, as a fraction of the bound on its side, START_FRACTIONS[k mod "
                      f"{len(START_FRACTIONS)}] on pitch and START_FRACTIONS[(k + 1) mod {len(START_FRACTIONS)}] on "
                      "yaw; rates on the reference), each "
                      "controller run on every draw. A draw is a **success** for a controller when its run completes "
                      "with no violation step; exact McNemar on success, Wilcoxon signed-rank on IAE, control energy "
                      "and total variation of S(u) (each summed over both axes, over the draws where both complete), "
                      f"two-sided at {ALPHA:g}; a metric is **better** for A when its test is significant and the "
                      f"median per-draw ratio A / B is below {1 - MATERIAL:g} (material, as in `better`), for B when "
                      f"it is significant and the ratio is above 1 / {1 - MATERIAL:g}. A **dominates** B when A is "
                      "better in at least one of the four (more successes by McNemar, IAE, energy, variation) and B "
                      "in none; **undecided** when no draw has both runs complete and none is won on success alone; "
                      "**no difference** when no test is significant; otherwise a **trade-off**. The four tests are "
                      "not corrected for multiplicity: a dominance verdict is numerical evidence from these draws, "
                      "not a proof",
}


def _verdict(state: str, evidence: str) -> dict:
    return {"verdict": state, "evidence": evidence}


def _stop(r) -> str:
    """How a run ended: ``completed`` or the status, its time and axis."""
    if r.status == "completed":
        return "completed"
    return (f"{r.status} at t = {r.event_time:.4g} s" if r.event_time is not None else r.status) + \
        (f" ({r.event_axis})" if r.event_axis else "")


def basic_claims(r, m: dict) -> dict[str, dict]:
    """C1-C3 of :data:`CLAIM_RULES` for the run ``r`` (a :class:`~heli2dof.sim.simulate.SimulationResult`,
    with or without its samples) from its metrics ``m`` (:mod:`heli2dof.analysis.metrics`): what a
    sweep judges without keeping the trajectory. C1 reads the true constraint fields
    (``constraint_met``, ``worst_violation``, ``first_violation_time``), never the status."""
    c = r.scenario.constraint
    status = r.status
    stopped = status != "completed"
    stop = _stop(r)
    out = {}
    # C1
    met = m["constraint_met"]
    if c.T_y <= c.T_x:
        out["C1"] = _verdict("n/a", "no constrained period (T_y <= T_x): there is no constraint to respect"
                             + (f"; the run ended {stop}" if stopped else ""))
    elif met is False:
        wv = m["worst_violation"]
        out["C1"] = _verdict("fails", f"e1 leaves (-Q_g, Q_f) at t = {m['first_violation_time']:.4g} s "
                                      f"({m['violation_axis']}); worst violation in [T_x, T_y) = "
                                      f"{wv[0]:.3g} / {wv[1]:.3g} rad" + (f"; the run ended {stop}" if stopped else ""))
    elif met is None:
        if c.T_x > r.scenario.duration:
            why = (f"the run ends at {r.scenario.duration:g} s, before the constrained period [{c.T_x:g}, "
                   f"{c.T_y:g}) s")
        elif r.event_time is not None and r.event_time < c.T_x:
            why = f"the run ended {stop}, before the constrained period [{c.T_x:g}, {c.T_y:g}) s"
        else:
            why = (f"the run ended {stop}, inside the constrained period [{c.T_x:g}, {c.T_y:g}) s, with the "
                   "constraint held until then")
        out["C1"] = _verdict("undecided", why)
    else:
        ce = m["max_abs_error_constrained"] or [0.0, 0.0]  # None: no recorded sample in a short period
        out["C1"] = _verdict("holds",
                             f"max |e1| in [T_x, T_y) = {ce[0]:.3g} / {ce[1]:.3g} rad against bounds >= "
                             f"{min(min(c.Qf_a), min(c.Qg_a)) - max(max(c.Qf_b), max(c.Qg_b)):.3g} rad")
    # C2
    mx = m["max_abs_error"]
    if stopped:
        before = f"max |e1| = {mx[0]:.3g} / {mx[1]:.3g} rad before it" if mx else "no sample before it"
        out["C2"] = _verdict("fails", f"{stop}; {before}")
    else:
        ok = max(mx) <= BOUNDED_RAD
        out["C2"] = _verdict("holds" if ok else "fails", f"max |e1| = {mx[0]:.3g} / {mx[1]:.3g} rad")
    # C3
    fe = m["final_max_abs_error"]
    if stopped:
        out["C3"] = _verdict("undecided", f"{stop}, before convergence could be judged")
    else:
        ok = max(fe) <= CONVERGED_RAD
        out["C3"] = _verdict("holds" if ok else "fails", f"max |e1| over the last 5 s = {fe[0]:.3g} / {fe[1]:.3g} rad")
    return out


# ------------------------------------------------------------------ claim rules
def claims(r) -> dict[str, dict]:
    """Verdicts ``holds`` / ``fails`` / ``undecided`` / ``n/a`` with their evidence, per claim
    (rules :data:`CLAIM_RULES`) for one :class:`~heli2dof.sim.simulate.SimulationResult`."""
    from .metrics import MetricsAccumulator

    sc = r.scenario
    m = MetricsAccumulator.over(r).result(r)
    out = basic_claims(r, m)
    c = sc.constraint
    t = r.t
    e = np.column_stack([r["e11"], r["e12"]])
    stop = _stop(r)
    # C4
    times = [T for T in (c.T_x, c.T_y) if 0 < T < sc.duration]
    if not times:
        out["C4"] = _verdict("n/a", "no transition inside the run (T_x, T_y not in (0, duration))")
    else:
        parts, states = [], []
        qmin = min(min(a - abs(b) for a, b in zip(c.Qf_a, c.Qf_b)), min(a - abs(b) for a, b in zip(c.Qg_a, c.Qg_b)))
        for T in times:
            if r.end_time < T + TRANSITION_WINDOW:
                states.append("fails" if r.status == "barrier_singular" and r.event_time >= T - TRANSITION_WINDOW
                              else "undecided")
                parts.append(f"T = {T:g} s: {stop}")
                continue
            w = np.abs(t - T) <= TRANSITION_WINDOW
            peak = float(np.abs(e[w]).max())
            states.append("holds" if peak < qmin else "fails")
            parts.append(f"T = {T:g} s: max |e1| = {peak:.3g} rad against {qmin:.3g}")
        state = "fails" if "fails" in states else ("undecided" if "undecided" in states else "holds")
        out["C4"] = _verdict(state, "; ".join(parts))
    # C5
    sat = max(m["saturation_fraction"])
    base = [out[k]["verdict"] for k in ("C1", "C2", "C3") if out[k]["verdict"] != "n/a"]
    judged = "C1-C3" if len(base) == 3 else "C2-C3"
    if sat == 0:
        out["C5"] = _verdict("undecided", "the input never saturates in this run")
    elif all(v == "holds" for v in base):
        out["C5"] = _verdict("holds", f"{judged} hold with the command saturated {100 * sat:.1f} % of the time")
    elif "fails" in base:
        out["C5"] = _verdict("fails", f"saturated {100 * sat:.1f} % of the time, and {judged} do not all hold")
    else:
        out["C5"] = _verdict("undecided", f"{judged} undecided")
    return out


# ------------------------------------------------------------------ comparison rules
def better(a, b) -> str:
    """Per-axis comparison of metric pairs ``a`` and ``b``, lower is better.

    ``"both"``: a is at least :data:`MATERIAL` lower on both axes; ``"neither"``: on no
    axis; ``"mixed"`` otherwise; ``"n/a"`` when either is missing.
    """
    if a is None or b is None or any(v is None for v in (*a, *b)):
        return "n/a"
    wins = [ai < (1 - MATERIAL) * bi for ai, bi in zip(a, b)]
    return "both" if all(wins) else ("neither" if not any(wins) else "mixed")


def is_inert(with_it, without_it) -> bool:
    """Is the component inert: the IAE pairs within :data:`INERT` of each other on both axes?"""
    return all(abs(a - b) < INERT * abs(b) for a, b in zip(with_it, without_it))


DOMINANCE_METRICS = ("iae", "control_energy", "total_variation_u")


def dominance(ma: dict, mb: dict) -> str:
    """``"a"`` or ``"b"`` when that one dominates (rule ``baseline``), else ``"trade-off"``."""
    wa = [better(ma[k], mb[k]) == "both" for k in DOMINANCE_METRICS]
    wb = [better(mb[k], ma[k]) == "both" for k in DOMINANCE_METRICS]
    if any(wa) and not any(wb) and ma["violation_steps"] <= mb["violation_steps"]:
        return "a"
    if any(wb) and not any(wa) and mb["violation_steps"] <= ma["violation_steps"]:
        return "b"
    return "trade-off"


def dominance_draws(n: int = DOMINANCE_DRAWS) -> list[dict]:
    """The paired draws of rule ``dominance_runs``: per draw ``k`` the disturbance ``phase`` (rad) and
    the initial-error ``fractions`` (pitch, yaw) of the admissible bound at t = 0."""
    m = len(START_FRACTIONS)
    return [{"k": k, "phase": 2.0 * np.pi * k / n,
             "fractions": (START_FRACTIONS[k % m], START_FRACTIONS[(k + 1) % m])} for k in range(n)]


def _summed(m: dict | None, key: str) -> float | None:
    return None if m is None or m.get(key) is None else float(sum(m[key]))


def dominance_runs(ma: list, mb: list) -> tuple[str, dict]:
    """Rule ``dominance_runs`` for controllers A and B run on the same draws.

    Parameters
    ----------
    ma, mb : list of dict or None
        Per draw, the metrics of A's / B's run, ``None`` when it did not complete (a stopped run).

    Returns
    -------
    (outcome, detail)
        ``outcome``: ``"a"`` / ``"b"`` (that one dominates), ``"no difference"`` or ``"trade-off"``;
        ``detail``: ``n``, ``success`` (the :func:`~heli2dof.analysis.paired.mcnemar_exact` result),
        per metric of :data:`DOMINANCE_METRICS` the
        :func:`~heli2dof.analysis.paired.wilcoxon_signed_rank` result plus ``spread_a`` /
        ``spread_b`` (min, median, max of the summed metric), and ``single_run_wins`` (how many
        draws the single-run rule :func:`dominance` gives to A, to B, and calls a trade-off).
    """
    from .paired import mcnemar_exact, wilcoxon_signed_rank

    if len(ma) != len(mb):
        raise ValueError(f"paired draws must have equal length, got {len(ma)} and {len(mb)}")
    succ = lambda m: m is not None and m["violation_steps"] == 0  # noqa: E731
    mc = mcnemar_exact([succ(m) for m in ma], [succ(m) for m in mb])
    detail = {"n": len(ma), "success": mc, "metrics": {}}
    sig_a, sig_b = [], []
    for key in DOMINANCE_METRICS:
        both = [(a, b) for a, b in zip(ma, mb) if a is not None and b is not None]
        xa = [_summed(a, key) for a, _ in both]
        xb = [_summed(b, key) for _, b in both]
        w = wilcoxon_signed_rank(xa, xb)

        def spread(x):
            v = [y for y in x if y is not None]
            return [float(np.min(v)), float(np.median(v)), float(np.max(v))] if v else None

        ratios = [x / y for x, y in zip(xa, xb) if x is not None and y is not None and y > 0]
        ratio = float(np.median(ratios)) if ratios else None
        detail["metrics"][key] = {**w, "spread_a": spread(xa), "spread_b": spread(xb), "median_ratio": ratio}
        # significant (paired test) and material (the median per-draw ratio at least MATERIAL from 1)
        significant = w["p_value"] < ALPHA and ratio is not None
        sig_a.append(significant and w["better"] == "a" and ratio < 1 - MATERIAL)
        sig_b.append(significant and w["better"] == "b" and ratio > 1 / (1 - MATERIAL))
    wins = [dominance(a, b) if a is not None and b is not None else None for a, b in zip(ma, mb)]
    detail["single_run_wins"] = {"a": wins.count("a"), "b": wins.count("b"), "trade-off": wins.count("trade-off"),
                                 "not both completed": wins.count(None)}
    # success counts like the three metrics: a significant McNemar is a win for the side it favours
    sig_a.append(mc["p_value"] < ALPHA and mc["better"] == "a")
    sig_b.append(mc["p_value"] < ALPHA and mc["better"] == "b")
    if mc["n_discordant"] == 0 and all(m["n"] == 0 for m in detail["metrics"].values()):
        return "undecided", detail  # no draw on which both complete and no discordant success: no evidence
    if any(sig_a) and not any(sig_b):
        return "a", detail
    if any(sig_b) and not any(sig_a):
        return "b", detail
    if not any(sig_a) and not any(sig_b):
        return "no difference", detail
    return "trade-off", detail


def fig6_verdict(p: dict | None, f: dict | None, nonet: dict | None) -> tuple[str, str]:
    """Fig. 6 from the metrics of the proposed, FLS and no-network runs (``None``: did not complete)."""
    if p is None or f is None:
        return "undecided", "no completed runs of both to compare"
    ev = (f"IAE proposed {_g(p['iae'])} vs FLS {_g(f['iae'])}" + (f" vs no network {_g(nonet['iae'])}" if nonet else "")
          + f"; max |e| in [T_x, T_y) {_g(p['max_abs_error_constrained'])} vs {_g(f['max_abs_error_constrained'])}")
    if nonet is not None and is_inert(p["iae"], nonet["iae"]) and is_inert(f["iae"], nonet["iae"]):
        return "untestable", ev + ": the approximator is inert at these parameters (both within " \
                                  f"{100 * INERT:g} % of no network)"
    if nonet is not None:
        for name, m, other in (("FLS", f, "RBF network"), ("RBF network", p, "FLS")):
            if is_inert(m["iae"], nonet["iae"]):
                ev += (f" ({name} inert: this compares the {other} against no approximator, not two approximators "
                       "each at work)")
    iae = better(p["iae"], f["iae"])
    # max |e| over [T_x, T_y): over the whole run it is the initial error (rule fig6)
    mx = better(p["max_abs_error_constrained"], f["max_abs_error_constrained"])
    if iae == "both" and mx == "both":
        return "confirmed", ev
    if iae == "neither" and mx == "neither":
        return "refuted", ev + ": the proposed method is not materially better on either axis"
    return "undecided", ev + f": IAE {iae}, max |e| in [T_x, T_y) {mx}"


def fig7_start(p: dict, a: dict, axis: int, nb: dict | None = None) -> dict:
    """One Fig. 7 start: is the proposed method faster / less oscillatory on the started ``axis``?

    ``p``, ``a``: metrics of the proposed and the ATVBLF run (both completed); ``nb``: metrics of the
    barrier-free law (``no_barrier``) from the same start, or ``None``. A settling time of ``None``
    (never settles) counts as infinitely slow. ``inert``: both barriers inert (rule ``fig7``), False
    without ``nb``.
    """
    def ts(m):
        v = m["settling_time"][axis]
        return float("inf") if v is None else v

    def mat(x, y):
        return x < (1 - MATERIAL) * y if np.isfinite(y) else np.isfinite(x)

    faster = mat(ts(p), ts(a)) and mat(p["iae_early"][axis], a["iae_early"][axis])
    calmer = mat(p["error_total_variation"][axis], a["error_total_variation"][axis])
    inert = nb is not None and is_inert(p["iae"], nb["iae"]) and is_inert(a["iae"], nb["iae"])
    return {"faster": bool(faster), "calmer": bool(calmer), "inert": bool(inert)}


def _part(flags: list[bool]) -> str:
    return "confirmed" if all(flags) else ("refuted" if not any(flags) else "mixed")


def fig7_verdict(starts: list[dict]) -> tuple[str, str]:
    """Fig. 7 over the starts (each the output of :func:`fig7_start`, or ``None`` when a run did not
    complete, which makes the claim undecided)."""
    if not starts or any(s is None for s in starts):
        return "undecided", "not every start gave two completed runs"
    n_inert = sum(bool(s.get("inert")) for s in starts)
    if n_inert == len(starts):
        return "untestable", (f"both barriers are inert at {'every one' if n_inert > 1 else 'the one'} of {n_inert} "
                              f"start{'s' if n_inert > 1 else ''} (IAE within {100 * INERT:g} % of no_barrier on "
                              "both axes): the two laws are one controller there")
    fast = _part([s["faster"] for s in starts])
    calm = _part([s["calmer"] for s in starts])
    n = len(starts)
    ev = (f"faster at {sum(s['faster'] for s in starts)} of {n} starts ({fast}); smaller oscillations at "
          f"{sum(s['calmer'] for s in starts)} of {n} ({calm})"
          + (f"; both barriers inert at {n_inert} of {n}" if n_inert else ""))
    if fast == "confirmed" and calm == "confirmed":
        return "confirmed", ev
    if "refuted" in (fast, calm):
        return "refuted", ev
    return "undecided", ev


def _g(v) -> str:
    from ..sim.results import fmt

    return fmt(v, 3)
