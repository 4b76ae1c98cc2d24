"""``heli2dof reproduce``: the paper's experiments and the studies, in one run.

Writes into ``out`` (default ``results/``): ``fig2_time_shift.png/.pdf`` (Fig. 2); one
folder per case as printed (``case1/`` ... with the files of ``heli2dof run`` and a
``feasibility/`` folder with the files of ``heli2dof feasibility``); the variants
``case1_applied/``, ``case1_fair/`` ..., the tight variants ``case1_tight/`` ...; the second rig's ``quanser_case1_fair/``; and
``summary.md`` with one metrics row per run. Into ``docs`` (default ``docs/``):
``REPRODUCTION.md``, ``COMPARISON.md`` (Fig. 6 and 7, ablations, PID and LQR; its runs go
to ``out/compare_*``), ``REALISM.md`` (the rig-realism study; ``out/realism/``) and
``BEYOND.md`` (optimal-control bound, proposed, MPC, PID, LQR; ``out/beyond.json``) and
``RIG.md`` (the controllers in real time on the digital twin; ``out/rig/``), with
the figures they show (``docs/figures/``), regenerated from these runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

CASES = ("case1", "case2", "case3")
DOC_DPI = 70


def _save_doc_figure(fig, path: Path) -> Path:
    from .plots import save

    save(fig, path, formats=("png",), dpi=DOC_DPI)
    return path.with_suffix(".png")


def tight_names() -> list[str]:
    """The shipped tight variants (``<case>_tight``) of :data:`CASES`, in order."""
    from ..scenario import files as scenario

    have = scenario.shipped()
    return [f"{n}_tight" for n in CASES if f"{n}_tight" in have]


def _feasibility(sc, out: Path, log, nominal: bool = False):
    import matplotlib.pyplot as plt

    from ..analysis.feasibility import check
    from .plots import FEASIBILITY_FILES, write_feasibility
    from ..storage import OutputFolder

    with OutputFolder(out, FEASIBILITY_FILES, what="output folder"):
        rep = check(sc, nominal=nominal)
        j, fig = write_feasibility(rep, out)
    log(f"{sc.name}: feasible = {j['feasible']} ({j['basis']}); wrote {out}")
    return rep, j, fig, plt


#: The files reproduce writes at the top of ``out``; the folder is marked incomplete until summary.md is written.
TOP_FILES = ("fig2_time_shift.png", "fig2_time_shift.pdf", "summary.md")


def check_request(out: Path, docs: Path | None, overrides=()) -> list:
    """Before any work: every scenario loads with ``overrides`` and stays within the limits,
    and ``out`` and ``docs`` are usable folders. Returns the loaded scenarios."""
    from ..sim.limits import check_feasibility_request, check_resources
    from ..scenario import files as scenario
    from ..storage import check_creatable

    scs = []
    for variant in (*(v for name in CASES for v in (name, f"{name}_applied", f"{name}_fair")), *tight_names(),
                    "quanser_case1_fair"):
        sc = scenario.load(variant, overrides)
        check_resources(sc)
        check_feasibility_request(sc)
        scs.append(sc)
    check_creatable(out, "--out")
    if docs is not None:
        check_creatable(docs, "--docs")
    return scs


def reproduce(out: Path, overrides=(), log: Callable[[str], None] = print, docs: Path | None = Path("docs")) -> dict:
    """Run Fig. 2, cases 1-3 as printed, their causes, feasibility and variants; write the docs.

    Returns the per-case study results. With ``docs=None`` no document is written.
    """
    from ..storage import OutputFolder, write_text

    overrides = list(overrides)
    check_request(out, docs, overrides)
    with OutputFolder(out, TOP_FILES, what="--out") as folder, folder.writing():
        return _reproduce(out, overrides, log, docs, write_text)


def _reproduce(out: Path, overrides, log, docs, write_text) -> dict:
    import matplotlib.pyplot as plt

    from . import plots

    fig_dir = docs / "figures" if docs is not None else None
    if fig_dir is not None:
        fig_dir.mkdir(parents=True, exist_ok=True)
    fig = plots.plot_time_shift(out / "fig2_time_shift")
    fig2 = _save_doc_figure(fig, fig_dir / "fig2_time_shift") if fig_dir else None
    plt.close(fig)
    log(f"fig2: wrote {out}/fig2_time_shift.png")

    rows: list[dict] = []
    cases = [_case(name, out, overrides, log, fig_dir, rows) for name in CASES]
    tight = _tight_variants(out, overrides, log, fig_dir, rows, cases)
    rows.append(_second_rig(out, overrides))
    _write_summary(out, overrides, rows, write_text)
    log(f"summary: wrote {out}/summary.md")
    if docs is not None:
        _write_studies(docs, out, overrides, log, fig_dir, cases, fig2, tight)
    return {c["name"]: c for c in cases}


def _case(name: str, out: Path, overrides, log, fig_dir, rows: list) -> dict:
    """Case ``name`` as printed, its numerics, controller table and feasibility, then its
    applied-input and fair variants: the case's part of REPRODUCTION.md (``rows``: its runs' metrics)."""
    import matplotlib.pyplot as plt

    from ..analysis import study, theory
    from ..scenario import files as scenario
    from ..analysis import variants
    from ..sim.results import run_scenario
    from . import plots
    from .reproduction import short_verdict

    sc = scenario.load(name, overrides)
    r, m = run_scenario(sc, out / name)
    rows.append(m)
    c = {"name": name, "literal_claims": study.claims(r)}
    if fig_dir:
        f = plots.plot_run(r)
        c["fig_literal"] = _save_doc_figure(f, fig_dir / f"{name}_literal")
        plt.close(f)
    log(f"{name}: numerics (smaller steps, adaptive solver) ...")
    c["numerics"] = study.numerics(sc)
    c["controller"] = study.controller_table(sc)
    # the nominal plant beside the true one where the true plant's full tube is out of reach
    rep, j, f, _ = _feasibility(sc, out / name / "feasibility", log, nominal=name == "case1")
    if j["feasible"] is False and j["certificate"] is None:
        # the verdict rests on the optimal-control bound alone: check it does not depend on the grid
        from ..analysis.feasibility import best_achievable

        half = best_achievable(sc, step=rep.optimal["step"] / 2)
        j = {**j, "half_step_check": {"step": half["step"], "violation": half["violation"],
                                       "violation_fine": half["violation_fine"]}}
        log(f"{name}: optimal-control bound at step {half['step']:g} s: {half['violation']:.5g} rad")
    c["feasibility"] = j
    c["T_y"], c["mu_2"] = sc.constraint.T_y, sc.constraint.mu_2
    if name == "case1":  # the nominal plant beside the true one: its window certificates and its run
        from ..analysis.convexity import transition_certificates
        from ..sim.simulate import simulate

        nom = variants.nominal_plant(sc)
        c["nominal_windows"] = transition_certificates(nom)
        rn = simulate(nom)
        c["nominal_run"] = {"status": rn.status, "event_time": rn.event_time}
    if fig_dir:
        c["fig_feasibility"] = _save_doc_figure(f, fig_dir / f"{name}_feasibility")
    plt.close(f)

    fair_rule, changes = variants.fair_variant(sc)
    applied = scenario.load(f"{name}_applied", overrides)
    fair = scenario.load(f"{name}_fair", overrides)
    if not overrides and fair != fair_rule:
        raise RuntimeError(f"the shipped {name}_fair.toml differs from what the rules in variants.py give; "
                           "regenerate it")
    c["fair_changes"] = changes
    c["rule3_nominal"] = variants.rule3_nominal_check(sc, fair) if not overrides else None
    ra, ma = run_scenario(applied, out / applied.name)
    rf, mf = run_scenario(fair, out / fair.name)
    rows += [ma, mf]
    c["applied_claims"], c["fair_claims"] = study.claims(ra), study.claims(rf)
    _, jf, f, _ = _feasibility(fair, out / fair.name / "feasibility", log)
    plt.close(f)
    c["fair_feasibility"] = jf
    c["theory"] = theory.case_report(sc, r, fair, rf)  # Theorem 1 (57)-(62) and the window certificates
    if fig_dir:
        f = plots.plot_run(rf)
        c["fig_fair"] = _save_doc_figure(f, fig_dir / f"{name}_fair")
        plt.close(f)
    c.update(_conclusions(c))
    c["short"] = short_verdict(c)
    return c


def _tight_variants(out: Path, overrides, log, fig_dir, rows: list, cases: list[dict]) -> list[dict]:
    """The tight variants: the paper's reference, the constraint binding, mu_2 by rule 4
    (``variants.tight_variant``); each case of ``cases`` learns the name and mu_2 of its own."""
    import matplotlib.pyplot as plt

    from ..analysis import study
    from ..analysis.feasibility import best_achievable
    from ..scenario import files as scenario
    from ..analysis import variants
    from ..sim.results import run_scenario
    from . import plots

    tight = []
    for name in CASES:
        t = {"case": name, "name": f"{name}_tight"}
        if not overrides:
            rule = variants.tight_variant(scenario.load(name), best_achievable)
            shipped = f"{name}_tight" in tight_names()
            if (rule is None) == shipped or (rule is not None and rule[0] != scenario.load(f"{name}_tight")):
                raise RuntimeError(f"the shipped {name}_tight.toml differs from what variants.tight_variant gives; "
                                   "regenerate it")
            t["changes"] = None if rule is None else rule[1]
        con = scenario.load(name, overrides).constraint
        t["no_period"] = not con.T_y > con.T_x
        if f"{name}_tight" in tight_names():
            tv = scenario.load(f"{name}_tight", overrides)
            rt, mt = run_scenario(tv, out / tv.name)
            rows.append(mt)
            t["claims"] = study.claims(rt)
            t["metrics"] = mt
            _, t["feasibility"], f, _ = _feasibility(tv, out / tv.name / "feasibility", log)
            if fig_dir:
                t["fig_feasibility"] = _save_doc_figure(f, fig_dir / f"{tv.name}_feasibility")
            plt.close(f)
            if fig_dir:
                f = plots.plot_run(rt)
                t["fig_run"] = _save_doc_figure(f, fig_dir / tv.name)
                plt.close(f)
        tight.append(t)
    for c in cases:
        tv = next((t for t in tight if t["case"] == c["name"] and "claims" in t), None)
        if tv is not None:
            c["tight_name"], c["tight_mu_2"] = tv["name"], scenario.load(tv["name"], overrides).constraint.mu_2
    return tight


def _second_rig(out: Path, overrides) -> dict:
    """Case 1 on the Quanser 2-DOF Helicopter, by the rules of ``variants.quanser_fair``: its metrics."""
    from ..scenario import files as scenario
    from ..analysis import variants
    from ..sim.results import run_scenario

    quanser = scenario.load("quanser_case1_fair", overrides)
    if not overrides and quanser != variants.quanser_fair(scenario.load("case1"))[0]:
        raise RuntimeError("the shipped quanser_case1_fair.toml differs from what variants.quanser_fair gives; "
                           "regenerate it")
    _, mq = run_scenario(quanser, out / quanser.name)
    return mq


def _write_summary(out: Path, overrides, rows: list[dict], write_text) -> None:
    from ..sim.results import summary_table

    lines = ["# heli2dof reproduce: summary", "",
             "Each row comes from `heli2dof run <scenario>` on the shipped scenario"
             + (f" with `--set {' --set '.join(overrides)}`" if overrides else "") + ".",
             "Errors are the tracking errors z1 = x1 - x_d (rad); 'saturated share' is the fraction of",
             "samples with the commanded input beyond a bound. A run that did not complete (its barrier",
             "became singular, an angle left the rig's range, or it diverged) stops there: its metrics cover",
             "the simulated part only and it is a failure. 'constraint met' says whether -Q_g < e1 < Q_f held",
             "at every plant step of [T_x, T_y) (empty: undecided, or no constrained period), whatever the",
             "status. See docs/REPRODUCTION.md for the study.",
             "", summary_table(rows)]
    write_text(out / "summary.md", "\n".join(lines))


def _write_studies(docs: Path, out: Path, overrides, log, fig_dir, cases, fig2, tight) -> None:
    """REPRODUCTION.md, then the comparison, realism, beyond, rig and robustness studies."""
    from .comparison import write_comparison
    from .reproduction import write_reproduction
    from .robustness import write_robustness

    write_reproduction(docs / "REPRODUCTION.md", fig_dir, cases, fig2, tight=tight)
    log(f"study: wrote {docs}/REPRODUCTION.md")
    write_comparison(docs, out, log=log, overrides=overrides)
    if not overrides:  # the realism study runs the shipped fair variants as they are
        from .beyond import write_beyond
        from .realism import write_realism
        from .rig import write_rig

        write_realism(docs, out / "realism", log=log)
        write_beyond(docs, out, log=log)
        write_rig(docs, out / "rig", log=log)
    write_robustness(docs, out, log=log, overrides=overrides)


def _conclusions(c: dict) -> dict:
    """Which causes the numbers point to, and the sentence that says so."""
    from ..analysis import study

    numerics_ok, _ = study.numerics_verdict(c["numerics"])
    tab = {(r["do_input"], r["saturation"]): r for r in c["controller"]}
    cs, aps = tab[("commanded", True)], tab[("applied", True)]
    cu, au = tab[("commanded", False)], tab[("applied", False)]
    score = lambda r: sum(r["claims"][k]["verdict"] == "holds" for k in ("C1", "C2", "C3"))  # noqa: E731
    observer_cause = score(aps) > score(cs)
    windup = max(cs["max_abs_u"]) > 10 * max(aps["max_abs_u"])
    text = (f"With the commanded input under saturation, max |D_hat| = {max(cs['max_abs_Dhat']):.3g} and max |u| = "
            f"{max(cs['max_abs_u']):.3g} V; with the applied input, {max(aps['max_abs_Dhat']):.3g} and "
            f"{max(aps['max_abs_u']):.3g} V. Without saturation the two inputs give the same run (S(u) = u): "
            f"{cu['status']}, max |e| = {max(cu['max_abs_error']):.3g} rad, last 5 s {max(cu['final_max_abs_error']):.3g} "
            f"rad, with commands up to {max(cu['max_abs_u']):.3g} V. ")
    if observer_cause:
        text += ("**The observer as printed is a cause**: feeding it S(u) makes "
                 f"{score(aps) - score(cs)} more of C1-C3 hold under the same saturation.")
    elif windup:
        text += ("The observer as printed winds up (the command grows far past the bound), but feeding it S(u) "
                 "does not make more of C1-C3 hold here: another cause remains.")
    else:
        text += "The observer input is not what decides this case."
    c1 = lambda r: r["claims"]["C1"]["verdict"]  # noqa: E731 - from the true constraint, not the status
    if au["status"] == "completed" and c1(au) == "holds" and c1(aps) != "holds":
        text += (" Without saturation the method completes and meets the constraint; with +-24 V it does not "
                 f"(C1 {c1(aps)}, the run {aps['status']}): see Physics.")
    return {"numerics_excluded": numerics_ok, "observer_is_cause": observer_cause, "controller_conclusion": text,
            "windup": windup, "windup_event": (cs["event_time"], aps["event_time"])}
