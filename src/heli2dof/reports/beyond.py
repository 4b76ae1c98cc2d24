"""docs/BEYOND.md: what physics allows (the optimal-control bound), the paper's controller, the
preview controller (MPC), PID and LQR side by side, and the MPC under rig realism."""

from __future__ import annotations

import json
from pathlib import Path

from ..analysis import realism
from ..analysis.metrics import compute, constraint_cell
from ..analysis.named_controllers import configure
from ..scenario import load, override
from ..sim.results import atomic_text, fmt
from ..storage import write_json

#: The scenarios of the table (the paper's cases, their fair variants).
SCENARIOS = ("case1", "case1_fair", "case2", "case2_fair", "case3", "case3_fair")
CONTROLLERS = ("proposed", "mpc", "mpc_rti", "pid", "lqr")
#: The two MPCs (named controllers): IPOPT and the real-time iteration.
MPCS = ("mpc", "mpc_rti")
#: The MPC's realism ladder: the steps of the realism study up to the lag, on this case.
REALISM_CASE = "case1_fair"
REALISM_STEPS = ("zoh_1khz", "encoders", "velocity", "noise", "lag")
REALISM_SEEDS = (0, 1)
#: What was tried on case 1 as printed, where the MPC stays furthest from the bound: (label, overrides).
#: ``mpc.method`` picks the MPC; a variant without overrides is the table's run of that MPC.
CASE1_VARIANTS = (
    ("IPOPT as shipped (gain_margin 0.2)", {}),
    ("IPOPT, no gain margin", {"mpc.gain_margin": 0.0}),
    ("IPOPT, gain_margin 0.3", {"mpc.gain_margin": 0.3}),
    ("IPOPT, horizon 2 s in steps of 0.05 s", {"mpc.horizon": 2.0, "mpc.step": 0.05}),
    ("RTI as shipped (gain_margin 0.2)", {"mpc.method": "rti"}),
    ("RTI, no gain margin", {"mpc.method": "rti", "mpc.gain_margin": 0.0}),
    ("RTI, gain_margin 0.3", {"mpc.method": "rti", "mpc.gain_margin": 0.3}),
    ("RTI at 500 Hz", {"mpc.method": "rti", "mpc.rate": 500.0}),
)
#: The real-time goals: at 50 Hz a solve p99 and max within these (s), on this machine.
REALTIME_P99, REALTIME_MAX = 2e-3, 5e-3
#: The fast-rate question: can the RTI MPC run at this rate (every solve within its period)?
FAST_RATE = 500.0


def _bound(out: Path, name: str) -> float | None:
    """The optimal-control bound written by ``heli2dof reproduce`` (feasibility.json), if any."""
    p = out / name / "feasibility" / "feasibility.json"
    if not p.is_file():
        return None
    j = json.loads(p.read_text())
    return j.get("best_achievable_violation")


def _row(sc) -> dict:
    from ..sim.simulate import InfeasibleInitialCondition, simulate

    try:
        r = simulate(sc)
    except InfeasibleInitialCondition as exc:
        return {"status": "infeasible_initial_condition", "message": str(exc)}
    m = compute(r)
    return {"status": r.status, "event_time": r.event_time, "constraint_met": m["constraint_met"],
            "worst_violation": m["worst_violation"], "worst_tube_violation": m["worst_tube_violation"],
            "iae": m["iae"], "final_max_abs_error": m["final_max_abs_error"],
            "saturation_fraction": m["saturation_fraction"], "controller_time_mean": m["controller_time_mean"],
            "controller_time_p50": m["controller_time_p50"], "controller_time_p99": m["controller_time_p99"],
            "controller_time_max": m["controller_time_max"],
            "controller_solver_time_p99": m["controller_solver_time_p99"],
            "controller_fallbacks": m["controller_fallbacks"]}


def _cells(r: dict) -> list[str]:
    if "iae" not in r:
        return [r["status"]] + ["-"] * 8
    stopped = r["status"] != "completed"
    st = r["status"] + (f" (t = {r['event_time']:.3g} s)" if r["event_time"] is not None else "")
    ct = ("-" if r["controller_time_mean"] is None else
          f"{1e3 * r['controller_time_p50']:.2f} / {1e3 * r['controller_time_p99']:.2f} / "
          f"{1e3 * r['controller_time_max']:.1f} ms")
    wv = r["worst_violation"]
    # a stopped run's scores cover a shorter run than the others': marked, never read as alike
    score = (lambda v: f"({fmt(v, 3)}, stopped)") if stopped else (lambda v: fmt(v, 3))
    return [st, constraint_cell(r["constraint_met"]), "-" if wv is None else fmt(max(wv), 3),
            fmt(max(r["worst_tube_violation"]), 3), score(r["iae"]), score(r["final_max_abs_error"]),
            fmt(max(r["saturation_fraction"]), 2), ct, fmt(r["controller_fallbacks"])]


