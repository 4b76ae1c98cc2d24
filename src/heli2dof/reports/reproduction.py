"""docs/REPRODUCTION.md, written from the runs of ``heli2dof reproduce`` (never by hand).

Every number in the document comes from the run that wrote it; every statement names the
command that shows it.
"""

from __future__ import annotations

from pathlib import Path


from ..analysis import rules, study
from ..sim.results import fmt
from ..storage import write_text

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
    elif a["status"] == "barrier_singular":
        lines.append(f"Adaptive solver ({a['method']}): leaves the barrier's domain at t = {a['event_time']:.6g} s "
                     f"({a['axis']}), after {a['nfev']} evaluations.")
    elif a["status"] == "out_of_range":
        lines.append(f"Adaptive solver ({a['method']}): the {a['axis']} angle leaves the rig's range at "
                     f"t = {a['event_time']:.6g} s, after {a['nfev']} evaluations.")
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


def _period_lines(j: dict) -> list[str]:
    """The two verdicts of a feasibility.json block, each over its own period and with its basis."""
    p, f = j["periods"]["prescribed"], j["periods"]["full_tube"]
    out = []
    if p["window"] is None:
        out.append(f"- Prescribed period: none ({p['basis']}).")
    else:
        out.append(f"- Prescribed period [{p['window'][0]:g}, {p['window'][1]:g}] s: feasible = **{p['feasible']}**"
                   + (f" ({p['basis']})." if p["basis"] else "."))
    out.append("- Full tube" + ("" if f["window"] is None else f" [{f['window'][0]:g}, {f['window'][1]:.4g}] s")
               + f" (the rise of omega before T_x and its decay after T_y included): feasible = **{f['feasible']}**"
               + (f" ({f['basis']})." if f["basis"] else "."))
    return out


def _feasibility_text(j: dict) -> list[str]:
    cert = j["certificate"]
    lines = [f"- Plant: {j['plant']}; every statement below is for this one plant.",
             f"- Feed-forward input for exact tracking: max |u_ff| = {_f(j['feedforward_max_abs_u'], 4)} V; it leaves "
             f"the +-24 V box on " + (", ".join(f"[{a:.3f}, {b:.3f}] s" for a, b in j["feedforward_exceeds"])
                                      or "no interval") + "."]
    if cert is not None:
        lines.append("- Reachability certificate (numerical certificate: floating-point interval bounds, under the "
                     "stated assumptions): **every admissible input "
                     f"violates the {cert['axis']} constraint at t = {cert['earliest_violation_time']:.4f} s**.")
    else:
        lines.append(f"- Reachability certificate: none found (the reachable sets, verified for "
                     f"{_f(j['certificate_horizon'])} s, do not lie outside the constraint; this shows nothing either "
                     "way).")
    if j["best_achievable_signed_violation"] is not None:
        oc = j["optimal_control"]
        m = j["best_achievable_signed_violation"]
        fine = j["best_achievable_signed_violation_fine_grid"]
        lines.append(f"- Achievable with full preview over the full tube (CasADi/IPOPT, step {oc['step']:g} s, horizon "
                     f"{oc['horizon']:.4g} s, {oc['solver_status']}): worst signed violation (> 0: outside the "
                     f"constraint) **{m:+.4g} rad** on the grid, {_f(fine, 4) if fine is None else f'{fine:+.4g}'} "
                     "replayed on a 20x finer grid"
                     + (" (an input exists that keeps this margin)" if m < 0 else "")
                     + f"; tightest at t = {oc['worst_time']:.2f} s ({oc['worst_axis']}). This is the violation of "
                     "the input IPOPT found, an upper bound on the best achievable; only a certificate bounds it "
                     "from below.")
    op = j.get("optimal_control_prescribed_period")
    if op is not None:
        lines.append(f"- The same over the prescribed period [{op['period'][0]:g}, {op['period'][1]:g}] s alone: "
                     f"worst signed violation **{op['violation']:+.4g} rad** on the grid, "
                     + ("-" if op["violation_fine"] is None else f"{op['violation_fine']:+.4g}")
                     + f" replayed 20x finer; tightest at t = {op['worst_time']:.2f} s ({op['worst_axis']}).")
    if j.get("half_step_check"):
        h = j["half_step_check"]
        lines.append(f"- The same problem on a grid twice as fine (step {h['step']:g} s): worst signed violation "
                     f"{h['violation']:+.4g} rad ({h['violation_fine']:+.4g} replayed 20x finer): the bound does not "
                     "come from the grid.")
    lines += _period_lines(j)
    if j.get("nominal") is not None:
        lines.append(f"- The same checks for the nominal plant (`heli2dof feasibility {j['scenario']} --nominal`):")
        lines += ["  " + x for x in _feasibility_text(j["nominal"])]
    return lines


