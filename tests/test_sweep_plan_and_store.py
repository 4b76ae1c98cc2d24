"""A sweep plans lazily, says how many runs and how long before any work, refuses a huge session
unless --max-runs allows it, and verifies every file it reads back (recovering or refusing)."""

from __future__ import annotations

import json
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heli2dof import cli
from heli2dof.analysis.sweep import execute, load_table, parse_spec, rows_equal
from heli2dof.analysis.sweep_plan import pending

SMALL = """\
scenario = "case1_fair"
controllers = ["proposed"]
samples = 6
seed = 3
[set]
duration = 0.1
[vary]
"plant.uncertainty.T_pp" = { uniform = [-0.2, 0.2] }
"""

#: four 10-point grids x SAMPLES samples: 4e8 runs with SAMPLES = 40000 (the issue's example)
GRID = ", ".join(f"{0.1 * (i + 1):.1f}" for i in range(10))
HUGE = f"""\
scenario = "case1_fair"
controllers = ["proposed"]
samples = SAMPLES
[set]
duration = 0.1
[vary]
"controller.tau" = {{ grid = [{", ".join(f"{0.01 * (i + 1):.2f}" for i in range(10))}] }}
"disturbance.scale" = {{ grid = [{GRID}] }}
"plant.uncertainty.T_pp" = {{ grid = [{", ".join(f"{0.01 * i:.2f}" for i in range(10))}] }}
"plant.uncertainty.T_yy" = {{ grid = [{", ".join(f"{0.01 * i:.2f}" for i in range(10))}] }}
"plant.uncertainty.L_ff" = {{ uniform = [-0.1, 0.1] }}
"""


@given(n=st.integers(0, 300), data=st.data(), limit=st.one_of(st.none(), st.integers(0, 400)))
@settings(max_examples=200, deadline=None)
def test_pending_is_the_plan_minus_the_stored_runs(n, data, limit):
    done = np.array(sorted(data.draw(st.sets(st.integers(0, max(0, n + 5)), max_size=50))), dtype=np.int64)
    want = [r for r in range(n) if r not in set(done.tolist())]
    assert list(pending(n, done, limit)) == (want if limit is None else want[:limit])


def test_a_4e8_run_spec_is_refused_at_once_with_the_count_and_an_estimate(tmp_path, capsys):
    spec = tmp_path / "huge.toml"
    spec.write_text(HUGE.replace("SAMPLES", "40000"))
    t0 = time.perf_counter()
    code = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1"])
    elapsed = time.perf_counter() - t0
    cap = capsys.readouterr()
    assert code == 2 and elapsed < 10
    assert "400000000 runs planned" in cap.out and "estimated" in cap.out
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and str(spec) in err and "--max-runs" in err and "1,000,000" in err
    assert not (tmp_path / "out").exists()  # refused before anything was written


def _peak_python_memory(argv) -> float:
    """Peak bytes of Python allocations while ``heli2dof ARGV`` runs (exit 0 asserted)."""
    tracemalloc.start()
    try:
        assert cli.main(argv) == 0
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_with_max_runs_a_huge_spec_starts_and_its_plan_is_not_held_in_memory(tmp_path, capsys):
    """3e6 planned runs held as a list would take > 100 MB; the session's Python allocations stay small."""
    spec = tmp_path / "big.toml"
    spec.write_text(HUGE.replace("SAMPLES", "300"))
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "warm"), "--workers", "1", "--max-runs", "1"]) == 0
    capsys.readouterr()  # the libraries are imported now: what is measured below is the session itself
    argv = ["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "--max-runs"]
    peak = _peak_python_memory(argv + ["2"])
    assert "3000000 runs planned" in capsys.readouterr().out
    assert peak < 40e6, f"peak {peak / 1e6:.0f} MB"
    assert load_table(tmp_path / "out").column("run").to_pylist() == [0, 1]
    peak = _peak_python_memory(argv + ["1"])  # resume does not materialise the plan either
    assert peak < 40e6 and load_table(tmp_path / "out").column("run").to_pylist() == [0, 1, 2]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    (d / "spec.toml").write_text(SMALL)
    execute(parse_spec(d / "spec.toml"), d / "out", workers=1, progress=False)
    return load_table(d / "out")


def _truncate(p):
    p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2])


