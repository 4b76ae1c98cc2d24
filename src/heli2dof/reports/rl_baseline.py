"""The safe RL baseline in docs/BEYOND.md: the shipped ``rl`` policy against the proposed
controller on the same draws, with safe-control-gym's safety metrics.

Evaluation: on each scenario with a shipped policy (:data:`SCENARIOS`), the printed start and
the paired draws of rule ``dominance_runs`` (:func:`heli2dof.reports.comparison.draw_scenarios`:
starts within the bound and disturbance phases), each run once by both controllers; the
safety metrics of :mod:`heli2dof.analysis.safety_metrics` over those runs, where a run that
stopped (out of the rig's range, diverged) counts as a failure as in every success rate of the
reports; and rule ``dominance_runs`` (exact McNemar on success, Wilcoxon signed-rank on IAE,
energy and variation of S(u)) for the proposed controller against ``rl``.
"""

from __future__ import annotations

import numpy as np

from ..analysis.safety_metrics import safety_summary

#: The scenarios on which the RL baseline is evaluated (each needs a shipped policy).
SCENARIOS = ("case1_fair", "case3_fair")
#: The two controllers, first the reference of the paired rule.
PAIR = ("proposed", "rl")


def study(scenarios=SCENARIOS, base_overrides: dict | None = None, log=print) -> dict:
    """Run :data:`PAIR` on the printed start and every draw of each scenario that has a policy."""
    from ..analysis import rules
    from ..analysis.compare import run_all
    from ..controllers.rl import has_policy, load_policy, shipped_policy_path
    from ..scenario import load, override
    from .comparison import draw_scenarios

    out: dict = {"scenarios": {}, "skipped": []}
    for name in scenarios:
        sc = load(name)
        if base_overrides:
            sc = override(sc, base_overrides)
        if not has_policy(sc):
            out["skipped"].append(name)
            log(f"beyond: no shipped RL policy for {name}; skipped")
            continue
        meta = load_policy(shipped_policy_path(sc)).meta
        runs = [("printed start", sc)] + [(f"draw {d['k']}", d["scenario"]) for d in draw_scenarios(sc)]
        per = {c: [] for c in PAIR}
        for label, s in runs:
            for row in run_all(s, list(PAIR), log=lambda m: None):
                m = row["metrics"]
                per[row["controller"]].append({
                    "run": label, "status": row["status"],
                    "metrics": None if m is None else {k: m[k] for k in (
                        "status", "worst_violation", "violation_steps", "rmse", "iae", "control_energy",
                        "total_variation_u", "constraint_met", "max_abs_error_constrained")}})
        completed = {c: [x["metrics"] if x["status"] == "completed" else None for x in per[c]] for c in PAIR}
        outcome, detail = rules.dominance_runs(completed[PAIR[0]][1:], completed[PAIR[1]][1:])
        out["scenarios"][name] = {
            "runs": per, "safety": {c: _safety(per[c]) for c in PAIR}, "paired_rule": {"outcome": outcome, **detail},
            "policy": {k: meta.get(k) for k in ("command", "seed", "steps", "environment_steps", "wall_time_s",
                                                 "episodes", "load_average_at_start", "load_average_at_end", "cpus", "versions",
                                                 "lambda_final", "parity", "evaluation")}}
        log(f"beyond: RL baseline on {name}: {len(runs)} runs per controller, dominance_runs {outcome}")
    return out


def _safety(runs: list) -> dict:
    """safety_summary (one failure rate: a violation or a stop) over the runs that started."""
    ms = [x["metrics"] for x in runs if x["metrics"] is not None]
    s = safety_summary(ms) if ms else {"runs": 0, "stopped": 0}
    iae = [float(np.sum(x["metrics"]["iae"])) for x in runs if x["status"] == "completed"]
    s["iae_completed"] = [float(np.min(iae)), float(np.median(iae)), float(np.max(iae))] if iae else None
    return s


