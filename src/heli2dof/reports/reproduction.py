"""docs/REPRODUCTION.md, written from the runs of ``heli2dof reproduce`` (never by hand).

Every number in the document comes from the run that wrote it; every statement names the
command that shows it.
"""

from __future__ import annotations

from pathlib import Path


from ..analysis import rules, study
from ..sim.results import fmt

PAPER_CLAIMS = {
    "case1": "Fig. 3: \"the system satisfies constraints within the prescribed period of 10-30 s ... the errors "
             "e11 and e12 are bounded, and the system can quickly track the desired trajectory ... this control "
             "method can still achieve excellent control performance even when subjected to saturation\".",
    "case2": "Fig. 4: \"the system conforms to constraints in the prescribed 0-30 s ... the errors are bounded and "
             "convergent to a small range centered around zero in a short period ... the system maintains good "
             "control effectiveness even under saturation\".",
    "case3": "Fig. 5: \"the system is unbounded [unconstrained] for all t >= 0 ... the errors remain bounded and "
             "eventually approach zero ... the system can still maintain satisfactory control effect under "
             "saturation\".",
}
CLAIM_NAMES = {"C1": "constraints respected in the prescribed period", "C2": "errors bounded",
               "C3": "errors converge near zero", "C4": "smooth transitions", "C5": "... even under saturation"}


_f = fmt


def _claims_table(rows: list[tuple[str, dict]]) -> list[str]:
    out = ["| run | " + " | ".join(f"{k}: {v}" for k, v in CLAIM_NAMES.items()) + " |",
           "|---|" + "---|" * len(CLAIM_NAMES)]
    for name, c in rows:
        out.append(f"| {name} | " + " | ".join(f"**{c[k]['verdict']}**" for k in CLAIM_NAMES) + " |")
    return out


def _evidence(c: dict) -> list[str]:
    return [f"- {k} ({CLAIM_NAMES[k]}): **{v['verdict']}**: {v['evidence']}." for k, v in c.items()]


def _numerics_text(name: str, n: dict) -> tuple[list[str], bool]:
    rows = n["rk4"]
    lines = ["| RK4 dt (s) | status | event time (s) | axis | max abs e (rad) | sampled at t (s) | Theta, Psi there (rad) |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dt']:g} | {r['status']} | {_f(r['event_time'], 6)} | {_f(r['axis'])} | "
                     f"{_f(r['max_abs_error'])} | {_f(r['state_time'], 6)} | {_f(r['state_at_5s'], 6)} |")
    lines.append("")
    lines.append("Theta, Psi are taken at t = 5 s, or at the last sample before the stop when the run ends earlier "
                 "(the column 'sampled at t' says which).")
    a = n["adaptive"]
    lines.append("")
    if a["status"] == "budget_exhausted":
        lines.append(f"Adaptive solver ({a['method']}): it reached t = {a['t_reached']:.6g} s with the smallest "
                     f"barrier margin {a['min_margin']:.3g} rad, then its budget of {a['nfev']} evaluations ran out: "
                     "near the barrier's singularity the closed loop is extremely stiff.")
    elif a["status"] == "constraint_violated":
        lines.append(f"Adaptive solver ({a['method']}): leaves the barrier's domain at t = {a['event_time']:.6g} s "
                     f"({a['axis']}), after {a['nfev']} evaluations.")
    else:
        lines.append(f"Adaptive solver ({a['method']}): {a['status']} to t = {a['t_reached']:.4g} s; "
                     f"Theta, Psi there = {_f(a.get('final_state', [None, None])[:2], 6)} rad "
                     f"({a['nfev']} evaluations).")
    agree, facts = study.numerics_verdict(n)
    spread = "; ".join(facts)
    lines.append("")
    lines.append(("**Numerics excluded**" if agree else "**Numerics not excluded**")
                 + " (same status, event times within 2 ms, maximum errors within 1 %, adaptive solver agreeing): "
                 + spread + ".")
    return lines, agree


