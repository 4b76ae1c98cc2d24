"""Sweeps run batches (issue 23): a batched sweep's table equals the one-run sweep's (``--batch 1``).

The tables are compared exactly (``pyarrow.Table.equals`` on every column but ``wall_time``),
not to a tolerance: :func:`heli2dof.sim.ensemble.simulate_batch` promises results equal to
:func:`heli2dof.sim.simulate.simulate`'s, and the rows are built by the same helpers.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heli2dof import cli
from heli2dof.analysis.sweep import SweepError, execute, load_table, parse_spec, rows_equal

# Five controllers on case 1 for 2.5 s: the draws make runs of one batch end differently and at
# different times: network gain 150000 with sigma 0.02 diverges the network laws at about 1.1 s
# (issue 13), T_x = 1 makes the barrier laws' barrier singular at about 0.6 s, the rig's pitch
# range stops a strongly disturbed run out_of_range at 1.2-1.6 s, and the others complete.
STOPS = """\
scenario = "case1"
controllers = ["proposed", "fls", "pid", "lqr", "smc"]
samples = 8
seed = 0

[set]
duration = 2.5
"network.sigma" = 0.02
{extra}
[vary]
"network.gain" = {{ list = [15.0, 150000.0] }}
"plant.pitch_range" = {{ list = [[-1.5707963267948966, 1.5707963267948966], [-1000.0, 1000.0]] }}
"disturbance.scale" = {{ uniform = [1.0, 12.0] }}
"constraint.T_x" = {{ list = [1.0, 10.0] }}
"""
MODES = {
    "continuous": "",
    "sampled_with_noise": '"loop.mode" = "sampled"\n"sensor.noise_std" = [0.002, 0.003]\n',
}
ENDINGS = {"completed", "barrier_singular", "out_of_range", "diverged"}


def _spec(tmp_path, text, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return parse_spec(p)


@pytest.mark.parametrize("mode", MODES)
def test_a_batched_sweep_equals_the_one_run_sweep(tmp_path, mode):
    spec = _spec(tmp_path, STOPS.format(extra=MODES[mode]))
    one = execute(spec, tmp_path / "one", workers=1, batch=1, progress=False)
    many = execute(spec, tmp_path / "many", workers=1, progress=False)  # default: sim.ensemble.LANES
    assert one.complete and many.complete and one.ran == many.ran == 40
    a, b = load_table(tmp_path / "one"), load_table(tmp_path / "many")
    assert rows_equal(a, b)  # every column but wall_time, exactly
    sessions = [json.loads((tmp_path / d / "manifest.json").read_text())["sessions"][0] for d in ("one", "many")]
    assert sessions[0]["batch"] == 1 and sessions[1]["batch"] == 10  # a quarter of a worker's share: 40 runs, 1 worker
    rows = a.to_pylist()
    assert {r["status"] for r in rows} == ENDINGS
    if mode == "sampled_with_noise":
        assert len({r["seed"] for r in rows}) == 8  # each sample its own noise
    for c in ("proposed", "fls"):  # each batch of these 8 runs: they end every way, at different times
        mine = [r for r in rows if r["controller"] == c]
        assert {r["status"] for r in mine} == ENDINGS
        assert len({round(r["end_time"], 6) for r in mine}) >= 4


# Runs refused before they start, among runs that run: T_x = 20 with T_y = 15 is not a scenario
# (invalid_parameters), T_x = 0 puts the barrier at t = 0, where some drawn starts lie outside it
# (infeasible_initial_condition: simulate_batch raises, the batch is split until that run is alone).
REFUSED = """\
scenario = "case1"
controllers = ["proposed", "pid"]
samples = 6
seed = 5

[set]
duration = 0.3

