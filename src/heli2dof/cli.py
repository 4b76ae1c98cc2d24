"""Command line: ``heli2dof list | run | reproduce`` (also ``python -m heli2dof``).

Exit status: 0 for every completed simulation whatever its status (the status is the
result, in metrics.json); 2 for bad input, with the message on stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import ScenarioError
from .sim.simulate import InfeasibleInitialCondition


def _print(msg: str = "") -> None:
    print(msg, flush=True)


def cmd_list(args) -> int:
    from .scenario.files import shipped

    items = shipped()
    width = max(len(n) for n in items)
    for name, desc in items.items():
        _print(f"{name:<{width}}  {desc}")
    return 0


def run_scenario(sc, out: Path, quiet: bool = False, controller=None) -> tuple:
    """Simulate one scenario with a progress bar and write its result files; returns (result, metrics).

    ``controller``: ``(factory, label)`` of a Python controller (``--controller``), or None.
    """
    from .sim import results
    from .sim.simulate import simulate, simulate_python
    from .progress import ProgressBar

    bar = ProgressBar(f"{sc.name}")
    try:
        if controller is None:
            res = simulate(sc, progress=bar)
        else:
            res = simulate_python(sc, controller[0], progress=bar, name=controller[1])
    finally:
        bar.close()
    m = results.write_run(res, out)
    if not quiet:
        ev = "" if res.event_time is None else f" at t = {res.event_time:.3f} s"
        ax = f" ({res.violation_axis}, by {res.violation_amount:.3g} rad)" if res.violation_axis else ""
        why = f" ({res.message})" if res.message else ""
        _print(f"{sc.name}: {res.status}{ev}{ax}{why}; max |e| = {m['max_abs_error'][0]:.4g} / "
               f"{m['max_abs_error'][1]:.4g} rad; wrote {out}")
    return res, m


def cmd_run(args) -> int:
    from .scenario import files as scenario

    sc = scenario.load(args.scenario, args.set or [])
    controller = None
    if args.controller:
        from .controllers.user import load_controller

        factory, label = load_controller(args.controller)
        controller = (factory, label)
        if sc.loop.mode == "continuous":
            _print(f"{sc.name}: {label} is a Python controller: running the sampled loop at {sc.loop.rate:g} Hz "
                   "(the scenario's loop.mode is continuous)")
    run_scenario(sc, Path(args.out) if args.out else Path("results") / sc.name, controller=controller)
    return 0


def cmd_reproduce(args) -> int:
    from .reports.reproduce import reproduce

    reproduce(Path(args.out), overrides=args.set or [], log=_print,
              docs=None if args.no_docs else Path(args.docs))
    return 0


def cmd_feasibility(args) -> int:
    import matplotlib.pyplot as plt

    from .reports import plots

    from .scenario import files as scenario
    from .analysis.feasibility import check
    from .sim.results import write_json

    sc = scenario.load(args.scenario, args.set or [])
    out = Path(args.out) if args.out else Path("results") / sc.name / "feasibility"
    out.mkdir(parents=True, exist_ok=True)
    rep = check(sc, skip_optimal=args.skip_optimal, ocp_step=args.ocp_step)
    j = rep.to_json()
    write_json(j, out / "feasibility.json")
    plt.close(plots.plot_feasibility(rep, out / "feasibility"))
    cert = j["certificate"]
    _print(f"{sc.name}: feasible = {j['feasible']} ({j['basis']})")
    _print(f"  feed-forward input leaves the saturation box on {len(j['feedforward_exceeds'])} interval(s)"
           + (": " + ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in j["feedforward_exceeds"]) if j["feedforward_exceeds"] else ""))
    _print("  certificate: " + ("none found" if cert is None else
                                f"every admissible input violates the {cert['axis']} constraint by t = "
                                f"{cert['earliest_violation_time']:.4f} s"))
    if j["best_achievable_signed_violation"] is not None:
        oc = j["optimal_control"]
        sv, fine = j["best_achievable_signed_violation"], j["best_achievable_signed_violation_fine_grid"]
        _print(f"  best achievable worst violation: {j['best_achievable_violation']:.4g} rad (signed violation, "
               f"> 0 outside the constraint: {sv:+.4g} on the grid, "
               + ("-" if fine is None else f"{fine:+.4g}") + " replayed 20x finer; "
               f"worst at t = {oc['worst_time']:.2f} s, {oc['worst_axis']}; IPOPT {oc['solver_status']})")
    _print(f"  wrote {out}")
    return 0


def cmd_theory(args) -> int:
    from .analysis.theory import analyse, table
    from .scenario import files as scenario
    from .sim.results import write_json

    sc = scenario.load(args.scenario, args.set or [])
    j = analyse(sc, run=not args.no_run)  # TheoryError (a ScenarioError) for another law: exit 2
    out = Path(args.out) if args.out else Path("results") / sc.name / "theory"
    out.mkdir(parents=True, exist_ok=True)
    write_json(j, out / "theory.json")
    fc = j["free_constants"]
    _print(f"{sc.name}: conditions (57) of Theorem 1, with Upsilon = {fc['Upsilon']:.4g} (sup ||H|| of this network) "
           f"and Xi = {fc['Xi']:.4g}, chosen to make them as easy as possible")
    for line in table(j):
        _print("  " + line)
    _print(f"  guaranteed (Theorem 1 applies): {j['guaranteed']}")
    b = j["bounds"]
    if b is not None:
        for k, s in b["sets"].items():
            _print(f"  set {k}: radius {s['radius']:.4g}, measured max {s['measured_max']:.4g} "
                   f"({'inside' if s['inside'] else 'OUTSIDE'}" + ("; unbounded at the event" if s.get("unbounded_at_event") else "")
                   + ")")
    for n in j["notes"]:
        _print(f"  note: {n}")
    _print(f"  wrote {out}")
    return 0


def cmd_compare(args) -> int:
    from .scenario import files as scenario
    from .analysis.compare import compare, parse_names

    names = parse_names(args.controllers)
    sc = scenario.load(args.scenario, args.set or [])
    compare(sc, names, Path(args.out) if args.out else Path("results") / sc.name / "compare", log=_print)
    return 0


def cmd_tune(args) -> int:
    from .sim.results import write_json
    from .analysis.tuning import tune

    r = tune(log=_print)
    out = {"pid": {"kp": list(r["pid"].kp), "ki": list(r["pid"].ki), "kd": list(r["pid"].kd),
                   "poles": r["pid_poles"], "cost": r["pid_cost"], "evaluations": r["pid_evaluations"],
                   "start_cost": r["start_pid_cost"]},
           "lqr": {"q_angle": r["lqr"].q_angle, "q_rate": r["lqr"].q_rate, "q_integral": r["lqr"].q_integral,
                   "r": r["lqr"].r, "bandwidth": r["lqr_bandwidth"], "cost": r["lqr_cost"],
                   "evaluations": r["lqr_evaluations"], "start_cost": r["start_lqr_cost"]}}
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, path)
    _print(f"PID: kp = {out['pid']['kp']}, ki = {out['pid']['ki']}, kd = {out['pid']['kd']} (poles {r['pid_poles']})")
    _print(f"LQR: q = ({r['lqr'].q_angle}, {r['lqr'].q_rate}, {r['lqr'].q_integral}), r = {r['lqr'].r}")
    _print(f"wrote {path}; the shipped scenarios' [pid] and [lqr] hold these values")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="heli2dof",
        description="DO-based RBF-network control of a 2-DOF helicopter with input saturation and "
                    "output constraints over a prescribed time period (Zhao et al., IEEE TSMC 2025).")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("list", help="list the shipped scenarios")
    s.set_defaults(func=cmd_list)
    setter = dict(action="append", metavar="KEY=VALUE",
                  help="override a key by its dotted path, value parsed as TOML (repeatable), "
                       "e.g. --set plant.u_max=inf --set controller.do_input=applied")
    s = sub.add_parser("run", help="simulate one scenario and write its result files")
    s.add_argument("scenario", help="a shipped scenario name (see 'heli2dof list') or a path to a TOML file")
    s.add_argument("--out", help="output folder (default results/<scenario>/)")
    s.add_argument("--set", **setter)
    s.add_argument("--controller", metavar="PATH.py:NAME",
                   help="your own Python controller (a class or factory called with the scenario; "
                        "also package.module:NAME), run in the sampled loop at loop.rate")
    s.set_defaults(func=cmd_run)
    s = sub.add_parser("feasibility", help="can any admissible input meet the constraint? (controller-free)")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--out", help="output folder (default results/<scenario>/feasibility/)")
    s.add_argument("--set", **setter)
    s.add_argument("--skip-optimal", action="store_true", help="leave out the optimal-control bound (quick check)")
    s.add_argument("--ocp-step", type=float, default=0.02, help="grid step of the optimal-control problem, s")
    s.set_defaults(func=cmd_feasibility)
    s = sub.add_parser("theory", help="what Theorem 1 guarantees: the conditions (57) and the sets (58)-(62)")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--out", help="output folder (default results/<scenario>/theory/)")
    s.add_argument("--set", **setter)
    s.add_argument("--no-run", action="store_true", help="conditions only: do not simulate to compare the sets")
    s.set_defaults(func=cmd_theory)
    from .controllers.registry import CONTROLLERS

    s = sub.add_parser("compare", help="several controllers on one scenario: table and overlay figures")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--controllers", required=True,
                   help="comma-separated, from: " + ", ".join(CONTROLLERS) + ", or PATH.py:NAME of your own")
    s.add_argument("--out", help="output folder (default results/<scenario>/compare/)")
    s.add_argument("--set", **setter)
    s.set_defaults(func=cmd_compare)
    s = sub.add_parser("tune", help="rerun the PID/LQR tuning procedure on the training scenario")
    s.add_argument("--out", default="results/tuning.json", help="where to write the tuned gains")
    s.set_defaults(func=cmd_tune)
    s = sub.add_parser("reproduce", help="run the paper's experiments and the reproduction study: results/, docs/REPRODUCTION.md")
    s.add_argument("--out", default="results", help="output folder (default results/)")
    s.add_argument("--set", **{**setter, "help": "override applied to every case (e.g. duration=10)"})
    s.add_argument("--docs", default="docs", help="where REPRODUCTION.md and its figures go (default docs/)")
    s.add_argument("--no-docs", action="store_true", help="write the results only, not the documents")
    s.set_defaults(func=cmd_reproduce)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, InfeasibleInitialCondition) as exc:
        print(f"heli2dof: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
