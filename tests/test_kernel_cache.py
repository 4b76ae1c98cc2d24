"""Compiled kernels are cached per version of the sources: a constant changed in another module
(a slot of heli2dof.layout) can never be served from a kernel compiled before the change."""

import subprocess
import sys

from heli2dof import _jit


def test_cache_folder_is_named_after_the_sources(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "layout.py").write_text("X = 1\n")
    (pkg / "kernels.py").write_text("from .layout import X\n")
    first = _jit.source_key(pkg)
    assert _jit.source_key(pkg) == first  # stable
    (pkg / "layout.py").write_text("X = 2\n")  # the kernel's own file is unchanged
    assert _jit.source_key(pkg) != first


def test_numba_uses_the_keyed_folder_under_numba_cache_dir(tmp_path):
    import os

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = ("import heli2dof._jit, numba.core.config as c, pathlib; "
            "print(pathlib.Path(c.CACHE_DIR).relative_to(pathlib.Path(%r)))" % str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"src-{_jit.source_key()}"


_CALLER = '''
import numpy as np
from numba import njit
from heli2dof.controllers.lanes import backstepping_lanes
from heli2dof.sim.ensemble import LANES

@njit(cache=True, error_model="numpy", _nrt=False)
def call_law(law, ctx, p, xc, dxc, sig, work, ev, n):
    law(ctx, p, xc, dxc, sig, work, ev, n)

def run():
    a = lambda: np.zeros((1024, LANES))  # more rows than any layout has; no run (n = 0)
    call_law(backstepping_lanes, a(), a(), a(), a(), a(), a(), np.zeros(LANES, np.int64), 0)
    print("ok")
'''


def test_a_kernel_taking_a_cached_lane_law_loads_from_the_cache(tmp_path):
    """A cached kernel whose argument is the batched law (as the lane loops and the per-pass
    benchmarks pass it) is served from numba's cache in a second process: the cache's index
    pickles the law's dispatcher with the types of its inlined callees, and heli2dof._simd's
    vector type must come back as the type numba has a data model for (defined in a function, it
    came back as a new class: KeyError in numba's data model manager, measured)."""
    import os

    (tmp_path / "caller_of_law.py").write_text(_CALLER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    code = "import caller_of_law; caller_of_law.run()"
    for attempt in ("compiles and caches", "loads from the cache"):
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=tmp_path)
        assert out.returncode == 0 and out.stdout.strip() == "ok", (attempt, out.stderr[-3000:])


class _Terminal:
    """A stderr stand-in that says it is a terminal and keeps what was written."""

    def __init__(self, tty: bool = True):
        self.tty, self.text = tty, ""

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


def test_first_use_notice_names_the_cache_folder_on_a_terminal_when_it_is_empty(tmp_path):
    term = _Terminal()
    assert _jit.first_use_notice(str(tmp_path / "src-new"), term)
    assert term.text == (f"heli2dof: compiling the simulation kernels for these sources, once (a few minutes); "
                         f"cached in {tmp_path / 'src-new'}\n")
    (tmp_path / "src-empty").mkdir()
    assert _jit.first_use_notice(str(tmp_path / "src-empty"), _Terminal())


def test_first_use_notice_is_silent_with_a_filled_cache_or_off_a_terminal(tmp_path):
    filled = tmp_path / "src-filled"
    (filled / "sim_0123").mkdir(parents=True)  # numba keeps its index files in subfolders
    term = _Terminal()
    assert not _jit.first_use_notice(str(filled), term) and term.text == ""
    pipe = _Terminal(tty=False)
    assert not _jit.first_use_notice(str(tmp_path / "src-new"), pipe) and pipe.text == ""


def test_first_use_notice_is_printed_once_at_import_on_a_terminal(tmp_path):
    # a real terminal (a pseudo-terminal as stderr) and an empty cache: the import says so, once
    import os
    import pty

    main, child = pty.openpty()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    try:
        proc = subprocess.run([sys.executable, "-c", "import heli2dof._jit"], env=env, stderr=child, timeout=120)
        os.close(child)
        child = None
        text = b""
        while True:
            try:
                chunk = os.read(main, 4096)
            except OSError:  # EIO once the child's side is closed and drained
                break
            if not chunk:
                break
            text += chunk
    finally:
        if child is not None:
            os.close(child)
        os.close(main)
    assert proc.returncode == 0
    lines = text.decode().splitlines()
    assert lines == [f"heli2dof: compiling the simulation kernels for these sources, once (a few minutes); "
                     f"cached in {tmp_path / ('src-' + _jit.source_key())}"]