def _tight_section(tight: list[dict], rel) -> list[str]:
    """The tight variants: the rule, what it gave for each case, their feasibility and C1-C5."""
    from ..scenario.variants import MU2_LADDER, TIGHT_MARGIN

    L = ["## Tight variants: the constraint binds, and some input keeps it", "",
         "`case1_fair` never comes close to its constraint, so it cannot test what the paper is about. A tight "
         "variant keeps the paper's reference, initial state and bounds, feeds the observer S(u) (rule 1), and "
         f"shortens the decay after T_y to the largest mu_2 of {', '.join(f'{m:g}' for m in MU2_LADDER)} (the "
         "paper's own 0.7 to its 0.03) at which the optimal-control check of the whole tube keeps a margin of "
         f"{TIGHT_MARGIN:g} rad on its grid and on the 20x finer replay (rule 4, "
         "`heli2dof.scenario.variants.tight_variant`; numerical evidence; no controller is run to choose it).", ""]
    for t in tight:
        if "claims" not in t:
            L += [f"- {t['case']}: the rule gives no tight variant ("
                  + ("no prescribed period: T_x = T_y" if t.get("no_period") else
                     "no mu_2 of the ladder keeps the margin: the constraint is out of reach before T_y already")
                  + ")."]
    for t in tight:
        if "claims" not in t:
            continue
        m = t["metrics"]
        L += ["", f"### {t['name']}", ""]
        L += [f"- {ch}" for ch in t.get("changes") or ()]
        L += ["", f"Feasibility (`heli2dof feasibility {t['name']}`):", ""]
        L += _feasibility_text(t["feasibility"])
        L += ["", f"`heli2dof run {t['name']}`: status {m['status']}"
              + ("" if m.get("first_violation_time") is None else
                 f", the barrier's domain left at t = {m['first_violation_time']:.4g} s ({m['violation_axis']})")
              + ":", ""]
        L += _evidence(t["claims"])
        if t.get("fig_run"):
            L += ["", f"![{t['name']}]({rel(t['fig_run'])})"]
        L.append("")
    return L


