"""Helpers of the command-line tests: run files, waiting for a lock, a long run to interrupt."""

import csv
import fcntl
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from heli2dof import storage

SHORT = ["--set", "duration=0.05"]
RUN_FILES = {"trajectory.csv", "metrics.json", "scenario.toml", "figure.png", "figure.pdf"}
ENV = {**os.environ, "MPLBACKEND": "Agg"}


def _files(d: Path) -> set[str]:
    return {p.name for p in d.iterdir()}


def _complete(d: Path) -> dict:
    """The folder holds exactly one complete, parseable set of run files; returns the metrics."""
    names = _files(d)
    assert RUN_FILES <= names, names
    assert storage.MARKER_NAME not in names
    assert not [n for n in names if n.endswith(".tmp")], names
    with open(d / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    assert all(len(r) == len(rows[0]) for r in rows)
    t = [float(r[0]) for r in rows[1:]]
    assert t == sorted(t)
    return json.loads((d / "metrics.json").read_text())


def _wait_locked(folder: Path, proc, timeout: float = 60.0) -> None:
    """Wait until ``proc`` holds the lock of ``folder`` (it is then simulating)."""
    lock = folder / storage.LOCK_NAME
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        if lock.exists():
            fd = os.open(lock, os.O_RDWR)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(fd, fcntl.LOCK_UN)
            except OSError:
                return
            finally:
                os.close(fd)
        time.sleep(0.05)
    raise AssertionError("the run never took its lock")


def _long_run(out: Path) -> subprocess.Popen:
    # case3_fair completes (no early stop); 5000 s takes about 11 s here, far longer than the test needs
    return subprocess.Popen([sys.executable, "-m", "heli2dof", "run", "case3_fair", "--set", "duration=5000",
                             "--set", "record_every=100", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