def _v(x, d=3) -> str:
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return " / ".join(_v(y, d) for y in x)
    return f"{x:.{d}g}"


def section(res: dict) -> list[str]:
    """The Markdown lines of BEYOND.md's RL section."""
    L = ["## The safe RL baseline", "",
         "`rl` is a PPO-Lagrangian agent (skrl's JAX PPO with a Lagrange multiplier on the episode's constraint "
         "cost, dual ascent once per PPO update; `heli2dof/analysis/train_rl.py` states the reward and the cost) "
         "trained in `heli2dof/Heli2DOF-v0` by `heli2dof train-rl` (the optional `rl` extra). Its shipped weights "
         "(`heli2dof/controllers/data/rl_<scenario>.npz`) run by a numpy forward pass, with the information of a "
         "Python controller (sensed angles and rates and the reference) at 100 Hz, its action mapped onto the "
         "saturation box. Each scenario: the printed start and the paired draws of rule `dominance_runs`, one run "
         "each; the safety metrics are those of every table (`heli2dof.analysis.safety_metrics`): failure = any "
         "violation in [T_x, T_y) or a stopped run; RMSE and the worst-case RMSE (mean of the worst half) over all "
         "runs, a stopped run's over its part before the stop. The same policy is a row of every baseline table of "
         "docs/COMPARISON.md and of the robustness studies of docs/ROBUSTNESS.md on its scenario.", ""]
    for name, r in res["scenarios"].items():
        p = r["policy"]
        L += [f"### {name}", "",
              f"Training: `{p['command']}`: {p['steps']} agent steps ({p['environment_steps']} environment steps), "
              f"{p['episodes']} episodes, {p['wall_time_s']:.0f} s wall on {p['cpus']} cores (load average "
              f"{_v(p['load_average_at_start'])} at the start, {_v(p.get('load_average_at_end'))} at the end: "
              f"shared), skrl {p['versions'].get('skrl')}, jax "
              f"{p['versions'].get('jax')}; final multiplier {_v(p['lambda_final'])}; numpy forward pass vs skrl's "
              f"policy: max |difference| {p['parity']['max_abs_difference']:.2g} on {p['parity']['inputs']} fixed "
              "inputs.", "",
              "| controller | runs | stopped | failure rate (violation or stop) | violating samples per run (mean +- "
              "sd) | RMSE pitch / yaw | worst-case RMSE | IAE of completed runs: min / median / max |",
              "|---|---|---|---|---|---|---|---|"]
        for c, s in r["safety"].items():
            L.append(f"| {c} | {s['runs']} | {s['stopped']} | {_v(s.get('failure_rate'))} | "
                     f"{_v(s.get('violation_steps_mean'))} +- "
                     f"{_v(s.get('violation_steps_std'))} | {_v(s.get('rmse_mean'))} | "
                     f"{_v(s.get('worst_case_rmse'))} | {_v(s['iae_completed'])} |")
        d = r["paired_rule"]
        mc = d["success"]
        L += ["", f"Rule `dominance_runs` over the {d['n']} draws (proposed vs rl, a stopped run not completed): "
                  f"**{ {'a': 'proposed dominates', 'b': 'rl dominates'}.get(d['outcome'], d['outcome'])}** "
                  f"(successes {mc['both_succeed'] + mc['a_only']} / {mc['both_succeed'] + mc['b_only']}, "
                  f"McNemar p = {mc['p_value']:.3g}).", "",
              "Per run (status; IAE pitch / yaw):", ""]
        for a, b in zip(r["runs"]["proposed"], r["runs"]["rl"]):
            L.append(f"- {a['run']}: proposed {a['status']} ({_v(a['metrics'] and a['metrics']['iae'])}); "
                     f"rl {b['status']} ({_v(b['metrics'] and b['metrics']['iae'])})")
        L.append("")
    for name in res["skipped"]:
        L += [f"- {name}: no policy shipped (not trained; `heli2dof train-rl {name}` trains one).", ""]
    return L
