"""Reading a sweep's store back, verified: every Parquet file and JSON record is checked before
it is used, so a damaged file (a full disk, a copy cut short, another tool) is never read blindly.

* :func:`read_store` reads ``runs.parquet`` and the chunk files ``runs/part-*.parquet``; a file
  that cannot be read, or whose columns or ``run`` values are not the sweep's, is returned as
  damaged with the reason, never silently left out.
* :func:`set_aside` moves a damaged file to ``DIR/damaged/``: a resumed sweep then reruns the runs
  it held (they are no longer stored, and the plan knows them by index).
* :func:`read_json` reads ``manifest.json`` or ``spec.json``, or says which file is damaged.

And the table itself: its columns (:func:`schema`), its chunk files written atomically
(:func:`write_parquet`), the whole table read back (:func:`load_table`), the check that a folder
is this spec's (:func:`check_folder`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..errors import DamagedStore, ScenarioError, SweepError  # noqa: F401 - DamagedStore re-exported
from ..codes import AXES
from ..storage import LOCK_NAME, atomic_path

#: Per-axis metrics stored as ``<name>_pitch``, ``<name>_yaw``.
PAIR_METRICS = ("iae", "max_abs_error", "max_abs_error_constrained", "final_max_abs_error",
                "saturation_fraction", "control_energy", "worst_violation", "rmse")
#: The claims of :func:`heli2dof.analysis.rules.basic_claims` stored per run (their verdicts).
CLAIMS = ("C1", "C2", "C3")


def parquet_files(out: Path) -> list[Path]:
    """``runs.parquet`` (if any), then the chunk files in name order."""
    d = out / "runs"
    parts = sorted(d.glob("part-*.parquet")) if d.is_dir() else []
    return ([out / "runs.parquet"] if (out / "runs.parquet").is_file() else []) + parts


def read_json(path: Path, what: str = "a sweep record"):
    """The JSON object in ``path``; :class:`ScenarioError` naming the file if it is missing or damaged."""
    try:
        obj = json.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{path}: missing ({what}); not a complete sweep folder") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"{path}: damaged ({type(exc).__name__}: {exc}); it is {what}: restore it, or delete "
                            "the folder and run the sweep again") from None
    if not isinstance(obj, dict):
        raise ScenarioError(f"{path}: damaged (expected a JSON object, got {type(obj).__name__}); it is {what}")
    return obj


def _read_one(path: Path, columns: list | None, n_runs: int | None):
    """``(table, None)`` or ``(None, reason)``."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    try:
        t = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        return None, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'unreadable'}"
    if "run" not in t.column_names or not pa.types.is_integer(t.schema.field("run").type):
        return None, "no integer run column"
    if columns is not None and t.column_names != list(columns):
        return None, "its columns are not those of the sweep's manifest"
    runs = t.column("run")
    if runs.null_count:
        return None, "a row without a run index"
    if t.num_rows and n_runs is not None:
        lo, hi = pc.min(runs).as_py(), pc.max(runs).as_py()
        if lo < 0 or hi >= n_runs:
            return None, f"run indices {lo}..{hi} outside the plan's 0..{n_runs - 1}"
    return t, None


def read_store(out: Path, columns: list | None = None, n_runs: int | None = None) -> tuple[list, dict]:
    """``([(path, table), ...] of the good files, {path: reason} of the damaged ones)``."""
    good, damaged = [], {}
    for f in parquet_files(out):
        t, why = _read_one(f, columns, n_runs)
        if t is None:
            damaged[f] = why
        else:
            good.append((f, t))
    return good, damaged


def set_aside(out: Path, damaged: dict, log=None) -> None:
    """Move each damaged file to ``out/damaged/`` (kept for inspection, no longer read)."""
    dest = out / "damaged"
    dest.mkdir(exist_ok=True)
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
    for f, why in damaged.items():
        f.replace(dest / f"{f.name}.{stamp}")
        if log is not None:
            log(f"heli2dof: {f}: damaged ({why}); moved to {dest}/, its runs will be run again")


