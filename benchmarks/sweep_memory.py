"""Memory of a huge sweep: a 4e8-run spec (four 10-point grids x 40000 samples, case1_fair, 2 s)
is first refused (exit 2, with the count and the estimate), then run with ``--max-runs`` for
``--seconds`` while the RSS of the sweep process and of its workers is sampled every 5 s; then
it is interrupted with SIGINT (exit 130, the rows kept).

Prints the refusal time, one ``t=... sweep process RSS ... MB  workers ... MB`` line per sample,
the runs stored, and as its last line ``sweep_rss_growth_mb: X`` (last sample minus the one at 10 s).

Run: ``python benchmarks/sweep_memory.py [--seconds 70] [--workers 2]`` (needs psutil).
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GRID = ", ".join(f"{0.1 * (i + 1):.1f}" for i in range(10))
SPEC = f"""\
scenario = "case1_fair"
controllers = ["proposed"]
samples = 40000
seed = 1
[set]
duration = 2.0
[vary]
"controller.tau" = {{ grid = [{", ".join(f"{0.01 * (i + 1):.2f}" for i in range(10))}] }}
"disturbance.scale" = {{ grid = [{GRID}] }}
"plant.uncertainty.T_pp" = {{ grid = [{", ".join(f"{0.01 * i:.2f}" for i in range(10))}] }}
"plant.uncertainty.T_yy" = {{ grid = [{", ".join(f"{0.01 * i:.2f}" for i in range(10))}] }}
"plant.uncertainty.L_ff" = {{ uniform = [-0.2, 0.2] }}
"""


def main() -> None:
    import psutil

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=70.0)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec, out = Path(tmp) / "huge.toml", Path(tmp) / "out"
        spec.write_text(SPEC)
        cmd = [sys.executable, "-m", "heli2dof", "sweep", str(spec), "--out", str(out), "--workers", str(a.workers)]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        print(f"refused: exit {r.returncode} after {time.perf_counter() - t0:.1f} s")
        print(r.stdout.strip())
        print(r.stderr.strip())
        t0 = time.time()
        p = subprocess.Popen(cmd + ["--max-runs", str(10 ** 9)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
        proc = psutil.Process(p.pid)
        samples = []
        while time.time() - t0 < a.seconds:
            try:
                rss = proc.memory_info().rss
                kids = sum(c.memory_info().rss for c in proc.children(recursive=True))
            except psutil.Error:
                break
            samples.append((time.time() - t0, rss / 1e6, kids / 1e6))
            print(f"t={samples[-1][0]:5.1f} s  sweep process RSS {samples[-1][1]:7.1f} MB  "
                  f"workers {samples[-1][2]:7.1f} MB", flush=True)
            time.sleep(5.0)
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=120)
        print(f"interrupted: exit {p.returncode}")
        from heli2dof.analysis.sweep import load_table

        t = load_table(out)
        print(f"runs stored: {0 if t is None else t.num_rows}")
        at10 = next((s for s in samples if s[0] >= 10.0), samples[-1])
        print(f"sweep_rss_growth_mb: {samples[-1][1] - at10[1]:.1f}")


if __name__ == "__main__":
    main()