def _garble(p):
    b = bytearray(p.read_bytes())
    b[len(b) // 3: len(b) // 3 + 64] = b"\xff" * 64
    p.write_bytes(bytes(b))


def _other_table(p):
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"run": [0, 1], "x": [1.0, 2.0]}), p)


def _out_of_plan(p):
    import pyarrow.parquet as pq

    t = pq.read_table(p)
    pq.write_table(t.set_column(0, "run", __import__("pyarrow").array([10 ** 6] * t.num_rows)), p)


def _empty(p):
    p.write_bytes(b"")


DAMAGE = [_truncate, _garble, _other_table, _out_of_plan, _empty]


@pytest.mark.parametrize("damage", DAMAGE, ids=[d.__name__ for d in DAMAGE])
@pytest.mark.parametrize("which", ["chunk", "table"])
def test_a_damaged_store_is_refused_by_the_report_and_recovered_by_resume(tmp_path, capsys, reference, damage, which):
    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL)
    out = tmp_path / "out"
    if which == "chunk":
        execute(parse_spec(spec), out, workers=1, max_runs=4, chunk_rows=2, progress=False)
        victim = sorted((out / "runs").glob("part-*.parquet"))[0]
    else:
        execute(parse_spec(spec), out, workers=1, progress=False)
        victim = out / "runs.parquet"
    damage(victim)
    capsys.readouterr()
    assert cli.main(["sweep-report", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(victim) in err and "damaged" in err and "heli2dof sweep" in err
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    cap = capsys.readouterr()
    assert f"{victim}: damaged" in cap.out + cap.err and "run again" in cap.out + cap.err
    assert rows_equal(load_table(out), reference)  # every row back, none missing
    assert list((out / "damaged").iterdir())  # the damaged file is kept aside
    assert cli.main(["sweep-report", str(out)]) == 0


@pytest.mark.parametrize("name", ["manifest.json", "spec.json"])
@pytest.mark.parametrize("content", [b"", b"{not json", b"[1, 2]", b"\xff\xfe"])
def test_a_damaged_record_is_refused_naming_it(tmp_path, capsys, name, content):
    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL)
    out = tmp_path / "out"
    execute(parse_spec(spec), out, workers=1, progress=False)
    (out / name).write_bytes(content)
    capsys.readouterr()
    assert cli.main(["sweep-report", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(out / name) in err
    if name == "manifest.json":
        assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
        assert str(out / name) in capsys.readouterr().err


def test_a_complete_sweep_with_a_file_missing_is_not_reported_with_rows_silently_missing(tmp_path, capsys):
    import pyarrow.parquet as pq

    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL)
    out = tmp_path / "out"
    execute(parse_spec(spec), out, workers=1, progress=False)
    t = pq.read_table(out / "runs.parquet")
    pq.write_table(t.slice(0, 3), out / "runs.parquet")  # a valid file with rows gone
    capsys.readouterr()
    assert cli.main(["sweep-report", str(out)]) == 2
    assert "files are missing" in capsys.readouterr().err
    assert json.loads((out / "manifest.json").read_text())["state"] == "complete"


SIZES = [  # (spec change, extra options, exit status, words in the message)
    ("samples = 6", "samples = 1000000000000000000000000000000", [], 2, "largest run index"),
    ("duration = 0.1", "duration = 1e308", [], 2, "duration"),
    ("duration = 0.1", "dt = 1e-308", [], 2, "dt"),
    ("seed = 3", "seed = 1000000000000000000000000000000", [], 0, ""),
    ("", "", ["--max-runs", str(10 ** 30)], 0, ""),
    ("", "", ["--workers", str(10 ** 9)], 2, "--workers"),
    ("", "", ["--chunk-rows", str(10 ** 30)], 0, ""),
    ("", "", ["--backend", "dask", "--connect-timeout", "nan"], 2, "--connect-timeout"),
]


@pytest.mark.parametrize("old,new,options,code,words", SIZES, ids=[f"{n or ' '.join(o)}" for _, n, o, _, _ in SIZES])
def test_sizes_near_the_integer_and_float_range(tmp_path, capsys, old, new, options, code, words):
    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL.replace(old, new) if old else SMALL)
    got = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", *options])
    err = capsys.readouterr().err
    assert got == code, err
    assert "Traceback" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and words in err and str(spec) in err
