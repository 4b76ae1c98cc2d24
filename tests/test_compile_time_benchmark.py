"""benchmarks/compile_time.py: the cold compile time of the kernels, in a cache of its own."""

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "compile_time.py"


def _run(*args, env=None):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


def test_it_compiles_in_a_fresh_cache_and_prints_each_kernel_and_the_total(tmp_path):
    # the user's cache (here an empty folder) is neither read nor written: the laws compile anyway
    r = _run("heli2dof.controllers.linear", env={"NUMBA_CACHE_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    kernels = dict(re.findall(r"^compile_cpu_s (\w+): ([\d.]+)$", r.stdout, re.M))
    assert "pid_law" in kernels and float(kernels["pid_law"]) > 0.5
    total = re.fullmatch(r"compile_cpu_s_total: ([\d.]+)", [ln for ln in lines if ln.startswith("compile_cpu_s_total")][0])
    assert float(total.group(1)) >= sum(float(s) for s in kernels.values())
    assert list(tmp_path.iterdir()) == []


def test_a_module_outside_heli2dof_or_one_that_fails_to_import_exits_2():
    r = _run("os")
    assert r.returncode == 2 and "os: expected heli2dof modules" in r.stderr
    r = _run("heli2dof.no_such_module")
    assert r.returncode == 2 and "ModuleNotFoundError" in r.stderr and "Traceback" not in r.stderr