def write_reproduction(path: Path, fig_dir: Path, cases: list[dict], fig2: str, tight: list[dict] = ()) -> None:
    """Write docs/REPRODUCTION.md from the study's results (see :func:`heli2dof.reports.reproduce.reproduce`);
    ``tight``: the tight variants (one entry per case; those the rule gives carry their claims)."""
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
    rows += [(t["name"], t["claims"]) for t in tight if "claims" in t]
    L += _claims_table(rows)
    L += ["", "How a verdict is decided (the same rule for every run, stated once in `heli2dof/analysis/rules.py`, every "
          "branch and threshold held by `tests/test_rules.py`):", ""]
    L += [f"- {k}: {v}." for k, v in rules.CLAIM_RULES.items()]
    L += ["", f"When the rules were fixed: {rules.FIXED['C1-C5']}.", "",
          "\"undecided\" means that the run stopped before the claim could be judged; \"n/a\" that the claim "
          "does not apply (case 3 has no constrained period and no transition).", "",
          "## In short", ""]
    L += [f"- **{c['name']}**: {c['short']}" for c in cases]
    L += ["", "## Readings of the text and choices the paper leaves open", "",
          "The readings of garbled passages and the open choices are listed on the page "
          "[Readings of the paper](science/readings.md) and stated in every scenario file. The ones that matter for the results:",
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
        L += ["", "### Causes", "", f"**Numerics** (`heli2dof.analysis.study.numerics(load_scenario(\"{name}\"))`; "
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
              "`heli2dof/analysis/variants.py`; each rule is decided by a controller-free check, never by the controller's "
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
    if tight:
        L += _tight_section(list(tight), rel)
    if all("theory" in c for c in cases):
        L += theory_section(cases)
    write_text(path, "\n".join(L) + "\n")


def _cond_cell(c: dict) -> str:
    return f"{c['actual']:.4g} vs {c['required']:.4g}: " + ("holds" if c["holds"] else "**fails**")


def theory_section(cases: list[dict]) -> list[str]:
    """The section "What Theorem 1 guarantees" and the window certificates (issue 11, parts 1-2):
    the conditions (57) as derived (:func:`_theory_intro`), their table (:func:`_conditions_rows`) and
    summary (:func:`_conditions_summary`), the radii where they hold (:func:`_bounds_lines`), the
    contradiction where a run meeting them fails (:func:`_contradiction_lines`), then the windows."""
    runs = []
    for c in cases:
        runs += [(f"{c['name']} as printed", c["theory"]["literal"]), (f"{c['name']}_fair", c["theory"]["fair"])]
    L = _theory_intro(runs[0][1]["free_constants"]) + _conditions_rows(runs) + _conditions_summary(runs)
    L += _bounds_lines(runs) + _contradiction_lines(cases)
    L += ["Where (57) holds and the run stays bounded, compare the radii with the measured errors above: the theorem "
          "is a boundedness statement, not a performance bound.", ""]
    return L + windows_section(cases)


def _theory_intro(fc: dict) -> list[str]:
    """The readings of (57) adopted, the free constants, and the header of the conditions table."""
    return ["## What Theorem 1 guarantees", "",
         f"`heli2dof theory <scenario>` (`heli2dof.analysis.theory`). Theorem 1 states that under the gain "
         "conditions (57) the closed-loop signals are semiglobally uniformly bounded and the errors enter "
         "the sets (58)-(62) of radius sqrt(N), N = 2 (V3(0) + C/a). The conditions are derived here from the proof "
         "(47)-(56), not copied; the readings adopted where the print is garbled:", "",
         "- (a) e1: lambda_min(k1) > 0.",
         "- (b) e2: lambda_min(k2) > (1/tau + 1)/2, reading \"1/tau + I\" of (54)/(57) as (1/tau) I + I; from "
         "-e2'k2e2 in (47) and the Young bounds (50), (51).",
         "- (c) W~: sigma_W > 1/Xi, from (53) and (31).",
         "- (d) D~: lambda_min(M_D) > (1 + Xi Upsilon^2)/2, from (30) (read as the bound on D~'D', the printed "
         "D~'D~' being a typo), (31) and (32), with ||H(X)|| <= Upsilon.",
         "- (e) rho: 1/tau > 1. V3 contains rho'rho' = -|rho|^2/tau + rho'Y (41); with (50), (52) this leaves "
         "-(1/(2 tau) - 1/2)|rho|^2. The print's factor (e2' - rho) in (49) and its last condition "
         "lambda_min[(1/tau + I)/2] > 0 (true for every tau > 0) follow from neither sign; the reading adopted is "
         "(e2 + rho)'.",
         "",
         "The free constants are chosen to make (57) as easy to meet as possible: Upsilon is the smallest bound on "
         f"||H(X)|| over R^8 for the paper's network (32 collinear centres, iota^2 = 16): **Upsilon = {fc['Upsilon']:.4g}** "
         f"(Upsilon^2 = {fc['Upsilon_squared']:.4g}; the crude bound sqrt(32) = 5.657). (c) and (d) together need "
         f"Xi in (1/sigma_W, (2 lambda_min(M_D) - 1)/Upsilon^2), non-empty iff lambda_min(M_D) > (1 + Upsilon^2/sigma_W)/2 "
         f"= {fc['M_D_needed_for_any_Xi']:.4g}; within it Xi = {fc['Xi']:.4g} maximises the decay rate a of (55). "
         "W* = 0 (any fixed W* satisfies (19)), so W~ = W_hat.", "",
         "| run | (a) k1 > 0 | (b) k2 > (1/tau + 1)/2 | (c) sigma_W > 1/Xi | (d) M_D > (1 + Xi Upsilon^2)/2 | "
         "(e) 1/tau > 1 | guaranteed | (57) with the paper's Xi = 1 |", "|---|---|---|---|---|---|---|---|"]


def _conditions_rows(runs: list) -> list[str]:
    """One row per run: each condition of (57), the verdict, the conditions with the paper's Xi = 1."""
    L = []
    for name, j in runs:
        cs = j["conditions"]
        pj = j["conditions_with_paper_xi"]
        pf = [c["name"] for c in pj["conditions"] if not c["holds"]]
        L.append(f"| {name} | " + " | ".join(_cond_cell(c) for c in cs) + f" | **{j['guaranteed']}** | "
                 + ("all hold" if not pf else "fails: " + ", ".join(f"{c['name']} ({c['actual']:.4g} vs "
                                                                      f"{c['required']:.4g})" for c in pj["conditions"]
                                                                      if not c["holds"])) + " |")
    return L


def _conditions_summary(runs: list) -> list[str]:
    """Where (57) holds and where it fails, and what fails with the paper's own constants."""
    ok = [n for n, j in runs if j["guaranteed"]]
    not_ok = [f"{n} ({', '.join(c['name'] for c in j['conditions'] if not c['holds'])})" for n, j in runs
              if not j["guaranteed"]]
    paper_fail = [c for c in runs[0][1]["conditions_with_paper_xi"]["conditions"]
                  if all(not next(d for d in j["conditions_with_paper_xi"]["conditions"] if d["name"] == c["name"])["holds"]
                         for _, j in runs)]
    return ["", "Each cell: the scenario's value vs the value it must exceed. (57) depends on the gains only. It holds for "
          + (", ".join(ok) or "no run") + "; it fails for " + (", ".join(not_ok) or "no run")
          + ": for those Theorem 1 promises nothing, in particular not the constraint. With the paper's own Xi = 1, "
          + ("; ".join(f"{c['name']} fails in every run (it needs {c['required']:.4g})" for c in paper_fail)
             if paper_fail else "no condition fails in every run")
          + ": the paper's own constants do not meet its theorem's conditions.", ""]


def _bounds_lines(runs: list) -> list[str]:
    """For each run that (57) guarantees: the decay rate, the radii of (58)-(62) and the measured errors."""
    L = []
    for name, j in runs:
        b = j["bounds"]
        if b is None:
            continue
        sets = b["sets"]
        L.append(f"- **{name}** (guaranteed): a = {b['a']:.4g}, with the constants sampled along the run "
                 f"(D_bar = {b['D_bar_run']:.4g}, Y_bar = {b['Y_bar_run']:.4g}, under-estimates of the theorem's) "
                 f"C = {b['C']:.4g}, V3(0) = {b['V3_0']:.4g}: radius sqrt(N) = {sets['e1']['radius']:.4g} for e1, e2, "
                 f"D~, {sets['W']['radius']:.4g} for W~; measured max ||e1|| = {sets['e1']['measured_max']:.3g}, "
                 f"||e2|| = {sets['e2']['measured_max']:.3g}, ||D~|| = {sets['D']['measured_max']:.3g}, "
                 f"||W~|| = {sets['W']['measured_max']:.3g}; run {b['run_status']}"
                 + (f" at t = {b['run_event_time']:.4g} s" if b["run_event_time"] is not None else "") + ".")
        extra = [n for n in j["notes"] if n.startswith("the proof is written")]
        L += [f"  {n}." for n in extra]
    return L


def _contradiction_lines(cases: list[dict]) -> list[str]:
    """A case as printed that meets (57) and whose run still fails: the theorem's premise that fails."""
    L = []
    contra = [(c, c["theory"]["literal"]) for c in cases if c["theory"]["literal"]["bounds"] is not None
              and c["theory"]["literal"]["bounds"]["run_status"] != "completed"]
    if contra:
        parts = []
        for c, j in contra:
            cert = c["feasibility"]["certificate"]
            parts.append(f"{c['name']} as printed meets (57), yet its run ends {j['bounds']['run_status']} at t = "
                         f"{j['bounds']['run_event_time']:.4g} s"
                         + (", and the reachability certificate (numerical certificate) "
                            f"shows that every admissible input violates its constraint at t = "
                            f"{cert['earliest_violation_time']:.4g} s" if cert else ""))
        L += ["", "; ".join(parts) + ". The theorem's conclusion (a bounded e1 = xi, hence the constraint) cannot hold "
              "there, so a premise fails: the boundedness the proof asserts and never establishes, ||D'|| <= D_bar with "
              "D = N delta(u) + ... (21) and ||Y|| <= Y_bar 'on a compact set', both taken for granted along a "
              "trajectory that the saturation makes impossible.", ""]
    return L


def windows_section(cases: list[dict]) -> list[str]:
    """The section on the window certificates: the table, what case 1's shows over which period, the nominal plant."""
    L = ["## A numerical certificate at the transitions (case 1 and the others)", "",
          "`heli2dof.analysis.convexity.window_certificate`. The reachability certificate starts from t = 0 and is "
          "useless after half a second. This one argues by contradiction over a window [T - 1, T + 1] around each "
          "transition T, and over [T_y - 2, T_y], which lies inside the prescribed period: *suppose* "
          "-Q_g < omega z < Q_f holds there on both axes. Then (i) the rates lie in a box "
          "that damping makes invariant from rest; (ii) interval arithmetic over (6)-(7) on every 2 ms cell, over "
          "the positions the tube allows, those rates, the saturation box and the scenario's d(t), bounds z'' = "
          "x'' - x_d''; (iii) Taylor's formula between any two grid times inside the tube bounds z' tighter, which "
          "tightens (ii), iterated; (iv) a Green's-function (convexity) test on every triple t0 < tm < t1. An empty "
          "velocity bound or a failed test contradicts the supposition. With the tube widened by delta, a "
          "contradiction shows that *every* admissible input violates the constraint by more than delta; the "
          "largest such delta is found by bisection. Beside it, the window's optimum (numerical): the smallest worst "
          "violation over admissible inputs *and* every start in the tube at T - 1. `heli2dof feasibility SCENARIO "
          "--windows` runs the same certificates from the command line and then rests its verdict on them.", "",
          "A window that reaches past T_y (or starts before T_x) speaks about the full tube only: the violation it "
          "finds may lie in the decay (or the rise) of omega. It is a numerical certificate, not a proof (see the "
          "assumptions below).", "",
          "| case | window | window (s) | inside [T_x, T_y] | certified | certified: every admissible input violates "
          "by more than | window optimum (evidence) |", "|---|---|---|---|---|---|---|"]
    for c in cases:
        for w in c["theory"]["windows"]:
            pv = w["proved_violation"]
            L.append(f"| {c['name']} | {w['transition']} | [{w['window'][0]:g}, {w['window'][1]:g}] | "
                     f"{'yes' if w['inside_period'] else 'no'} | "
                     f"{'**yes**' if w['certified'] else 'no'} | " + ("-" if pv is None else f"**{pv:.4g} rad**")
                     + f" | {w['window_optimum']['violation']:+.4g} rad ({w['window_optimum']['solver_status']}) |")
    c1 = next((c for c in cases if c["name"] == "case1"), None)
    if c1 is not None:
        ws = {w["transition"]: w for w in c1["theory"]["windows"]}
        ty, tx = ws.get("T_y"), ws.get("T_x")
        inside = ws.get("before T_y")
        per = c1["feasibility"]["periods"]
        if ty is not None and ty["certified"]:
            L += ["", f"**What the case-1 certificate shows, and what it does not.** Every admissible input, for the "
                  f"scenario's true plant and d(t), leaves -Q_g < omega z < Q_f by more than "
                  f"{ty['proved_violation']:.4g} rad somewhere in [{ty['window'][0]:g}, {ty['window'][1]:g}] s "
                  f"(numerical certificate). That window reaches past T_y = {c1['T_y']:g} s "
                  f"into the decay of omega (mu_2 = {c1['mu_2']:g}), and the optimal-control check puts the worst "
                  f"point there too: achievable {c1['feasibility']['best_achievable_violation']:.3g} rad at t = "
                  f"{c1['feasibility']['optimal_control']['worst_time']:.4g} s (over this window alone "
                  f"{ty['window_optimum']['violation']:.4g} rad). The physics: in the window the reference "
                  f"accelerates at up to {ty['xdd_max'][0]:.3g} / {ty['xdd_max'][1]:.3g} rad/s^2 (pitch / yaw) while "
                  f"the input box moves the plant's acceleration over a half-range of at most "
                  f"{ty['authority'][0]:.3g} / {ty['authority'][1]:.3g} rad/s^2, and the tube, at least "
                  f"{ty['tube_width_min']:.3g} rad wide, bounds how far ahead of the reference the plant may start."
                  + ("" if inside is None else
                     f" The window [{inside['window'][0]:g}, {inside['window'][1]:g}] s, which ends at T_y, is "
                     + ("certified as well." if inside["certified"] else
                        f"not certified, and its optimum is {inside['window_optimum']['violation']:+.4g} rad "
                        "(< 0: an input keeps the constraint there)."))
                  + f" Over the prescribed period the verdict is feasible = **{per['prescribed']['feasible']}** "
                  f"({per['prescribed']['basis']}); over the full tube **{per['full_tube']['feasible']}** "
                  f"({per['full_tube']['basis']}). So what is shown is not that the paper's claim over "
                  f"[{per['prescribed']['window'][0]:g}, {per['prescribed']['window'][1]:g}] s is physically "
                  "impossible, but that no controller that keeps the barrier finite (which needs the tube wherever "
                  "omega > 0) can run case 1 as printed through the decay after T_y."
                  + (f" With a shorter decay the whole tube is feasible: `{c1['tight_name']}` (mu_2 = "
                     f"{c1['tight_mu_2']:g}, section \"Tight variants\")." if c1.get("tight_name") else "")]
            nw = c1.get("nominal_windows")
            nf = c1["feasibility"].get("nominal")
            if nf is not None:
                nty = next((w for w in nw or () if w["transition"] == "T_y"), None)
                nrun = c1.get("nominal_run")
                L += ["", "**The nominal plant** (no uncertainty; `heli2dof feasibility case1 --nominal --windows`): "
                      f"achievable worst violation over the full tube {nf['best_achievable_violation']:.3g} rad (at t = "
                      f"{nf['optimal_control']['worst_time']:.4g} s)"
                      + ("" if nty is None else
                         (f"; the window certificate on [{nty['window'][0]:g}, {nty['window'][1]:g}] s: every "
                          f"admissible input violates by more than {nty['proved_violation']:.4g} rad (numerical "
                          "certificate)" if nty["certified"] else
                          f"; no window certificate on [{nty['window'][0]:g}, {nty['window'][1]:g}] s"))
                      + f"; prescribed period: feasible = **{nf['periods']['prescribed']['feasible']}** "
                      f"({nf['periods']['prescribed']['basis']}); full tube: "
                      f"**{nf['periods']['full_tube']['feasible']}** ({nf['periods']['full_tube']['basis']})"
                      + ("" if nrun is None else
                         f". The proposed controller on the nominal plant: status {nrun['status']}"
                         + ("" if nrun["event_time"] is None else f" at t = {nrun['event_time']:.4g} s")) + "."]
        if tx is not None and not tx["certified"]:
            m = tx["axes"]
            L += ["", f"At T_x no certificate of this kind can exist for this window (numerical evidence): the window "
                  f"optimum is "
                  f"{tx['window_optimum']['violation']:+.4g} rad (< 0: from a suitable state in the tube an input "
                  "keeps the constraint over the whole window), and the convexity test's best margins are "
                  + ", ".join(f"{k} {v['margin']:+.3g} rad" for k, v in m.items()) + " (> 0 would certify)."]
    L += ["", "Assumptions: the scenario's true plant is exact, the applied input lies in the saturation box, the "
          "disturbance is the scenario's d(t) (the optimal-control bound's assumption; with any disturbance bounded "
          "by its amplitude, as the reachability certificate assumes, "
          "`window_certificate(..., disturbance_model=\"bounded\")`). The known functions of time (x_d and its "
          "derivatives, omega, Q_f, Q_g, d) are enclosed on each cell from a 10 times finer grid widened by a "
          "curvature term, and the interval arithmetic is in floating point without outward rounding: so this is a "
          "numerical certificate, not a proof. Each verdict is for the plant named (the scenario's true plant, "
          "or the nominal plant where it is said). Tests: `tests/test_convexity.py` (closed "
          "forms of steps (iii) and (iv), the invariant box, random and tracking admissible inputs all violating "
          "by more than the certified amount, the certified amount below the window optimum).", ""]
    return L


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
        per = c["feasibility"]["periods"]
        causes.append(f"physics: no admissible input keeps the full tube, rise and decay included "
                      f"({per['full_tube']['basis']}); over the prescribed period alone feasible = "
                      f"{per['prescribed']['feasible']} ({per['prescribed']['basis']})")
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