[vary]
"constraint.T_x" = { grid = [0.0, 20.0] }
"constraint.T_y" = { grid = [15.0, 30.0] }
"initial.x1" = { uniform = [[0.15, -1.15], [0.45, -0.85]] }
"""


def test_run_batch_gives_run_ones_rows_and_statuses_for_runs_refused_before_they_start(tmp_path):
    from heli2dof.analysis.named_controllers import configure
    from heli2dof.analysis.sweep_run import run_batch, run_one

    spec = _spec(tmp_path, REFUSED)
    seen = set()
    for ci, c in enumerate(spec.controllers):
        base = configure(spec.base, c)
        runs = list(range(ci, spec.n_runs, len(spec.controllers)))
        batched = run_batch(spec, base, runs)
        alone = [run_one(spec, base, r) for r in runs]
        for a, b in zip(batched, alone):
            assert a.pop("wall_time") >= 0 and b.pop("wall_time") >= 0
            assert a == b
        seen |= {r["status"] for r in batched}
    assert {"invalid_parameters", "infeasible_initial_condition", "completed"} <= seen
    with pytest.raises(ValueError, match="controllers"):
        run_batch(spec, spec.base, [0, 1])


@pytest.mark.slow  # ~30 s; test_sweep.py checks batched sweeps across workers and backends in the default run
def test_batches_on_two_workers_and_on_dask_give_the_same_table(tmp_path):
    spec = _spec(tmp_path, REFUSED)
    execute(spec, tmp_path / "one", workers=1, batch=1, progress=False)
    execute(spec, tmp_path / "w2", workers=2, batch=3, progress=False)  # partly filled batches at the end
    execute(spec, tmp_path / "dask", backend="dask", workers=2, batch=5, progress=False)
    ref = load_table(tmp_path / "one")
    assert rows_equal(ref, load_table(tmp_path / "w2")) and rows_equal(ref, load_table(tmp_path / "dask"))


def test_an_interrupted_batched_sweep_resumes_to_the_same_table(tmp_path):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(REFUSED.replace("samples = 6", "samples = 30").replace(
        '"constraint.T_x" = { grid = [0.0, 20.0] }\n"constraint.T_y" = { grid = [15.0, 30.0] }\n', ""))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "heli2dof", "sweep", str(spec_path), "--out", str(out), "--workers", "1",
           "--chunk-rows", "2", "--batch", "4"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and len(list((out / "runs").glob("part-*.parquet"))) < 4:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # between batches or inside one: its rows are not stored
    proc.wait()
    before = load_table(out)
    assert before is not None and 0 < before.num_rows < 60, "the sweep was not interrupted mid-way"
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"{60 - before.num_rows} new, {before.num_rows} already stored" in r.stdout
    raw = load_table(out, dedupe=False)
    assert sorted(raw.column("run").to_pylist()) == list(range(60))  # none lost, none doubled
    execute(parse_spec(spec_path), tmp_path / "one", workers=1, batch=1, progress=False)
    assert rows_equal(load_table(tmp_path / "one"), raw)


@settings(max_examples=60, deadline=None)
@given(n_runs=st.integers(0, 200), n_controllers=st.integers(1, 5), size=st.integers(1, 70),
       data=st.data())
def test_batches_hold_every_pending_run_once_grouped_by_controller(n_runs, n_controllers, size, data):
    from heli2dof.analysis.sweep_plan import batches

    todo = sorted(data.draw(st.sets(st.integers(0, max(0, n_runs - 1)), max_size=n_runs)))
    alone = data.draw(st.sets(st.integers(0, n_controllers - 1)))
    tasks = list(batches(iter(todo), n_controllers, size, alone))
    assert sorted(r for t in tasks for r in t) == todo
    for t in tasks:
        ci = {r % n_controllers for r in t}
        assert len(ci) == 1 and t == sorted(t) and 1 <= len(t) <= (1 if ci & alone else size)
    for ci in set(range(n_controllers)) - alone:  # a controller's batches are full but its last
        sizes = [len(t) for t in tasks if t[0] % n_controllers == ci]
        assert all(n == size for n in sizes[:-1])


@pytest.mark.parametrize("value", ["0", "-3", "x", "2.5"])
def test_a_bad_batch_flag_exits_2_naming_it(tmp_path, capsys, value):
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "case3_fair"\n')
    with pytest.raises(SystemExit) as exc:
        cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--batch", value])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--batch" in err and "expected an integer >= 1" in err and repr(value) in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ['"64"', "0", "-3", "true", "2.5", "[4]"])
def test_a_bad_batch_key_exits_2_naming_the_file_and_the_key(tmp_path, capsys, value):
    spec = tmp_path / "spec.toml"
    spec.write_text(f'scenario = "case3_fair"\nbatch = {value}\n')
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{spec}: batch: expected an integer >= 1" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_the_batch_key_sets_the_task_size_and_is_not_part_of_the_spec(tmp_path):
    plain = _spec(tmp_path, 'scenario = "case3_fair"\ncontrollers = ["pid"]\nsamples = 16\n[set]\nduration = 0.1\n'
                  '[vary]\n"disturbance.scale" = { uniform = [0.5, 1.5] }\n', "a.toml")
    keyed = _spec(tmp_path, 'batch = 1\n' + plain.text, "b.toml")
    assert (plain.batch, keyed.batch) == (None, 1) and plain.sha256 == keyed.sha256  # a sweep may resume with another
    execute(keyed, tmp_path / "out", workers=1, max_runs=4, progress=False)
    execute(plain, tmp_path / "out", workers=1, progress=False)
    sessions = json.loads((tmp_path / "out" / "manifest.json").read_text())["sessions"]
    assert [s["batch"] for s in sessions] == [1, 3]  # the key; then the default, capped: 12 runs left, 4 tasks
    with pytest.raises(SweepError, match=r"--batch 0: expected an integer >= 1"):
        execute(plain, tmp_path / "other", batch=0, progress=False)


def test_an_interrupted_dask_sweep_cancels_every_task_in_flight(monkeypatch):
    """Closing the row stream (an interrupt) cancels every submitted task, not only the first window."""
    import time as _time

    from distributed import Client, LocalCluster

    from heli2dof.analysis import sweep_backends

    def slow_task(payload, task):
        _time.sleep(0.05 if task[0] < 5 else 0.5)
        return [{"run": task[0]}]

    monkeypatch.setattr(sweep_backends, "_batch_task", slow_task)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        submitted = []
        real_submit = client.submit

        def recording_submit(*args, **kwargs):
            f = real_submit(*args, **kwargs)
            submitted.append(f)
            return f

        monkeypatch.setattr(client, "submit", recording_submit)
        rows = sweep_backends._dask_runner(client, {}, ([i] for i in range(40)))
        assert next(rows) == {"run": 0}
        for _ in range(4):  # each row consumed submits the next task: four beyond the first window
            next(rows)
        assert len(submitted) == 8 + 4
        in_flight = [f for f in submitted if f.status == "pending"]
        refills = [f for f in submitted[8:] if f.status == "pending"]
        assert refills  # the tasks the old runner forgot
        rows.close()
        deadline = _time.monotonic() + 10.0
        while _time.monotonic() < deadline and any(f.status == "pending" for f in in_flight):
            _time.sleep(0.05)
        # all cancelled, but for the one task the worker's thread had started (it cannot be stopped)
        assert sum(f.status != "cancelled" for f in in_flight) <= 1, [f.status for f in in_flight]
