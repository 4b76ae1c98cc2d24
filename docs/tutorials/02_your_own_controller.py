# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial 2: bring your own controller
#
# A controller is any class (or factory) that is called with the scenario and returns an object
# with `step(obs) -> (u1, u2)`: the two commanded voltages, before saturation, once per control
# period. `reset(obs)` (once at t = 0) and `signals() -> dict` (extra columns of trajectory.csv)
# are optional. It runs on the same plant, sensor, actuator and saturation as the built-in laws,
# in the sampled loop at the scenario's `loop.rate` (1 kHz by default).
#
# We write a PD controller, run it, compare it with the paper's controller, PID and LQR in one
# table, and then run all of them the way a rig would: encoders, a filtered velocity and an
# actuator lag. Every run is the full 50 s of `case1_fair`.

# %%
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from IPython.display import Image, Markdown, display

import heli2dof

work = Path(tempfile.mkdtemp(prefix="heli2dof_t2_"))


def cli(*args):
    """Run ``heli2dof ARGS`` (as ``python -m heli2dof``) in the work folder; print its output, stop on failure."""
    r = subprocess.run([sys.executable, "-m", "heli2dof", *args], cwd=work, capture_output=True, text=True)
    print(r.stdout + r.stderr)
    assert r.returncode == 0, f"exit status {r.returncode}"


# %% [markdown]
# ## The controller
#
# `obs` has `t`, `y` and `y_dot` (the sensor's output, quantised, noisy, filtered and delayed as
# the scenario says), the reference `xd`, `xd_dot`, `xd_ddot`, the bounds `Qf`, `Qg`, `omega`,
# `omega_dot`, the limits `u_min`, `u_max` (arrays `[pitch, yaw]`) and `preview(t)`, the
# reference and constraint at a future time. This PD law asks for the acceleration
# `v = x_d'' - kp e - kd e'` and inverts the scenario's *nominal* model (6)-(7), the same model
# every built-in controller knows. It is the repository's `examples/pd_controller.py`, which
# we copy into the work folder as `pd.py`, since the command line loads a controller from a file
# (`PATH.py:NAME`).

# %%
EXAMPLE = Path(heli2dof.__file__).resolve().parents[2] / "examples" / "pd_controller.py"
source = EXAMPLE.read_text()
display(Markdown(f"```python\n{source}```"))
(work / "pd.py").write_text(source)
sys.path.insert(0, str(work))
from pd import PDController  # noqa: E402

# %% [markdown]
# ## One run
#
# `heli2dof.simulate(scenario, controller=...)` takes the class itself (or `"pd.py:PDController"`,
# or any name `heli2dof compare` accepts, such as `"pid"`). The scenario is switched to the
# sampled loop, as a rig runs.

# %%
sc = heli2dof.load_scenario("case1_fair")
r = heli2dof.simulate(sc, controller=PDController)
print(r.status, "| constraint met:", r.constraint_met)
print("own signals recorded:", [c for c in r.columns if c.startswith("pd_")])

# %% [markdown]
# A controller that raises, or returns NaN or the wrong shape, does not crash anything: the run
# stops with status `controller_error`, the time, the message and the line of your code. Here a
# controller that fails after 0.1 s:

# %%
class Fragile(PDController):
    def step(self, obs):
        if obs.t > 0.1:
            raise ZeroDivisionError("my bug")
        return super().step(obs)


bad = heli2dof.simulate(sc, controller=Fragile)
print(bad.status, "at", bad.end_time, "s:", bad.message)

# %% [markdown]
# ## The comparison table
#
# `heli2dof compare` runs several controllers on the same scenario and writes `comparison.md`,
# `comparison.csv` and an overlay figure. The built-ins run in the scenario's loop (continuous
# here, the paper's idealisation), a Python controller in the sampled loop; the table says so.

# %%
cli("compare", "case1_fair", "--controllers", "proposed,pid,lqr,pd.py:PDController", "--out", "cmp")
text = (work / "cmp" / "comparison.md").read_text()
display(Markdown(text[text.index("| controller"):].split("\n\n")[0]))
display(Image(filename=str(work / "cmp" / "tracking.png")))

# %% [markdown]
# Read the table by column, not by a single score: the PD law has no integral action, so look at
# its settling time on pitch, where the plant's model error (the scenario's uncertainty) leaves
# an offset that the observer-based and integrating controllers remove.
#
# ## Run it as a rig would
#
# Now every controller runs sampled at 1 kHz from AERO-like encoders (2048 / 4096 counts per
# revolution), with the velocity from Quanser's second-order filter and a 0.05 s first-order lag
# between the saturated command and the rotor voltage. Every key is on the
# [scenario keys](../../reference/scenario-keys/) page; `--set` takes any of them.

# %%
rig = ["--set", 'loop.mode="sampled"', "--set", "sensor.counts_per_rev=[2048, 4096]",
       "--set", 'sensor.velocity="filter"', "--set", "actuator.time_constant=0.05"]
cli("compare", "case1_fair", "--controllers", "proposed,pid,lqr,pd.py:PDController", "--out", "cmp_rig", *rig)
text = (work / "cmp_rig" / "comparison.md").read_text()
display(Markdown(text[text.index("| controller"):].split("\n\n")[0]))

# %% [markdown]
# trajectory.csv of each run now records the measurement (`y1`, `y1_dot`, ...) and the voltage
# that reached the rotors after the lag (`v1`, `v2`) beside the true state. The
# [sampled loop guide](../../guides/sampled-loop/) lists every realism key, and
# [REALISM.md](../../REALISM/) adds them one at a time for the built-in controllers.
# Next: [how robust is it](../03_how_robust/).
