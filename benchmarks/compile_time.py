"""Cold compile time of heli2dof's kernels: what the first use after an install (or a source change) waits for.

A fresh process with an empty numba cache (a temporary ``NUMBA_CACHE_DIR``, so the user's cache is
neither read nor touched) imports the modules whose kernels are compiled at import (explicit
signatures): by default :mod:`heli2dof.controllers.registry` (the one-run loops and the laws) and
:mod:`heli2dof.sim.ensemble_loop` (the lane loops and the lane laws). numba's compile events give
each top-level kernel's compile time in CPU seconds of the process. Prints one line per kernel of
more than half a second (``compile_cpu_s KERNEL: S``) and, last, ``compile_cpu_s_total: S`` (the
import's CPU seconds in all, compile included).

Run: ``python benchmarks/compile_time.py [MODULE ...]`` (a few minutes: it compiles everything once).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

DEFAULT_MODULES = ("heli2dof.controllers.registry", "heli2dof.sim.ensemble_loop")

#: Run in the fresh process: times every outermost compile event (nested ones are the kernels a
#: kernel calls, counted in their caller's time).
CHILD = r'''
import importlib, sys, time
import numba.core.event as ev

times = []

class Timer(ev.Listener):
    def __init__(self):
        self.started = []

    def on_start(self, event):
        self.started.append(time.process_time())

    def on_end(self, event):
        t0 = self.started.pop()
        if not self.started:
            f = getattr(event.data.get("dispatcher"), "py_func", None)
            times.append((f.__qualname__ if f is not None else "?", time.process_time() - t0))

ev.register("numba:compile", Timer())
t0 = time.process_time()
for m in sys.argv[1:]:
    importlib.import_module(m)
total = time.process_time() - t0
for name, s in times:
    if s > 0.5:
        print(f"compile_cpu_s {name}: {s:.1f}")
print(f"compile_cpu_s_total: {total:.1f}")
'''


def main(argv=None) -> int:
    modules = list(argv if argv is not None else sys.argv[1:]) or list(DEFAULT_MODULES)
    bad = [m for m in modules if not m.startswith("heli2dof")]
    if bad:
        print(f"compile_time.py: {', '.join(bad)}: expected heli2dof modules (such as {DEFAULT_MODULES[0]})",
              file=sys.stderr)
        return 2
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory(prefix="heli2dof-compile-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        r = subprocess.run([sys.executable, "-c", CHILD, *modules], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
        print(f"compile_time.py: importing {' '.join(modules)} failed: {last}", file=sys.stderr)
        return 2
    print(r.stdout, end="")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
