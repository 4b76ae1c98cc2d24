"""What a run says about itself: the status line, the headline, the figure's title, time span
and legends, and the result files of runs whose signals are partial.
"""

import csv
import fcntl
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import heli2dof
from heli2dof import storage
from heli2dof.cli import main
from heli2dof.errors import InputError, OutputBusy, RequestError, ResourceLimitError

from .cli_helpers import ENV, RUN_FILES, SHORT, _complete, _files, _long_run, _wait_locked  # noqa: F401


# ---------------------------------------------------------------- 5. status line and figures
def test_status_line_and_title_say_what_happened_case3(tmp_path, capsys):
    out = tmp_path / "c3"
    assert main(["run", "case3", "--out", str(out)]) == 0
    line = capsys.readouterr().out
    m = _complete(out)
    # case 3 as printed lifts the body past vertical: the rig's range stops it (it used to run on to 76 rad)
    assert m["status"] == "out_of_range"  # the status stays the run's ending
    assert m["summary"].startswith("stopped at t = 2.338 s of 50 s: pitch angle 1.57 rad outside the rig's range "
                                   "[-1.571, 1.571]; max |e| 2.46 rad on yaw before it; command peaked at 2.9e5 V")
    assert line.startswith(f"case3: {m['summary']}; status out_of_range; wrote {out}")
    from heli2dof.reports import plots

    r = heli2dof.simulate(heli2dof.load_scenario("case3"))
    fig = plots.plot_run(r)
    assert "max |e| 2.46 rad on yaw" in fig._suptitle.get_text().replace("\n", " ")  # the title wraps
    ax_u = fig.axes[4]
    assert ax_u.get_yscale() == "symlog"
    # symlog ticks: no two labels overlap
    fig.canvas.draw()
    boxes = [lab.get_window_extent() for lab in ax_u.get_yticklabels() if lab.get_text()]
    assert len(boxes) >= 3
    boxes.sort(key=lambda b: b.y0)
    assert all(b.y0 >= a.y1 for a, b in zip(boxes, boxes[1:]))
    plots._plt().close(fig)


def test_figure_of_a_15_ms_run_spans_15_ms_and_shows_saturation(tmp_path):
    from heli2dof.reports import plots

    r = heli2dof.simulate(heli2dof.load_scenario("case2"))
    assert r.status == "barrier_singular" and r.event_time < 0.02
    fig = plots.plot_run(r)
    for ax in fig.axes[:6]:
        assert ax.get_xlim()[1] < 0.02
    for ax in fig.axes[4:6]:  # the input panels draw u_min and u_max
        ys = {round(line.get_ydata()[0], 6) for line in ax.get_lines() if getattr(line, "_heli2dof_hline", False)}
        assert ys == {-24.0, 24.0}
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "u_min, u_max" in labels
    assert "stopped at t = 0.015 s of 50 s: yaw barrier singular" in fig._suptitle.get_text()
    plots._plt().close(fig)


def test_legends_list_only_what_is_visible():
    from heli2dof.reports import plots

    plt = plots._plt()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="seen")
    ax.plot([0, 1], [50, 60], label="off-scale")
    ax.set_ylim(-1, 2)
    plots.legend(ax)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["seen"]
    fig2, ax2 = plt.subplots()
    plots.legend(ax2)  # nothing labelled: no legend, no warning
    assert ax2.get_legend() is None
    plt.close(fig)
    plt.close(fig2)


class _Partial:
    """A result whose controller recorded fewer signals (no Dhat, xi, omega, margins)."""

    def __init__(self, r, drop):
        self._r, self._drop = r, set(drop)
        self.scenario, self.t, self.status = r.scenario, r.t, r.status
        self.event_time, self.event_axis, self.event_amount = r.event_time, r.event_axis, r.event_amount
        self.end_time, self.wall_time = r.end_time, r.wall_time
        self.columns = tuple(c for c in r.columns if c not in self._drop)

    def __getitem__(self, name):
        if name in self._drop:
            raise KeyError(name)
        return self._r[name]


def test_writers_and_figures_tolerate_absent_signals(tmp_path):
    from heli2dof.reports import plots
    from heli2dof.sim import results

    r = heli2dof.simulate(heli2dof.load_scenario("case1", ["duration=0.05", "controller.law=pid"]))
    p = _Partial(r, ["Dhat1", "Dhat2", "xi1", "xi2", "omega", "W_norm", "Qf1", "EF1"])
    results.write_trajectory(p, tmp_path / "t.csv")
    head = (tmp_path / "t.csv").read_text().splitlines()[0].split(",")
    assert "Dhat1" not in head and "omega" not in head and head[:3] == ["t", "theta", "psi"]
    plots._plt().close(plots.plot_run(p, title="partial"))


def test_compare_where_no_controller_can_start_draws_no_empty_plot(tmp_path, capsys, recwarn):
    out = tmp_path / "c"
    assert main(["compare", "case1", "--controllers", "atvblf", *SHORT, "--out", str(out)]) == 0
    assert not [w for w in recwarn.list if "matplotlib" in str(w.filename) or "legend" in str(w.message)]
    assert {"comparison.csv", "comparison.md", "tracking.png", "tracking.pdf"} <= _files(out)
    assert "infeasible_initial_condition" in (out / "comparison.csv").read_text()
    assert storage.MARKER_NAME not in _files(out)


# ---------------------------------------------------------------- show, --version
def test_show_prints_every_key_with_value_type_and_meaning(capsys, tmp_path):
    import tomllib

    from heli2dof import keydoc

    assert main(["show", "case1", "--set", "duration=7"]) == 0
    out = capsys.readouterr().out
    keys = [k for k, _ in keydoc.keys()]
    assert len(keys) > 70 and all(k in keydoc.MEANINGS for k in keys), set(keys) - set(keydoc.MEANINGS)
    body = [ln for ln in out.splitlines() if ln and not ln.startswith(("#", "["))]
    assert len(body) == len(keys)
    assert all(" = " in ln and "  # " in ln and ": " in ln.split("  # ", 1)[1] for ln in body)
    assert 'k1 = [15.0, 15.0]  # [pitch, yaw] (or one number for both): gain k1' in out
    p = tmp_path / "mine.toml"
    p.write_text(out)
    assert heli2dof.load_scenario(p) == heli2dof.load_scenario("case1", ["duration=7"])
    assert tomllib.loads(out)["duration"] == 7.0


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"heli2dof {heli2dof.__version__}"


def test_headline_wording_for_each_ending():
    from heli2dof.sim.results import _short

    assert (_short(4.1e7), _short(75.86), _short(0.00115), _short(1300.0)) == ("4.1e7", "75.9", "0.00115", "1.3e3")
    assert math.isfinite(float(_short(12345.0)))
