"""Reading a sweep's store back, verified: every Parquet file and JSON record is checked before
it is used, so a damaged file (a full disk, a copy cut short, another tool) is never read blindly.

* :func:`read_store` reads ``runs.parquet`` and the chunk files ``runs/part-*.parquet``; a file
  that cannot be read, or whose columns or ``run`` values are not the sweep's, is returned as
  damaged with the reason, never silently left out.
* :func:`set_aside` moves a damaged file to ``DIR/damaged/``: a resumed sweep then reruns the runs
  it held (they are no longer stored, and the plan knows them by index).
* :func:`read_json` reads ``manifest.json`` or ``spec.json``, or says which file is damaged.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..errors import DamagedStore, ScenarioError  # noqa: F401 - DamagedStore re-exported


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
