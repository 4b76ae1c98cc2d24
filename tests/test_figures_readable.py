"""The figures a new user reads: the run figure of every shipped scenario and the comparison figure
have ticks to read the input against, every label inside its panel and the figure, and a title that
names the run (controller, loop, sensor, actuator lag). Checked on the Agg renderer's extents."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import heli2dof  # noqa: E402
from heli2dof.scenario.files import shipped  # noqa: E402

#: Long enough for case 1 to stop (4.384 s) and for the windup of the fair variants' start.
SHORT = 5.0


def _plot_run(result):
    from heli2dof.sim import figures as plots

    fig = plots.plot_run(result)
    fig.canvas.draw()
    return fig, fig.canvas.get_renderer()


def _panel(fig, prefix: str):
    return next(ax for ax in fig.axes if ax.get_title().startswith(prefix))


def _labelled_ticks(ax) -> list[str]:
    lo, hi = sorted(ax.get_ylim())
    return [t.get_text() for t, v in zip(ax.get_yticklabels(), ax.get_yticks()) if t.get_text() and lo <= v <= hi]


def _inside(inner, outer, tol: float = 1.0) -> bool:
    return (inner.x0 >= outer.x0 - tol and inner.x1 <= outer.x1 + tol and inner.y0 >= outer.y0 - tol
            and inner.y1 <= outer.y1 + tol)


def _check_layout(fig, renderer):
    box = fig.bbox
    title = fig._suptitle
    assert title is not None and _inside(title.get_window_extent(renderer), box), "the title fits the figure"
    for ax in fig.axes:
        panel = ax.get_window_extent(renderer)
        for text in ax.texts:  # annotations (the event's label): inside their own panel
            if text.get_visible() and text.get_text():
                assert _inside(text.get_window_extent(renderer), panel), (ax.get_title(), text.get_text())
        head = ax.title.get_window_extent(renderer)
        assert _inside(head, box) and not head.overlaps(title.get_window_extent(renderer)), ax.get_title()
        leg = ax.get_legend()
        if leg is not None:
            assert _inside(leg.get_window_extent(renderer), panel), ("legend", ax.get_title())
            for text in ax.texts:
                if text.get_text():
                    assert not leg.get_window_extent(renderer).overlaps(text.get_window_extent(renderer)), \
                        ("the event label runs over the legend", ax.get_title())
        lo, hi = sorted(ax.get_ylim())
        ticks = sorted((lab.get_window_extent(renderer) for lab, v in zip(ax.get_yticklabels(), ax.get_yticks())
                        if lab.get_text() and lo <= v <= hi), key=lambda b: b.y0)
        assert all(b.y0 >= a.y1 - 0.5 for a, b in zip(ticks, ticks[1:])), ("tick labels overlap", ax.get_title())
        for label in (ax.xaxis.label, ax.yaxis.label, *ax.get_yticklabels()):
            if label.get_text():
                assert _inside(label.get_window_extent(renderer), box), (ax.get_title(), label.get_text())


@pytest.mark.parametrize("name", sorted(shipped()))
def test_run_figure_of_every_shipped_scenario_is_readable(name):
    sc = heli2dof.load_scenario(name, [f"duration={SHORT}"])
    result = heli2dof.simulate(sc)
    fig, renderer = _plot_run(result)
    try:
        assert len(_labelled_ticks(_panel(fig, "(e)"))) > 1, "the input panel can be read"
        _check_layout(fig, renderer)
        title = fig._suptitle.get_text()
        assert title.startswith(f"{name}: ")
        law = {"backstepping": "backstepping (45)", "pid": "PID", "lqr": "LQR", "smc": "sliding mode",
               "mpc": "MPC"}[sc.controller.law]
        assert law in title and ("sensor" in title) and ("lag" in title)
        assert ("continuous" in title) == (sc.loop.mode == "continuous")
    finally:
        matplotlib.pyplot.close(fig)


def test_windup_panel_has_the_bound_and_the_peak():
    """case1_fair's command peaks at 401 V against +-24 V: the symlog panel labels 0, +-24, 100 and the peak."""
    result = heli2dof.simulate(heli2dof.load_scenario("case1_fair", [f"duration={SHORT}"]))
    fig, _ = _plot_run(result)
    try:
        ax = _panel(fig, "(e)")
        assert ax.get_yscale() == "symlog"
        labels = _labelled_ticks(ax)
        peak = float(np.max(np.abs(result["u2"])))
        assert {"0", "24", "-24", "100"} <= set(labels), labels
        assert f"{peak:.3g}" in labels or f"-{peak:.3g}" in labels, (peak, labels)
    finally:
        matplotlib.pyplot.close(fig)


def test_stopped_run_labels_its_event_inside_the_panel():
    result = heli2dof.simulate(heli2dof.load_scenario("case1", [f"duration={SHORT}"]))
    assert result.status == "out_of_range"
    fig, renderer = _plot_run(result)
    try:
        labelled = [ax for ax in fig.axes if any("out of range" in t.get_text() for t in ax.texts)]
        assert len(labelled) == 6
        _check_layout(fig, renderer)
    finally:
        matplotlib.pyplot.close(fig)


def test_lagged_run_names_its_sensor_and_lag_and_shows_the_rotor_voltage():
    sc = heli2dof.load_scenario("case1_fair", ["duration=2", 'loop.mode="sampled"', "sensor.counts_per_rev=[2048, 4096]",
                                               'sensor.velocity="filter"', "actuator.time_constant=0.05"])
    fig, renderer = _plot_run(heli2dof.simulate(sc))
    try:
        title = fig._suptitle.get_text().replace("\n", " ")
        assert "sampled at 1000 Hz" in title and "encoders 2048 / 4096" in title
        assert "filtered velocity" in title and "actuator lag 0.05 s" in title
        labels = [line.get_label() for line in _panel(fig, "(f)").get_lines()]
        assert "v1 at the rotor" in labels and "v2 at the rotor" in labels
        _check_layout(fig, renderer)
    finally:
        matplotlib.pyplot.close(fig)


def test_python_controller_is_named_in_the_title():
    class Zero:
        def __init__(self, scenario):
            pass

        def step(self, obs):
            return 0.0, 0.0

    result = heli2dof.simulate(heli2dof.load_scenario("case1_fair", ["duration=0.5"]), controller=Zero)
    fig, _ = _plot_run(result)
    try:
        assert "Python controller" in fig._suptitle.get_text()
    finally:
        matplotlib.pyplot.close(fig)


def test_comparison_figure_draws_the_tube_limits_and_names_the_loops():
    from heli2dof.analysis.compare import plot_overlay, run_all

    sc = heli2dof.load_scenario("case1", ["duration=12"])
    rows = run_all(sc, ["proposed", "pid", "examples/pd_controller.py:PDController"], log=lambda *_: None)
    fig = plot_overlay(rows, title="case1: proposed, pid, pd")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    try:
        for prefix in ("(c)", "(d)"):
            labels = [line.get_label() for line in _panel(fig, prefix).get_lines()]
            assert "Q_f/omega, -Q_g/omega" in labels and "Q_f, -Q_g" in labels, labels
        legend = [t.get_text() for t in _panel(fig, "(c)").get_legend().get_texts()]
        assert "proposed (continuous)" in legend and "examples/pd_controller.py:PDController (sampled at 1000 Hz)" in legend
        title = fig._suptitle.get_text()
        assert "sensor: ideal" in title and "no actuator lag" in title
        _check_layout(fig, renderer)
    finally:
        matplotlib.pyplot.close(fig)
