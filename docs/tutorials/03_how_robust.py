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
# # Tutorial 3: how robust is it?
#
# One run says little: the plant's parameters are uncertain, the disturbance's phase is
# arbitrary, the start varies. A sweep draws them and runs every controller on **the same
# draws**, so controllers can be compared draw by draw (paired), not by overlapping intervals.
#
# This sweep is small on purpose, to finish in well under a minute on a 2-core machine: 12 draws
# at each of two levels of parameter error (+-10 % and +-40 %), for the proposed controller and
# PID, 48 runs of the full 50 s of `case1_fair`. [ROBUSTNESS.md](../../ROBUSTNESS/) is the same
# study with 40 draws at five levels and three controllers.

# %%
# %matplotlib inline
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

work = Path(tempfile.mkdtemp(prefix="heli2dof_t3_"))


def cli(*args):
    """Run ``heli2dof ARGS`` (as ``python -m heli2dof``) in the work folder; print its output, stop on failure."""
    r = subprocess.run([sys.executable, "-m", "heli2dof", *args], cwd=work, capture_output=True, text=True)
    print(r.stdout + r.stderr)
    assert r.returncode == 0, f"exit status {r.returncode}"


# %% [markdown]
# ## The spec
#
# A spec names the scenario, the controllers, the number of draws and the seed, fixed overrides
# (`[set]`), named scale axes (`[scale]`: here the relative error r) and what is drawn
# (`[vary]`): every plant parameter in [-r, r] around the nominal, the disturbance's amplitude
# and phase. The draws of key K for sample s depend only on the seed, s and K, so every
# controller and every level sees the same ones.

# %%
params = ["T_pp", "T_yy", "l_a", "m_v", "D_pp", "D_yy", "L_ff", "L_fd", "L_df", "L_dd"]
spec = "\n".join([
    'scenario = "case1_fair"',
    'controllers = ["proposed", "pid"]',
    "samples = 12",
    "seed = 7",
    "",
    "[scale]",
    "relative_error = [0.1, 0.4]",
    "",
    "[vary]",
    *[f'"plant.uncertainty.{p}" = {{ uniform = [-1.0, 1.0], scale = "relative_error" }}' for p in params],
    '"disturbance.scale" = { uniform = [0.5, 1.5] }',
    '"disturbance.phase" = { uniform = [0.0, 6.283185307179586] }',
])
(work / "robust.toml").write_text(spec)
print(spec)

# %% [markdown]
# ## Run it
#
# `heli2dof sweep` prints its plan and an estimate before it starts, uses all cores, and can be
# interrupted and resumed (run the same command again). `--backend dask` runs the same spec on a
# Dask cluster ([Sweeps](../../guides/sweeps/)).

# %%
cli("sweep", "robust.toml", "--out", "sweep", "--workers", "2")

# %% [markdown]
# ## The table
#
# One row per run in Parquet: the varied keys, the status, the metrics and the claim verdicts
# C1-C3. `load_table` gives a `pyarrow.Table` (verified against the sweep's manifest);
# `to_pandas()` makes it a DataFrame.

# %%
from heli2dof.analysis.sweep import load_table

df = load_table(work / "sweep").to_pandas()
print(len(df), "runs;", ", ".join(df.columns[:12]), ", ...")
df[["run", "sample", "relative_error", "controller", "status", "constraint_met", "iae_pitch", "iae_yaw", "C1", "C3"]].head(8)

# %% [markdown]
# The share of runs meeting the constraint (C1) and converging (C3), per level and controller:

# %%
summary = (df.assign(C1_holds=df["C1"] == "holds", C3_holds=df["C3"] == "holds")
             .groupby(["relative_error", "controller"])[["C1_holds", "C3_holds"]].mean())
summary

# %% [markdown]
# ## Paired, draw by draw
#
# Because both controllers ran on the same draws, the IAE difference can be taken per draw.
# Among the draws where both completed:

# %%
iae = df.assign(iae=df["iae_pitch"] + df["iae_yaw"]).pivot_table(
    index=["relative_error", "sample"], columns="controller", values="iae")
done = df.pivot_table(index=["relative_error", "sample"], columns="controller",
                      values="status", aggfunc=lambda s: (s == "completed").all())
both = iae[done.all(axis=1)]
lower = (both["proposed"] < both["pid"]).sum()
print(f"the proposed controller's IAE is lower than PID's on {lower} of {len(both)} paired draws")

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
for name, g in df.groupby("controller"):
    x = np.sort((g["iae_pitch"] + g["iae_yaw"]).to_numpy())
    a.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=name)
a.set_xlabel("IAE, pitch + yaw (rad s)")
a.set_ylabel("share of runs")
a.set_title("IAE distribution, both levels")
a.legend()
lim = [both.min().min() * 0.9, both.max().max() * 1.1]
b.plot(lim, lim, color="0.6", lw=1)
for r_, g in both.groupby(level="relative_error"):
    b.scatter(g["pid"], g["proposed"], s=18, label=f"r = {r_:g}")
b.set_xlabel("PID IAE (rad s)")
b.set_ylabel("proposed IAE (rad s)")
b.set_title("paired draws (below the line: proposed lower)")
b.legend()
fig.tight_layout()
display(fig)
plt.close(fig)

# %% [markdown]
# ## The report
#
# `heli2dof sweep-report` writes `summary.md` with the same shares, their 95 % Wilson intervals
# (with 12 draws they are wide: say so when you quote one), the error distributions and the
# worst run with the command that reproduces it.

# %%
cli("sweep-report", "sweep")
report = (work / "sweep" / "summary.md").read_text()
overall = report[report.index("## Overall"):report.index("![")]  # the tables; the figure is shown below
display(Markdown(overall))
display(Image(filename=str(work / "sweep" / "figures" / "claims_vs_relative_error.png")))

# %% [markdown]
# For the paired tests the reports use (exact McNemar on success, Wilcoxon signed-rank on IAE),
# see `heli2dof.analysis.paired` in the [Python API](../../reference/api/).
# Next: [a gymnasium agent](../04_gymnasium_agent/).