HEAD = ["controller", "status", "constraint met in [T_x, T_y)", "worst violation in [T_x, T_y) (rad)",
        "worst tube violation (rad)", "IAE (pitch / yaw)", "final max abs e (pitch / yaw)", "saturated share",
        "solve time p50 / p99 / max", "fallbacks"]


def run(out: Path, log=print, scenarios=SCENARIOS, base_overrides: dict | None = None,
        realism_steps=REALISM_STEPS, case1_variants=CASE1_VARIANTS) -> dict:
    """Every (scenario, controller) of the table, the MPC variants on case 1, and the MPC's realism ladder."""
    res: dict = {"table": {}, "bounds": {}, "realism": [], "variants": [], "load_average": {"start": _load()}}
    for name in scenarios:
        base = load(name)
        if base_overrides:
            base = override(base, base_overrides)
        res["bounds"][name] = _bound(out, name)
        res["table"][name] = {c: _row(configure(base, c)) for c in CONTROLLERS}
        log(f"beyond: {name} done")
    for label, keys in case1_variants:
        if not set(keys) - {"mpc.method"} and "case1" in res["table"]:  # a shipped MPC: the table's run
            name = "mpc_rti" if keys.get("mpc.method") == "rti" else "mpc"
            res["variants"].append({"label": label, "keys": keys, **res["table"]["case1"][name]})
            continue
        sc = configure(load("case1"), "mpc")
        sc = override(sc, {**(base_overrides or {}), **keys})
        res["variants"].append({"label": label, "keys": keys, **_row(sc)})
    for mpc in MPCS:
        base = configure(load(REALISM_CASE), mpc)
        if base_overrides:
            base = override(base, base_overrides)
        for step in realism_steps:
            keys = realism.ladder_overrides(step)
            seeds = REALISM_SEEDS if "sensor.noise_std" in keys else (0,)
            for seed in seeds:
                res["realism"].append({"controller": mpc, "step": step, "seed": seed,
                                       **_row(override(base, {**keys, "seed": seed}))})
    log("beyond: MPC realism ladder done")
    res["load_average"]["end"] = _load()
    return res


def _load() -> float | None:
    """The 1-minute load average (the solve times depend on what else runs), None where unknown."""
    import os

    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def _goals(res: dict) -> list[list[str]]:
    """The goals of issue 22, one row per (goal, MPC): goal, controller, measured, verdict."""
    t, b = res["table"], res["bounds"]
    rows = []
    for mpc in MPCS:
        if "case1" in t and b.get("case1") is not None and "iae" in t["case1"].get(mpc, {}):
            wv, bound = max(t["case1"][mpc]["worst_tube_violation"]), b["case1"]  # the OCP's measure: the whole tube
            rows.append([f"case 1 as printed: worst violation within 50 % of the optimal-control bound "
                         f"(<= {fmt(1.5 * bound, 3)} rad)", mpc,
                         f"{fmt(wv, 3)} rad, {wv / bound:.2f} times the bound {fmt(bound, 3)} rad",
                         "met" if wv <= 1.5 * bound else "not met"])
    for name in ("case1_fair", "case3_fair"):
        for mpc in MPCS:
            if name in t and "iae" in t[name].get(mpc, {}) and "iae" in t[name]["proposed"]:
                m, p = t[name][mpc], t[name]["proposed"]
                zero = max(m["worst_tube_violation"]) == 0 and m["status"] == "completed"
                lower = all(a < c for a, c in zip(m["iae"], p["iae"])) and p["status"] == "completed"
                rows.append([f"{name}: zero violation and IAE below the proposed controller's on both axes", mpc,
                             f"worst tube violation {fmt(max(m['worst_tube_violation']), 3)} rad; IAE {fmt(m['iae'], 3)} "
                             f"against {fmt(p['iae'], 3)}", "met" if zero and lower else "not met"])
    from ..scenario.config import MPC

    for mpc in MPCS:
        runs = [r[mpc] for r in t.values() if mpc in r and r[mpc].get("controller_time_p99") is not None]
        if runs:
            p99 = max(r["controller_time_p99"] for r in runs)
            mx = max(r["controller_time_max"] for r in runs)
            rows.append([f"real time at {MPC().rate:g} Hz: solve p99 <= {1e3 * REALTIME_P99:g} ms and max <= "
                         f"{1e3 * REALTIME_MAX:g} ms over every run of the table", mpc,
                         f"p99 {1e3 * p99:.2f} ms, max {1e3 * mx:.1f} ms (worst run of {len(runs)})",
                         "met" if p99 <= REALTIME_P99 and mx <= REALTIME_MAX else "not met"])
    fast = [v for v in res["variants"] if v["keys"].get("mpc.rate") == FAST_RATE and "controller_time_max" in v]
    for v in fast:
        period = 1.0 / FAST_RATE
        rows.append([f"at {FAST_RATE:g} Hz: every solve within the {1e3 * period:g} ms period (case 1)",
                     "mpc_rti" if v["keys"].get("mpc.method") == "rti" else "mpc",
                     f"p50 {1e3 * v['controller_time_p50']:.2f} ms, p99 {1e3 * v['controller_time_p99']:.2f} ms, "
                     f"max {1e3 * v['controller_time_max']:.1f} ms", "met" if v["controller_time_max"] <= period
                     else ("on p99 only" if v["controller_time_p99"] <= period else "not met")])
    return rows


