import os

os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import settings

settings.register_profile("default", deadline=None, max_examples=200)
settings.load_profile("default")


def pytest_configure(config):
    """With test processes (pytest-xdist's ``-n N``, as ``make test`` runs), compile the kernels once
    in the controlling process's child before the workers start.

    Otherwise, on an empty numba cache, every worker compiles the same kernels at the same time
    (minutes each, with no lock between them), and a test that starts ``heli2dof`` in a process of
    its own and waits a minute for it to take its folder's lock would wait for a compile instead.
    On a filled cache this costs the load of the kernels, about a second."""
    import subprocess
    import sys
    import time

    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return  # a worker (the controller did it), or one process: the kernels compile where used
    code = "import heli2dof.controllers.registry, heli2dof.sim.ensemble_loop"
    sys.__stderr__.write("heli2dof tests: loading the kernels, compiling them first if the numba cache is empty "
                         "(a few minutes then)\n")
    sys.__stderr__.flush()
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if r.returncode != 0:
        import pytest

        raise pytest.UsageError(f"the kernels did not compile ({code}):\n{r.stderr}")
    sys.__stderr__.write(f"heli2dof tests: kernels ready in {time.monotonic() - t0:.0f} s\n")
    sys.__stderr__.flush()
