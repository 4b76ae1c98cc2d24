"""The C anchor of benchmarks/ensemble.py reproduces heli2dof's runs of the work unit.

Short runs (2 s simulated) of the benchmark sweep's scenarios, one of them stopped early by a
narrow pitch range and one with its own disturbance phase, so that the lanes of one group end
at different steps and differ in more than the plant. Skipped without a C compiler.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ensemble():
    """benchmarks/ensemble.py as a module (benchmarks/ is no package), loaded once."""
    name = "ensemble_benchmark"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "ensemble.py")
        sys.modules[name] = mod = importlib.util.module_from_spec(spec)  # its dataclasses look it up
        spec.loader.exec_module(mod)
    return sys.modules[name]


@pytest.fixture(scope="module")
def ensemble():
    return _ensemble()


@pytest.fixture(scope="module")
def runs(ensemble):
    """Four short runs and heli2dof's outcome of them (simulate one by one, metrics streamed)."""
    from heli2dof.scenario.files import override

    scs = ensemble.work_unit_scenarios(3, duration=2.0)
    scs.append(override(scs[0], {"plant.pitch_range": [-1.5, 0.6]}))  # stops out of range within 2 s
    scs[1] = override(scs[1], {"disturbance.phase": 1.0})
    return scs, ensemble.run_one_by_one(scs)


def test_the_runs_end_differently(runs):
    scs, ref = runs
    assert ref.statuses == ["completed", "completed", "completed", "out_of_range"]
    assert 0 < ref.steps[3] < scs[3].n_steps


@pytest.mark.skipif(_ensemble().compiler() is None, reason="no C compiler (CC, else cc)")
def test_every_build_of_the_c_anchor_reproduces_heli2dof(ensemble, runs, tmp_path):
    scs, ref = runs
    params = tmp_path / "runs.bin"
    n_state = ensemble.write_parameters(scs, params)
    cc = ensemble.compiler()
    for variant in [ensemble.EXACT, *ensemble.variants(ensemble.cpu_flags())]:
        got = ensemble.run_c(ensemble.build(cc, variant, tmp_path), params, n_state, scs)
        a = ensemble.agreement(got, ref)
        assert a["same_end"], (variant.name, got.events, got.steps, ref.steps)
        assert a["completed"] == 3
        # fast-math builds reorder sums and use libmvec's sin, cos and exp: rounding, not arithmetic
        tol = 1e-12 if variant is ensemble.EXACT else 1e-9
        assert a["final"] < tol and a["rmse"] < tol and a["tube"] < tol, (variant.name, a)


def test_the_anchor_refuses_a_scenario_it_does_not_model(ensemble, runs, tmp_path):
    from heli2dof.scenario.files import override

    scs, _ = runs
    sampled = override(scs[0], {"loop.mode": "sampled"})
    assert "loop.mode = continuous" in ensemble.unsupported(sampled)
    assert ensemble.unsupported(scs[0]) is None
    with pytest.raises(ensemble.BenchmarkError, match="loop.mode = continuous"):
        ensemble.write_parameters([scs[0], sampled], tmp_path / "runs.bin")


@pytest.mark.parametrize("argv", [["--lanes", "17"], ["--lanes", "0"], ["--runs", "0"], ["--sweep-runs", "-1"],
                                  ["--repeat", "0"]])
def test_the_benchmark_refuses_what_it_cannot_measure_with_exit_2(ensemble, capsys, argv):
    assert ensemble.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ensemble.py: ") and "Traceback" not in err and err.count("\n") == 1


def test_a_timed_line_keeps_its_fastest_round_and_says_the_spread(ensemble):
    from types import SimpleNamespace

    b = ensemble.Best()
    for wall in (2.5, 2.0, 3.1):
        b.add(SimpleNamespace(wall=wall))
    assert b.best.wall == 2.0 and b.walls == [2.5, 2.0, 3.1]
    assert b.spread() == "best of 3: 2.000 s wall (rounds 2.000-3.100)"
    one = ensemble.Best()
    one.add(SimpleNamespace(wall=1.25))
    assert one.spread() == "1.250 s wall"


def test_the_benchmark_prints_its_figures_from_the_best_of_its_rounds(ensemble, capsys):
    assert ensemble.main(["--runs", "2", "--repeat", "2", "--skip-c", "--sweep-runs", "4"]) == 0
    out = capsys.readouterr().out
    assert out.count("  round ") == 2
    assert "simulate_batch: best of 2: " in out and "simulate one by one: best of 2: " in out
    assert "sweep: 4 runs on " in out and "(local backend): best of 2: " in out
    figures = dict(line.split(": ") for line in out.splitlines() if line.endswith(tuple("0123456789"))
                   and not line.startswith(" ") and ": " in line)
    assert float(figures["ensemble_realtime_factor_per_core"]) > 0
    assert float(figures["one_run_realtime_factor"]) > 0
    assert float(figures["sweep_4_wall_s"]) > 0


def _lane_loop():
    """benchmarks/lane_loop.py as a module (it imports benchmarks/ensemble.py by path)."""
    name = "lane_loop_benchmark"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "lane_loop.py")
        sys.modules[name] = mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    return sys.modules[name]


def test_the_lane_loop_benchmark_times_the_kernel_call_simulate_batch_makes(capsys):
    lane_loop = _lane_loop()
    call = lane_loop.captured_call(3, 40)
    assert (call["i_start"], call["i_stop"], call["row0"], call["n"]) == (0, 40, 0, 3)
    assert call["rec"].shape[0] == 40 // call["record_every"] + 2
    # the timed call advances the captured state: 3 runs still running after 40 steps of 2 s runs
    from heli2dof.sim.ensemble_loop import integrate_continuous_lanes

    fresh = lane_loop._copy(tuple(call.values()))
    assert integrate_continuous_lanes(*fresh) == 3
    assert not np.array_equal(fresh[1], call["y"])  # y is advanced in place, the capture is not
    assert lane_loop.main(["--runs", "3", "--steps", "40", "--repeat", "2"]) == 0
    out = capsys.readouterr().out
    assert "best of 2: " in out
    figures = dict(line.split(": ") for line in out.splitlines() if line.startswith("lane_loop_"))
    assert float(figures["lane_loop_ns_per_run_step"]) > 0
    assert float(figures["lane_loop_realtime_factor_per_cpu_second"]) > 0


@pytest.mark.parametrize("argv", [["--runs", "0"], ["--runs", "17"], ["--steps", "0"], ["--repeat", "0"]])
def test_the_lane_loop_benchmark_refuses_what_it_cannot_measure_with_exit_2(capsys, argv):
    assert _lane_loop().main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("lane_loop.py: ") and "Traceback" not in err and err.count("\n") == 1