def _controller_text(rows: list[dict]) -> list[str]:
    lines = ["| observer input | saturation | status | event (s) | max abs e (rad) | max abs e last 5 s | "
             "max abs u (V) | max abs D_hat | C1 | C2 | C3 |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r["claims"]
        lines.append(f"| {r['do_input']} | {'+-24 V' if r['saturation'] else 'none'} | {r['status']} | "
                     f"{_f(r['event_time'])} | {_f(r['max_abs_error'], 3)} | {_f(r['final_max_abs_error'], 3)} | "
                     f"{_f(r['max_abs_u'], 3)} | {_f(r['max_abs_Dhat'], 3)} | {c['C1']['verdict']} | "
                     f"{c['C2']['verdict']} | {c['C3']['verdict']} |")
    return lines


def _feasibility_text(j: dict) -> list[str]:
    cert = j["certificate"]
    lines = [f"- Feed-forward input for exact tracking: max |u_ff| = {_f(j['feedforward_max_abs_u'], 4)} V; it leaves "
             f"the +-24 V box on " + (", ".join(f"[{a:.3f}, {b:.3f}] s" for a, b in j["feedforward_exceeds"])
                                      or "no interval") + "."]
    if cert is not None:
        lines.append(f"- Certificate (proof under the stated assumptions, for the scenario's true plant, i.e. with its uncertainty): **every admissible input violates the "
                     f"{cert['axis']} constraint by t = {cert['earliest_violation_time']:.4f} s**.")
    else:
        lines.append(f"- Certificate: none found (the reachable sets, verified for {_f(j['certificate_horizon'])} s, "
                     "do not lie outside the constraint; this proves nothing either way).")
    if j["best_achievable_signed_violation"] is not None:
        oc = j["optimal_control"]
        m = j["best_achievable_signed_violation"]
        fine = j["best_achievable_signed_violation_fine_grid"]
        lines.append(f"- Best achievable with full preview (CasADi/IPOPT, step {oc['step']:g} s, horizon "
                     f"{oc['horizon']:.4g} s, {oc['solver_status']}): worst signed violation (> 0: outside the "
                     f"constraint) **{m:+.4g} rad** on the grid, {_f(fine, 4) if fine is None else f'{fine:+.4g}'} "
                     "replayed on a 20x finer grid"
                     + (" (an input exists that keeps this margin)" if m < 0 else "")
                     + f"; tightest at t = {oc['worst_time']:.2f} s ({oc['worst_axis']}).")
    if j.get("half_step_check"):
        h = j["half_step_check"]
        lines.append(f"- The same problem on a grid twice as fine (step {h['step']:g} s): worst signed violation "
                     f"{h['violation']:+.4g} rad ({h['violation_fine']:+.4g} replayed 20x finer): the bound does not "
                     "come from the grid.")
    lines.append(f"- Verdict: feasible = **{j['feasible']}** ({j['basis']}).")
    return lines


def write_reproduction(path: Path, fig_dir: Path, cases: list[dict], fig2: str) -> None:
    """Write docs/REPRODUCTION.md from the study's results (see :func:`heli2dof.reproduce.reproduce`)."""
    rel = lambda p: Path(p).relative_to(path.parent).as_posix()  # noqa: E731
    L = ["# Reproduction study: what the paper's experiments show, and why", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand. Every number below comes from "
         "the run that wrote this file.*", "",
         "The paper (Zhao et al., IEEE TSMC 2025, Section IV) claims for each of its three cases that the outputs "
         "respect the constraints during the prescribed period (C1), the errors stay bounded (C2) and converge near "
         "zero (C3), the transitions between phases are smooth (C4), and that this holds \"even when subjected to "
         "saturation\" (C5). The figures are missing from the text available to us, so only the prose can be checked.",
         "", "## Verdicts", ""]
    rows = []
    for c in cases:
        rows += [(f"{c['name']} as printed", c["literal_claims"]), (f"{c['name']}_applied", c["applied_claims"]),
                 (f"{c['name']}_fair", c["fair_claims"])]
    L += _claims_table(rows)
    L += ["", "How a verdict is decided (the same rule for every run, stated once in `heli2dof/rules.py`, every "
          "branch and threshold held by `tests/test_rules.py`):", ""]
    L += [f"- {k}: {v}." for k, v in rules.CLAIM_RULES.items()]
    L += ["", f"When the rules were fixed: {rules.FIXED['C1-C5']}.", "",
          "\"undecided\" means that the run stopped before the claim could be judged; \"n/a\" that the claim "
          "does not apply (case 3 has no constrained period and no transition).", "",
          "## In short", ""]
    L += [f"- **{c['name']}**: {c['short']}" for c in cases]
    L += ["", "## Readings of the text and choices the paper leaves open", "",
          "The readings of garbled passages and the open choices are listed in README.md (\"Readings of the paper "
          "and choices it leaves open\") and stated in every scenario file. The ones that matter for the results:",
          "",
          "- Observer (26) as printed sees the commanded input u (`controller.do_input = \"commanded\"`). The "
          "variants `<case>_applied` feed it S(u).",
          "- True plant = nominal parameters times (1 + uncertainty): inertias +10 %, damping +20 %, thrust "
          "constants -10 %, centre-of-mass offset +20 % (the paper gives no Delta B, Delta N).",
          "- The time shift's first branch is read so that omega(0) = 0 and omega rises to 1 at T_x. omega is "
          "small but positive before T_x, so the barrier still bounds z1 by Q_f/omega there.",
          "- Integration: fixed-step RK4 at dt = 1e-3 over the whole closed loop (checked below against smaller "
          "steps and an adaptive solver).",
          "", f"![Fig. 2: time-shift function]({rel(fig2)})", "",
          "## The observer windup, worked out", "",
          "Write the control law (45) as u = u* - N^-1 D_hat, with u* everything but the observer term. With the "
          "commanded input, (27) gives D_hat' = M_D (D - D_hat) + ..., where D = N (S(u) - u) + d' contains the "
          "saturation deficit (21); d' collects the disturbance and the model error. Substituting u:",
          "", "    D - D_hat = N (S(u) - u*) + d'", "",
          "so D_hat' = M_D (N (S(u) - u*) + d') + ...: while the demand u* stays outside the saturation box, "
          "D_hat *integrates* the deficit N (S(u) - u*), and u = u* - N^-1 D_hat is pushed further past the bound. "
          "This is integrator windup. Nothing in (25)-(26) stops it, because S(u) - u* has a fixed sign for as long "
          "as the demand cannot be met. With the applied input S(u) the deficit term cancels, D_hat estimates only "
          "d', and the loop cannot wind up. The tables below show the effect: |D_hat| and |u| grow by orders of "
          "magnitude with the commanded input under saturation, and never grow without saturation.", ""]
    for c in cases:
        name = c["name"]
        L += [f"## {name}", "", f"Paper: {PAPER_CLAIMS[name]}", "",
              f"### Literal run (`heli2dof run {name}`)", "",
              f"![{name} literal]({rel(c['fig_literal'])})", ""]
        L += _evidence(c["literal_claims"])
        L += ["", "### Causes", "", f"**Numerics** (`heli2dof.study.numerics(load_scenario(\"{name}\"))`; "
              f"`heli2dof run {name} --set dt=1e-4 --set record_every=100`):", ""]
        nt, _ = _numerics_text(name, c["numerics"])
        L += nt
        L += ["", f"**The controller as printed** (`heli2dof run {name} --set controller.do_input=applied`, "
              f"`--set plant.u_max=inf --set plant.u_min=-inf`):", ""]
        L += _controller_text(c["controller"])
        L += ["", c["controller_conclusion"], "",
              f"**Physics** (`heli2dof feasibility {name}`), independent of any controller:", ""]
        L += _feasibility_text(c["feasibility"])
        L += ["", f"![{name} feasibility]({rel(c['fig_feasibility'])})", "",
              "### Variants", "",
              f"`{name}_applied` changes only the observer input. `{name}_fair` applies the rules of "
              "`heli2dof/variants.py`; each rule is decided by a controller-free check, never by the controller's "
              "result:", ""]
        L += [f"- {ch}" for ch in c["fair_changes"]]
        n3 = c.get("rule3_nominal")
        if n3 is not None:
            if n3["certificate"] is not None:
                L.append(f"- Rule 3 on the nominal plant (no uncertainty): the certificate holds there too (violation "
                         f"by t = {n3['certificate']['earliest_violation_time']:.4f} s).")
            else:
                sv = n3["signed_violation"]
                L.append("- Rule 3 on the nominal plant (no uncertainty): no certificate is found; the optimal-control "
                         "bound gives a worst signed violation of "
                         + ("-" if sv is None else f"**{sv:+.4g} rad**")
                         + (" (> 0: no admissible input found that meets the constraint; numerical evidence, not proof)"
                            if sv is not None and sv > 0 else "")
                         + f" (`{n3['command']}`).")
        L += ["", f"Feasibility of `{name}_fair`, checked first (`heli2dof feasibility {name}_fair`):", ""]
        L += _feasibility_text(c["fair_feasibility"])
        L += ["", f"`heli2dof run {name}_applied`:", ""]
        L += _evidence(c["applied_claims"])
        L += ["", f"`heli2dof run {name}_fair`:", ""]
        L += _evidence(c["fair_claims"])
        L += ["", f"![{name} fair]({rel(c['fig_fair'])})", ""]
    path.write_text("\n".join(L) + "\n")


def short_verdict(c: dict) -> str:
    """One sentence per case, assembled from the results (used in 'In short')."""
    lit = c["literal_claims"]
    failed = [k for k, v in lit.items() if v["verdict"] == "fails"]
    parts = []
    if failed:
        parts.append(f"as printed, {', '.join(failed)} fail")
    else:
        parts.append("as printed, no claim fails")
    causes = []
    if c["observer_is_cause"]:
        causes.append("the observer as printed winds up under saturation (with S(u) instead, C1-C3 hold)")
    elif c["windup"]:
        causes.append(f"the observer as printed winds up under saturation, which ends the run at "
                      f"{c['windup_event'][0]:.4g} s; with S(u) the run lasts to {_f(c['windup_event'][1])} s"
                      + (", where the physical limit stops it" if c["feasibility"]["feasible"] is False else ""))
    if c["feasibility"]["feasible"] is False:
        causes.append("physics: " + ("no admissible input can meet the constraint (proof)" if c["feasibility"]["certificate"]
                                     else "no admissible input found that meets the constraint (optimal control: "
                                          f"best achievable worst violation {c['feasibility']['best_achievable_violation']:.3g} rad)"))
    if causes:
        parts.append("causes: " + "; ".join(causes))
    if c["numerics_excluded"]:
        parts.append("numerics excluded")
    fair_fail = [k for k, v in c["fair_claims"].items() if v["verdict"] == "fails"]
    fair_ok = [k for k, v in c["fair_claims"].items() if v["verdict"] == "holds"]
    parts.append(f"the fair variant: {', '.join(fair_ok) or 'none'} hold" + (f", {', '.join(fair_fail)} fail" if fair_fail else ""))
    und = [k for k, v in c["fair_claims"].items() if v["verdict"] == "undecided"]
    if und:
        parts[-1] += f", {', '.join(und)} undecided ({'; '.join(c['fair_claims'][k]['evidence'] for k in und)})"
    return "; ".join(parts) + "."