def _load_text(res: dict) -> str:
    la = res.get("load_average") or {}
    a, b = la.get("start"), la.get("end")
    if a is None or b is None:
        return f"measured on a machine of {_cpus()} cores whose load was not recorded"
    return (f"measured on this {_cpus()}-core machine with a 1-minute load average of {a:g} when these runs "
            f"started and {b:g} when they ended: a load near or above the core count means other jobs shared it "
            "and lengthened the times")


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def write_beyond(docs: Path, out: Path, log=print, rl_scenarios=None, **study) -> dict:
    """Run the comparison and write docs/BEYOND.md and ``out/beyond.json`` (``rl_scenarios``: those
    of the RL baseline's section, default :data:`heli2dof.reports.rl_baseline.SCENARIOS`)."""
    from ..scenario.config import MPC
    from . import rl_baseline

    res = run(out, log=log, **study)
    res["rl"] = rl_baseline.study(rl_baseline.SCENARIOS if rl_scenarios is None else rl_scenarios,
                                  study.get("base_overrides"), log=log)
    docs.mkdir(parents=True, exist_ok=True)
    m = MPC()
    L = ["# Beyond the paper: what physics allows, and a controller that gets closer", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand.*", "",
         "The **optimal-control bound** is the smallest worst violation that *any* input inside the saturation box "
         "can achieve with full knowledge of the plant and the disturbance (`heli2dof feasibility`, "
         "docs/REPRODUCTION.md), as IPOPT finds it: the violation of one admissible input, so an *achievable* "
         "violation and an upper bound on the best achievable (a local optimiser may miss a better input; only a "
         "certificate gives a lower bound). What lies between it and a controller is therefore at most the price "
         "of feedback without that knowledge, for the scenario's true plant. The **MPC** (`controller.law = \"mpc\"`, "
         "`heli2dof/controllers/mpc.py`) is a preview controller built on the same nominal model as every other "
         f"controller: CasADi/IPOPT multiple shooting, a {m.horizon:g} s horizon in steps of {m.step:g} s at "
         f"{m.rate:g} Hz with zero-order hold, the constraint -Q_g < omega z1 < Q_f soft (an L1 slack per node and "
         "an L-infinity slack over the horizon), the saturation hard, warm-started from the shifted previous "
         "solution, and the paper's disturbance observer (25)-(26) on the applied input, with the plan's input "
         "gain, as its disturbance model (offset-free MPC: the estimate is held over the horizon). **mpc_rti** "
         "(`mpc.method = \"rti\"`, `heli2dof/controllers/mpc_rti.py`) is the same problem by real-time "
         "iteration: at each sample one Gauss-Newton SQP step from the previous plan shifted, the states "
         "condensed out (the rollout's stage Jacobians from one CasADi function), the QP solved by DAQP, with "
         "one L-infinity slack per axis in place of IPOPT's per-node L1 and L-infinity slacks; its first solve "
         "iterates to convergence. Both run in the sampled loop (1 kHz plant loop, ideal sensor unless stated), "
         "with the same information as every Python controller. PID and LQR are the matched-bandwidth "
         "baselines of docs/COMPARISON.md. Each table is followed by the `heli2dof run` arguments that reproduce its "
         "rows (PID and LQR with their matched gains, which `controller.law` alone does not give; add `--set "
         "mpc.method=\"rti\"` for mpc_rti), or all at once: `heli2dof compare SCENARIO --controllers "
         "proposed,mpc,mpc_rti,pid,lqr`.", "",
         "Columns: `constraint met` says whether the true error kept -Q_g < e1 < Q_f at every plant step of "
         "[T_x, T_y) (undecided: the run stopped before or inside that period without a violation; n/a: no "
         "constrained period); `worst violation in [T_x, T_y)` is by how much it left it there; `worst tube "
         "violation` is over the whole run by how much omega z1 left (-Q_g, Q_f), the measure of the "
         "optimal-control bound (it includes the rise before T_x and the decay after T_y). The IAE and the final "
         "error of a run that stopped cover only the part before the stop and are shown in parentheses: they are "
         "not comparable with a completed run's.", "",
         "## The table", ""]
    for name, rows in res["table"].items():
        bound = res["bounds"].get(name)
        L += [f"### {name}", "",
              f"Optimal-control bound (best achievable worst violation): "
              f"{'-' if bound is None else fmt(bound, 3) + ' rad'}"
              + (" (no constraint is active in this case)" if bound is None and name == "case3" else ""), "",
              "| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
        for c, r in rows.items():
            L.append(f"| {c} | " + " | ".join(_cells(r)) + " |")
        L.append("")
        L += [f"- {c}: `heli2dof run {realism.rerun_arguments(name, c, {}, 0, study.get('base_overrides'))}`"
              for c in rows]
        L.append("")
    goals = _goals(res)
    L += ["## The goals", "",
          "The goals of the real-time MPC (issue 22), each measured on the runs of this document (one run per "
          f"cell; the solve times {_load_text(res)}, and a p99 or max then includes their preemptions; "
          "`python benchmarks/mpc_realtime.py` prints the split into solver, CasADi model evaluations and Python, "
          "and the load average):", "",
          "| goal | controller | measured | verdict |", "|---|---|---|---|"]
    L += [f"| {g} | {c} | {m} | **{v}** |" for g, c, m, v in goals] + [""]
    if res["variants"]:
        from ..analysis.realism import set_arguments

        bound = res["bounds"].get("case1")
        L += ["## What was tried on case 1", "",
              "The first MPC (no `gain_margin`) left case 1 with a worst violation of 0.34 rad, almost seven times the "
              "bound. The observer's additive estimate removes offsets but not the error in the input gain (the true "
              "rotors deliver 18 % less acceleration per volt under the default uncertainty), and under saturation the "
              "plan then counts on authority the plant does not have. `gain_margin` (robust tightening: the plan "
              "assumes that fraction less torque) was added after that result; its default 0.2 is the size of the "
              "stated uncertainty rounded up, not a value fitted to this table. Until issue 22 the observer estimated "
              "D_hat against the full nominal gain N while the plan used (1 - gain_margin) N, so the plan counted "
              "the gain error twice (worst violation 0.156 rad on case 1, IAE 0.472 / 0.312 on case1_fair, twice "
              "the proposed controller's); both MPCs now estimate it against the plan's own model. The variants "
              "below, of both MPCs, were each run once, all shown:", "",
              "| variant | `--set` | " + " | ".join(HEAD[1:]) + " | / bound |", "|" + "---|" * (len(HEAD) + 2)]
        for v in res["variants"]:
            ratio = ("-" if bound is None or "worst_tube_violation" not in v
                     else f"{max(v['worst_tube_violation']) / bound:.2f}")
            L.append(f"| {v['label']} | `{set_arguments(v['keys']) or '(none)'}` | " + " | ".join(_cells(v))
                     + f" | {ratio} |")
        L.append("")
    L += ["## The MPC under rig realism", "",
          f"On {REALISM_CASE}, the steps of docs/REALISM.md (cumulative; the `noise` step and after with seeds "
          f"{', '.join(map(str, REALISM_SEEDS))}), for both MPCs:", "",
          "| controller | step | seed | " + " | ".join(HEAD[1:]) + " |", "|" + "---|" * (len(HEAD) + 2)]
    for r in res["realism"]:
        L.append(f"| {r.get('controller', 'mpc')} | `{r['step']}` | {r['seed']} | " + " | ".join(_cells(r)) + " |")
    L.append("")
    L += rl_baseline.section(res["rl"])
    atomic_text(docs / "BEYOND.md", "\n".join(L) + "\n")
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "beyond.json", res, indent=1)
    log(f"beyond: wrote {docs}/BEYOND.md")
    return res
