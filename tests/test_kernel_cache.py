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