def schema(spec):
    """The Arrow schema of the table of ``spec``."""
    import pyarrow as pa

    types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
    fields = [pa.field("run", pa.int64()), pa.field("point", pa.int64()), pa.field("sample", pa.int64()),
              pa.field("controller", pa.string())]
    if spec.controller_paths:  # only a sweep with a Python controller has it: the tables of the others are unchanged
        fields.append(pa.field("controller_path", pa.string()))
    fields += [pa.field(c, types[t]) for c, _, _, t in spec.param_columns]
    fields += [pa.field("status", pa.string()), pa.field("end_time", pa.float64()), pa.field("event_time", pa.float64()),
               pa.field("constraint_met", pa.bool_()), pa.field("first_violation_time", pa.float64()),
               pa.field("worst_violation", pa.float64())]
    fields += [pa.field(f"{m}_{a}", pa.float64()) for m in PAIR_METRICS for a in AXES]
    fields += [pa.field("violation_steps", pa.int64())]
    fields += [pa.field(c, pa.string()) for c in CLAIMS]
    fields += [pa.field("message", pa.string()), pa.field("wall_time", pa.float64())]
    return pa.schema(fields)


def write_parquet(rows: list[dict], sch, path: Path) -> None:
    """``rows`` as a Parquet file of schema ``sch`` into ``path``, atomically (:func:`heli2dof.storage.atomic_path`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    with atomic_path(path, "wb") as fh:
        pq.write_table(pa.Table.from_pylist(rows, schema=sch), fh)


def chunk_files(out: Path) -> list[Path]:
    """The chunk files ``out/runs/part-*.parquet`` in name order (none without that folder)."""
    d = out / "runs"
    return sorted(d.glob("part-*.parquet")) if d.is_dir() else []


def load_table(out: str | Path, dedupe: bool = True):
    """Every row of the sweep in ``out`` as a ``pyarrow.Table`` sorted by ``run`` (None without rows).

    Reads ``runs.parquet`` and the chunk files, each verified against the manifest
    (:mod:`heli2dof.analysis.sweep_store`): a damaged file is a :class:`DamagedStore` naming it,
    never a table with its rows silently missing. With ``dedupe`` a run held twice (possible
    only if a process died between writing ``runs.parquet`` and removing the chunks) is kept once.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    out = Path(out)
    columns = n_runs = None
    if (out / "manifest.json").is_file():
        m = read_json(out / "manifest.json", "the sweep's manifest")
        columns, n_runs = m.get("columns"), m.get("n_runs")
    good, damaged = read_store(out, columns, n_runs if isinstance(n_runs, int) else None)
    if damaged:
        raise DamagedStore(out, damaged)
    if not good:
        return None
    tables = [t for _, t in good]
    t = pa.concat_tables(tables, promote_options="default") if len(tables) > 1 else tables[0]
    t = t.take(pc.sort_indices(t, [("run", "ascending")]))
    if dedupe and t.num_rows:
        runs = t.column("run").to_numpy()
        keep = np.ones(runs.size, bool)
        keep[1:] = runs[1:] != runs[:-1]
        if not keep.all():
            t = t.filter(pa.array(keep))
    return t


def recover(spec, out: Path, log=None) -> None:
    """Set aside every damaged file of the store in ``out`` (its runs are then run again)."""
    good, damaged = read_store(out, schema(spec).names, spec.n_runs)
    if damaged:
        set_aside(out, damaged, log)


def check_folder(spec, out: Path) -> dict | None:
    """The existing manifest if ``out`` is a folder of this spec, None if new; refuses otherwise."""
    man = out / "manifest.json"
    if man.is_file():
        try:
            m = read_json(man, "the sweep's manifest")
        except ScenarioError as exc:
            raise SweepError(f"{exc}; heli2dof cannot resume this folder") from None
        if m.get("spec_sha256") != spec.sha256:
            raise SweepError(
                f"{out}: made from a different spec ({m.get('spec_file')}, sha256 {str(m.get('spec_sha256'))[:12]}) "
                f"than {spec.path} (sha256 {spec.sha256[:12]}): its rows would not belong to this sweep; "
                "use another --out, or delete the folder to start over")
        return m
    if out.exists() and (not out.is_dir() or any(p.name != LOCK_NAME for p in out.iterdir())):
        raise SweepError(f"{out}: exists and is not a sweep folder (no manifest.json); use another --out")
    return None
