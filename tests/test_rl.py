"""The safe RL baseline ``rl``: the shipped policy's numpy inference, its weights file, the named
controller through ``run`` and ``compare`` without the training extra, and ``train-rl``."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from heli2dof import load_scenario, override
from heli2dof.cli import main
from heli2dof.controllers import rl
from heli2dof.errors import ScenarioError

SHIPPED = rl.DATA_DIR / "rl_case1_fair.npz"


def _write(path: Path, arrays: dict, meta: dict | None = None) -> Path:
    buf = io.BytesIO()
    np.savez(buf, **arrays, **({} if meta is None else {"meta": np.array(json.dumps(meta))}))
    path.write_bytes(buf.getvalue())
    return path


def _tiny(seed=0, hidden=3) -> tuple[dict, dict]:
    g = np.random.default_rng(seed)
    arrays = {"W0": g.normal(size=(10, hidden)), "b0": g.normal(size=hidden), "W1": g.normal(size=(hidden, 2)),
              "b1": g.normal(size=2), "obs_mean": g.normal(size=10), "obs_var": g.uniform(0.5, 2.0, size=10)}
    return arrays, {"obs_epsilon": 1e-8, "obs_clip": 5.0, "action_period": 0.01}


def test_forward_pass_is_the_documented_mlp(tmp_path):
    arrays, meta = _tiny()
    p = rl.load_policy(_write(tmp_path / "p.npz", arrays, meta))
    o = np.random.default_rng(1).normal(size=(7, 10)) * 3
    x = np.clip((o - arrays["obs_mean"]) / (np.sqrt(arrays["obs_var"]) + 1e-8), -5, 5)
    want = np.tanh(np.tanh(x @ arrays["W0"] + arrays["b0"]) @ arrays["W1"] + arrays["b1"])
    assert np.allclose(p(o), want, atol=1e-12)
    assert np.allclose(p(o[0]), want[0], atol=1e-12)  # one observation as well as a batch
    assert np.all(np.abs(p(1e6 * o)) <= 1.0)  # never outside the action box


#: Every shipped policy, by the scenario it was trained on.
SHIPPED_ALL = sorted(rl.DATA_DIR.glob("rl_*.npz"))


def test_the_case1_fair_policy_is_among_the_shipped_ones():
    assert SHIPPED in SHIPPED_ALL


@pytest.mark.parametrize("path", SHIPPED_ALL, ids=[p.stem for p in SHIPPED_ALL])
def test_shipped_policy_recorded_parity_with_the_library_within_1e_6_and_its_budget(path):
    p = rl.load_policy(path)
    par = p.meta["parity"]
    assert par["passed"] and par["max_abs_difference"] <= 1e-6 and par["inputs"] >= 100
    for key in ("command", "seed", "steps", "environment_steps", "wall_time_s", "versions", "reward", "cost",
                "load_average_at_start", "cpus", "episodes"):
        assert key in p.meta
    assert p.meta["versions"]["skrl"] and p.meta["versions"]["jax"]
    scenario = path.stem[3:]
    # the same budget rule for every shipped policy: the command's default seed and step budget
    assert p.meta["command"].startswith(f"heli2dof train-rl {scenario} --seed 0 --steps 500000")
    assert p.meta["scenario"] == scenario and p.meta["steps"] == 500_000 and p.meta["seed"] == 0
    assert p.meta["environment_steps"] == p.meta["steps"] * p.meta["action_repeat"]


@pytest.mark.parametrize("path", SHIPPED_ALL, ids=[p.stem for p in SHIPPED_ALL])
def test_shipped_policy_evaluation_is_reproduced_without_the_extra(path, monkeypatch):
    """The evaluation the training recorded (the deterministic policy from the printed start) is what
    the numpy policy gives today: training and evaluation are deterministic, the stated spread zero."""
    from heli2dof.analysis.train_rl import evaluate

    _hide_extra(monkeypatch)
    p = rl.load_policy(path)
    want = p.meta["evaluation"]
    got = evaluate(load_scenario(p.meta["scenario"]), path)
    assert got["status"] == want["status"] and got["end_time"] == pytest.approx(want["end_time"], abs=1e-12)
    for key in ("iae", "rmse", "control_energy", "worst_violation", "max_abs_error_constrained"):
        if want[key] is None:
            assert got[key] is None, key
        else:
            assert np.allclose(np.asarray(got[key], dtype=float), np.asarray(want[key], dtype=float),
                               rtol=1e-9, atol=1e-12, equal_nan=True), key
    assert got["violation_steps"] == want["violation_steps"]


def test_action_maps_onto_the_saturation_box():
    lo, hi = np.array([-24.0, -10.0]), np.array([24.0, 30.0])
    assert np.allclose(rl.scale_action([-1, -1], lo, hi), lo)
    assert np.allclose(rl.scale_action([1, 1], lo, hi), hi)
    assert np.allclose(rl.scale_action([5, -5], lo, hi), [24.0, -10.0])  # clipped: never beyond the limits
    assert np.allclose(rl.scale_action([0, 0], lo, hi), [0.0, 10.0])


def test_observation_vector_is_the_environments(tmp_path):
    from heli2dof.envs.helicopter import Heli2DOFEnv

    env = Heli2DOFEnv("case1_fair")
    o, info = env.reset(seed=0)
    ob = info["observation"]
    assert np.array_equal(o, rl.observation_vector(ob.y, ob.y_dot, ob.xd, ob.xd_dot))
    o, *_ , info = env.step(np.array([0.3, -0.2]))
    ob = info["observation"]
    assert np.array_equal(o, rl.observation_vector(ob.y, ob.y_dot, ob.xd, ob.xd_dot))


@pytest.mark.parametrize("damage, message", [
    (lambda a, m: a.pop("obs_mean"), "missing array 'obs_mean'"),
    (lambda a, m: a.update(W1=np.ones((3, 3)), b1=np.ones(3)), "2 outputs"),
    (lambda a, m: a.update(W0=np.ones((9, 3))), "'W0'/'b0'"),
    (lambda a, m: a.pop("b1"), "missing array 'b1'"),
    (lambda a, m: a.update(obs_var=-np.ones(10)), "obs_var"),
    (lambda a, m: a.update(b0=np.array([np.nan, 0, 0])), "NaN"),
    (lambda a, m: m.update(action_period=0), "action_period"),
    (lambda a, m: m.pop("obs_clip"), "obs_clip"),
])
def test_damaged_weights_file_is_refused_naming_file_and_key(tmp_path, damage, message):
    arrays, meta = _tiny()
    damage(arrays, meta)
    path = _write(tmp_path / "bad.npz", arrays, meta)
    with pytest.raises(ScenarioError, match=message) as exc:
        rl.load_policy(path)
    assert str(path) in str(exc.value)


def test_unreadable_or_missing_weights_file_is_refused(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ScenarioError, match="junk.npz: not a readable"):
        rl.load_policy(tmp_path / "junk.npz")
    with pytest.raises(ScenarioError, match="no such RL weights file"):
        rl.load_policy(tmp_path / "absent.npz")
    arrays, _ = _tiny()
    with pytest.raises(ScenarioError, match="missing array 'meta'"):
        rl.load_policy(_write(tmp_path / "nometa.npz", arrays))


def test_policy_period_must_be_whole_control_periods(tmp_path):
    arrays, meta = _tiny()
    meta["action_period"] = 0.0105
    path = _write(tmp_path / "p.npz", arrays, meta)
    with pytest.raises(ScenarioError, match="whole number"):
        rl.RLController(load_scenario("case1_fair"), weights=path)


def test_controller_holds_its_command_over_the_policy_period(tmp_path):
    from heli2dof.sim.simulate import simulate_python

    arrays, meta = _tiny()
    path = _write(tmp_path / "p.npz", arrays, meta)
    sc = load_scenario("case1_fair", ["duration=0.05"])
    res = simulate_python(sc, lambda s: rl.RLController(s, weights=path), name="rl")
    u = res["u1"]  # recorded every 10 ms-th step: record_every = 10 at 1 kHz, the policy's period
    assert np.all(np.abs(u) <= 24.0)
    ctl = rl.RLController(sc, weights=path)
    assert ctl.repeat == 10


def test_no_policy_for_an_untrained_scenario_is_a_clear_error():
    sc = load_scenario("case2_fair")
    assert not rl.has_policy(sc) and rl.has_policy(load_scenario("case1_fair"))
    assert rl.has_policy(override(load_scenario("case1_fair"), {"name": "case1_fair_draw3"}))
    with pytest.raises(ScenarioError, match="no trained policy for scenario 'case2_fair'"):
        rl.shipped_policy_path(sc)


def _hide_extra(monkeypatch):
    for mod in ("skrl", "jax", "flax", "optax"):
        monkeypatch.setitem(sys.modules, mod, None)  # import fails as if not installed


def test_rl_runs_through_compare_without_the_training_extra(tmp_path, monkeypatch):
    _hide_extra(monkeypatch)
    assert main(["compare", "case1_fair", "--controllers", "proposed,rl", "--set", "duration=1", "--out",
                 str(tmp_path / "cmp")]) == 0
    text = (tmp_path / "cmp" / "comparison.csv").read_text()
    assert "\nrl," in text or ",rl," in text
    assert "skrl" not in sys.modules or sys.modules["skrl"] is None


def test_rl_law_runs_through_run_without_the_training_extra(tmp_path, monkeypatch):
    _hide_extra(monkeypatch)
    out = tmp_path / "run"
    assert main(["run", "case1_fair", "--set", 'controller.law="rl"', "--set", "duration=1", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] in ("completed", "out_of_range", "diverged")


def test_train_rl_without_the_extra_exits_2(monkeypatch, capsys):
    _hide_extra(monkeypatch)
    assert main(["train-rl", "case1_fair", "--steps", "10"]) == 2
    err = capsys.readouterr().err
    assert "'rl' extra" in err and "pip install" in err and "Traceback" not in err


@pytest.mark.slow
def test_tiny_training_run_writes_a_policy_that_matches_the_library(tmp_path):
    pytest.importorskip("skrl")
    out = tmp_path / "rl_tiny.npz"
    steps = 16 * 130  # 130 rounds of the 16 environments: one PPO update (every 128) and its dual ascent
    assert main(["train-rl", "case1_fair", "--steps", str(steps), "--seed", "3", "--set", "duration=1",
                 "--output", str(out)]) == 0
    p = rl.load_policy(out)
    assert p.meta["parity"]["passed"] and p.meta["steps"] == steps and p.meta["seed"] == 3
    assert p.meta["lambda_final"] != p.meta["lambda_init"] or all(not e["stopped"] for e in p.meta["history"])
    assert p.meta["evaluation"]["status"] in ("completed", "out_of_range", "diverged")
    # the same command again gives the same weights (fixed seed, CPU)
    out2 = tmp_path / "rl_tiny2.npz"
    assert main(["train-rl", "case1_fair", "--steps", str(steps), "--seed", "3", "--set", "duration=1",
                 "--output", str(out2)]) == 0
    q = rl.load_policy(out2)
    for (W, b), (V, c) in zip(p.layers, q.layers):
        assert np.array_equal(W, V) and np.array_equal(b, c)


def test_beyond_rl_section_pairs_rl_with_the_proposed_controller_on_the_same_draws():
    from heli2dof.reports import rl_baseline

    res = rl_baseline.study(("case1_fair", "case2_fair"), {"duration": 0.5}, log=lambda s: None)
    assert res["skipped"] == ["case2_fair"]  # no policy: said, not run
    r = res["scenarios"]["case1_fair"]
    runs_p, runs_r = r["runs"]["proposed"], r["runs"]["rl"]
    assert [x["run"] for x in runs_p] == [x["run"] for x in runs_r] and len(runs_p) == 1 + r["paired_rule"]["n"]
    for c in ("proposed", "rl"):
        s = r["safety"][c]
        assert s["runs"] == len(runs_p) and 0.0 <= s["failure_rate"] <= 1.0
        # a stopped run is a failure, whatever its worst violation says
        assert s["failure_rate"] >= s["stopped"] / s["runs"]
    text = "\n".join(rl_baseline.section(res))
    assert "## The safe RL baseline" in text and "| proposed |" in text and "| rl |" in text
    assert "case2_fair: no policy shipped" in text and r["policy"]["command"] in text
    assert text.count("failure rate") == 1 and "| runs | stopped | failure rate (violation or stop) |" in text


def test_rl_runs_on_every_step_of_the_realism_ladder_without_the_extra(monkeypatch):
    from heli2dof.analysis.named_controllers import simulate
    from heli2dof.analysis.realism import LADDER, ladder_overrides

    _hide_extra(monkeypatch)
    base = load_scenario("case1_fair", ["duration=0.3"])
    for key, _, _ in LADDER:
        try:
            sc = override(base, ladder_overrides(key))
        except ScenarioError:
            continue
        r = simulate(sc, controller="rl")
        assert r.status in ("completed", "out_of_range", "diverged"), key
        assert np.all(np.abs(r["su1"]) <= sc.plant.u_max[0] + 1e-12)


def test_compare_with_rl_on_an_untrained_scenario_exits_2_before_any_run(tmp_path, capsys):
    assert main(["compare", "case2_fair", "--controllers", "proposed,rl", "--set", "duration=0.2", "--out",
                 str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no trained policy for scenario 'case2_fair'" in err[0]
    assert not (tmp_path / "c" / "comparison.csv").exists()


def test_run_with_controller_rl_uses_the_shipped_policy_and_reruns_from_its_scenario_file(tmp_path, monkeypatch):
    _hide_extra(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "case1_fair", "--controller", "rl", "--set", "duration=0.5"]) == 0
    out = tmp_path / "results" / "case1_fair+rl"
    m = json.loads((out / "metrics.json").read_text())
    assert m["controller"] == "rl" and m["status"] == "completed"
    # the same run as the law set by hand, and its scenario.toml reruns it as is
    assert main(["run", "case1_fair", "--set", 'controller.law="rl"', "--set", "duration=0.5", "--out", "law"]) == 0
    assert main(["run", str(out / "scenario.toml"), "--out", "again"]) == 0
    for other in ("law", "again"):
        n = json.loads((tmp_path / other / "metrics.json").read_text())
        assert n["iae"] == m["iae"] and n["rmse"] == m["rmse"]


def test_run_with_controller_rl_on_an_untrained_scenario_or_unknown_name_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "case2_fair", "--controller", "rl", "--set", "duration=0.2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no trained policy for scenario 'case2_fair'" in err[0]
    assert main(["run", "case1_fair", "--controller", "no_such_law"]) == 2
    err = capsys.readouterr().err
    assert "'no_such_law'" in err and "rl" in err and "Traceback" not in err
    assert not (tmp_path / "results").exists()


def test_damaged_shipped_weights_exit_2_naming_the_file_in_run_compare_and_sweep(tmp_path, capsys, monkeypatch):
    data = tmp_path / "data"
    data.mkdir()
    arrays, meta = _tiny()
    arrays["b0"] = np.array([np.nan, 0.0, 0.0])
    bad = _write(data / "rl_case1_fair.npz", arrays, meta)
    monkeypatch.setattr(rl, "DATA_DIR", data)
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "s.toml"
    spec.write_text('description = "d"\nscenario = "case1_fair"\ncontrollers = ["rl"]\nsamples = 1\nseed = 0\n'
                    '[set]\nduration = 0.2\n')
    for argv in (["run", "case1_fair", "--controller", "rl"],
                 ["compare", "case1_fair", "--controllers", "proposed,rl", "--set", "duration=0.2"],
                 ["sweep", str(spec), "--out", str(tmp_path / "sw")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert str(bad) in err and "NaN" in err and "Traceback" not in err, argv
    assert not (tmp_path / "results").exists() and not (tmp_path / "sw" / "runs.parquet").exists()
