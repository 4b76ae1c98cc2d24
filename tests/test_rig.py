"""The real-time runner, its supervisor, the twin process and its protocol, the Quanser adapter."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import heli2dof
from heli2dof.analysis.metrics import compute
from heli2dof.cli import main
from heli2dof.rig import protocol as P
from heli2dof.rig import runtime
from heli2dof.rig.io import QuanserIO, RigError, TwinIO
from heli2dof.rig.twin import Twin

STANDINS = str(Path(__file__).parent / "standins")
FAST = ["duration=0.2", "loop.mode=\"sampled\"", "loop.rate=500", "rig.voltage_limit=24"]


class FakeClock:
    """A clock that moves only when slept on (and by 0.1 us a reading, so a spin ends)."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        self.t += 1e-7
        return self.t

    def sleep(self, d):
        self.t += d


class LocalIO:
    """The twin in this process, on a given clock; records what reached the 'motors'."""

    paced = False
    name = "local"

    def __init__(self, sc, clock, fail=None):
        self.tw, self.clock, self.fail = Twin(sc), clock, fail or {}
        self.calls = []
        self.volts = None
        self.enabled = False

    def _maybe_fail(self, what, k):
        f = self.fail.get(what)
        if f is not None and f[0] == k:
            raise f[1]

    def open(self):
        self.calls.append("open")

    def start(self, rate):
        self.calls.append("start")
        self.tw.reset()
        self.t0 = self.clock()

    def read(self, k, t):
        self._maybe_fail("read", k)
        self.tw.advance_to(self.clock() - self.t0)
        c, r = self.tw.measure()
        return self.tw.x10 + np.array(c[2:4]) * self.tw.rpc, np.array(r) * self.tw.rpc

    def write(self, k, t, v1, v2):
        self._maybe_fail("write", k)
        self.tw.advance_to(self.clock() - self.t0)
        self.tw.write(v1, v2, True)
        self.volts, self.enabled = (v1, v2), True

    def safe_stop(self):
        self.calls.append("safe_stop")
        self.volts, self.enabled = (0.0, 0.0), False
        return []

    def close(self):
        self.calls.append("close")


def _run(overrides, fail=None, controller=None):
    sc = heli2dof.load_scenario("case1_fair", FAST + overrides)
    clk = FakeClock()
    io = LocalIO(sc, clk, fail)
    return runtime.run(sc, io, controller=controller, clock=clk, sleep=clk.sleep), io, sc


def _safe(io):
    assert io.calls[-2:] == ["safe_stop", "close"] and io.volts == (0.0, 0.0) and not io.enabled


# -- the runner against an in-process twin on a simulated clock: the loop's logic, deterministically


def test_runner_on_a_simulated_clock_reproduces_the_sampled_simulation():
    rr, io, sc = _run([])
    s = heli2dof.simulate(heli2dof.override(rr.result.scenario, {"record_every": 1}))
    idx = np.searchsorted(s.t, rr.result.t - 1e-12)
    for name in ("theta", "psi", "e11", "e12"):
        assert np.abs(s[name][idx] - rr.result[name]).max() < 1e-5, name
    assert rr.result.status == runtime.COMPLETED and rr.timing["deadline_misses"] == 0
    _safe(io)


def test_runner_with_the_realistic_sensor_and_thrust_tracks_the_simulation():
    extra = ["sensor.counts_per_rev=[2880, 4096]", "sensor.noise_std=0.001", "sensor.velocity=\"filter\"",
             "actuator.time_constant=0.05", "plant.thrust=\"quadratic\"", "plant.dead_zone=1", "duration=2"]
    rr, io, sc = _run(extra)
    s = heli2dof.simulate(rr.result.scenario)
    a, b = compute(rr.result)["iae"], compute(s)["iae"]
    assert np.allclose(a, b, rtol=0.05), (a, b)


def test_timing_columns_and_metrics_are_recorded(tmp_path):
    rr, io, sc = _run([])
    for c in runtime.TIMING_COLUMNS:
        assert c in rr.result.columns
    m = heli2dof.write_run(rr.result, tmp_path / "r", figure=False) if False else None
    from heli2dof.sim.results import write_run

    m = write_run(rr.result, tmp_path / "r", figure=False, extra=rr.timing)
    saved = json.loads((tmp_path / "r" / "metrics.json").read_text())
    for key in ("deadline_miss_fraction", "jitter_p50_s", "jitter_p99_s", "jitter_max_s", "compute_p99_s", "compute_max_s"):
        assert key in saved and saved[key] is not None
    header = (tmp_path / "r" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"rt_late", "rt_compute", "rt_miss"} <= set(header)
    assert m["periods"] == 100


def test_overrun_skips_periods_holds_the_command_and_counts_them():
    sc = heli2dof.load_scenario("case1_fair", FAST + ["rig.watchdog=1000"])
    clk = FakeClock()

    class Slow(LocalIO):
        def write(self, k, t, v1, v2):
            if k == 10:
                clk.t += 0.0061  # period 10 ends at 26.1 ms: the deadlines of 11 (22 ms) and 12 (24 ms) are a period past
            super().write(k, t, v1, v2)

    io = Slow(sc, clk)
    rr = runtime.run(sc, io, clock=clk, sleep=clk.sleep)
    t = rr.timing
    assert t["skipped_periods"] == 2 and t["deadline_misses"] == 3 and t["periods"] == 100
    assert rr.result.t.size == 98  # the skipped periods have no row; the grid is kept (no drift)
    assert rr.result["rt_miss"][10] == 1.0
    # the law's state was carried over the skipped 4 ms: at period 13 its network weights are within
    # 0.01 of a run without the overrun (0.0044 here; without the carry-over they lag by 0.039)
    ok, _, _ = _run(["rig.watchdog=1000"])
    i, j = (int(np.searchsorted(r.result.t, 13 * 0.002 - 1e-9)) for r in (rr, ok))
    assert abs(rr.result["W_norm"][i] - ok.result["W_norm"][j]) < 0.01


# -- the supervisor: every trip ends in zero volts and disabled motors, status safety_stop, rows kept


@pytest.mark.parametrize("overrides,fail,reason", [
    (["rig.angle_limit=[0.2, 6.3]"], None, "pitch angle"),
    (["rig.rate_limit=[20, 0.05]"], None, "yaw rate"),
])
def test_measurement_limits_trip(overrides, fail, reason):
    rr, io, sc = _run(overrides, fail)
    assert rr.result.status == "safety_stop" and reason in rr.reason
    _safe(io)


def test_non_finite_command_trips_before_anything_is_written():
    class NaNAt5:
        def __init__(self, sc):
            self.k = 0

        def step(self, obs):
            self.k += 1
            return (float("nan"), 0.0) if self.k == 5 else (1.0, 1.0)

    rr, io, sc = _run([], controller=NaNAt5)
    assert rr.result.status == "safety_stop" and "non-finite command" in rr.reason
    assert rr.result.t.size == 4
    _safe(io)


def test_controller_exception_trips():
    class Raises:
        def __init__(self, sc):
            pass

        def step(self, obs):
            if obs.t > 0.05:
                raise ZeroDivisionError("boom")
            return 0.0, 0.0

    rr, io, sc = _run([], controller=Raises)
    assert rr.result.status == "safety_stop" and "ZeroDivisionError" in rr.reason and "boom" in rr.reason
    _safe(io)


def test_watchdog_trips_after_so_many_misses_in_a_row():
    sc = heli2dof.load_scenario("case1_fair", FAST + ["rig.watchdog=3"])
    clk = FakeClock()

    class Late(LocalIO):
        def write(self, k, t, v1, v2):
            if k >= 20:
                clk.t += 0.0021  # every period from 20 on ends past the next deadline
            super().write(k, t, v1, v2)

    io = Late(sc, clk)
    rr = runtime.run(sc, io, clock=clk, sleep=clk.sleep)
    assert rr.result.status == "safety_stop" and "watchdog: 3 deadlines missed in a row" in rr.reason
    _safe(io)


@pytest.mark.parametrize("exc,status", [(KeyboardInterrupt(), "interrupted (Ctrl-C)"), (RigError("twin: gone"), "twin: gone")])
def test_interrupt_and_rig_errors_stop_safely(exc, status):
    rr, io, sc = _run([], fail={"read": (7, exc)})
    assert rr.result.status == "safety_stop" and rr.reason == status and rr.result.t.size == 7
    assert (rr.interrupt is exc) == isinstance(exc, KeyboardInterrupt)
    _safe(io)


def test_any_other_exception_still_leaves_the_motors_safe():
    sc = heli2dof.load_scenario("case1_fair", FAST)
    clk = FakeClock()
    io = LocalIO(sc, clk, {"write": (3, MemoryError())})
    with pytest.raises(MemoryError):
        runtime.run(sc, io, clock=clk, sleep=clk.sleep)
    _safe(io)


class _BrokenSocket:
    """A socket whose every send raises ``exc``."""

    def __init__(self, exc):
        self.exc = exc

    def sendto(self, data, addr):
        raise self.exc


@pytest.mark.parametrize("call", ["start", "read", "write"])
def test_twin_socket_errors_in_the_loop_are_rig_errors(call):
    io = TwinIO(heli2dof.load_scenario("case1_fair", FAST))
    io.sock, io.addr = _BrokenSocket(OSError(101, "Network is unreachable")), ("127.0.0.1", 9)
    args = {"start": (500.0,), "read": (4, 0.008), "write": (4, 0.008, 1.0, 1.0)}[call]
    with pytest.raises(RigError, match=r"twin: .*OSError: \[Errno 101\] Network is unreachable"):
        getattr(io, call)(*args)


@pytest.mark.parametrize("exc", [OSError("no route"), ValueError("closed socket")])
def test_twin_safe_stop_returns_any_failure_instead_of_raising(exc):
    io = TwinIO(heli2dof.load_scenario("case1_fair", FAST))
    io.sock, io.addr = _BrokenSocket(exc), ("127.0.0.1", 9)
    assert io.safe_stop() == [f"twin: zero volts not sent: {type(exc).__name__}: {exc}"]


# -- the protocol and the twin process


def test_protocol_round_trips_and_refuses_foreign_packets():
    assert P.unpack(P.pack_time(P.READ, 7, 1.5)) == (P.READ, 7, 1.5)
    kind, seq, t, counts, rates = P.unpack(P.pack_state(3, 0.25, (0, 0, 10.0, -4.0), (1.0, 2.0)))
    assert (kind, seq, t, counts, rates) == (P.STATE, 3, 0.25, (0, 0, 10.0, -4.0), (1.0, 2.0))
    assert P.unpack(P.pack_write(9, 0.5, 1.25, -2.5, True)) == (P.WRITE, 9, 0.5, 1.25, -2.5, True)
    assert len(P.pack_state(0, 0, (0,) * 4, (0, 0))) == 64 and len(P.pack_write(0, 0, 0, 0, 1)) == 36
    for bad in (b"", b"XX" + bytes(14), P.pack_time(P.READ, 1, 0)[:-1], P.pack_time(P.READ, 1, 0) + b"\0",
                bytes([72, 50, 2, 1]) + bytes(12), bytes([72, 50, 1, 9]) + bytes(12)):
        with pytest.raises(P.ProtocolError):
            P.unpack(bad)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(Path(heli2dof.__file__).parents[1]), env.get("PYTHONPATH")) if p)
    return env


def test_standalone_twin_answers_the_protocol_and_stops_by_itself():
    proc = subprocess.Popen([sys.executable, "-m", "heli2dof", "twin", "case1_fair", "--set", "rig.twin_timeout=1",
                             "--wait", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    try:
        line = proc.stdout.readline().decode()
        assert line.startswith("heli2dof twin: listening on 127.0.0.1:")
        port = int(line.rsplit(":", 1)[1])
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(5)
        s.sendto(b"garbage", ("127.0.0.1", port))  # refused, not fatal
        s.sendto(P.pack_time(P.HELLO, 0, 0.0), ("127.0.0.1", port))
        kind, seq, t, counts, rates = P.unpack(s.recv(100))
        assert (kind, seq, t, counts[2:]) == (P.STATE, 0, 0.0, (0.0, 0.0))  # zeroed at the initial angles
        s.sendto(P.pack_write(1, 0.0, 24.0, 0.0, True), ("127.0.0.1", port))
        time.sleep(0.2)
        s.sendto(P.pack_time(P.READ, 2, 0.2), ("127.0.0.1", port))
        kind, seq, t, counts, rates = P.unpack(s.recv(100))
        assert kind == P.STATE and seq == 2 and t >= 0.2 and rates[0] != 0.0  # 24 V moved the pitch
        # no STOP: the twin must stop by itself after rig.twin_timeout without a packet
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0 and "no packet for 1 s" in err.decode() and "1 refused" in err.decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_twin_in_two_processes_at_500_hz_keeps_time_and_tracks_the_simulation(tmp_path):
    """CI: a few seconds on the twin process. Tolerances hold on a loaded 2-core machine: timing is
    checked loosely (every period accounted for, misses under 75 %: with ten runnable processes on two
    cores a third of the periods were missed here), the trajectory strictly enough to catch a wrong loop
    (IAE within 25 % of the sampled simulation with a one-sample delay; wrong time stamps or a wrong
    sensor give 30 % and more), unless more than 20 % of the periods were missed: then the commands
    arrived periods late and the test says so (skip) instead of comparing."""
    out = tmp_path / "rig"
    sets = ["duration=3", "loop.mode=sampled", "loop.rate=500", "rig.voltage_limit=24", "rig.watchdog=100000"]
    args = ["rig", "case1_fair", "--io", "twin", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == runtime.COMPLETED and m["io"] == "twin" and m["periods"] == 1500
    assert m["deadline_miss_fraction"] <= 0.75 and 0 <= m["jitter_p50_s"] <= m["jitter_p99_s"] <= m["jitter_max_s"]
    assert 0 < m["compute_p99_s"] <= m["compute_max_s"]
    sc = heli2dof.load_scenario("case1_fair", sets + ["sensor.delay=1"])
    ref = compute(heli2dof.simulate(sc))["iae"]
    if m["deadline_miss_fraction"] > 0.2:  # said, not hidden: the timing and protocol checks above did run
        pytest.skip(f"machine too loaded for the trajectory check: {100 * m['deadline_miss_fraction']:.0f} % of "
                    "the periods missed (the commands arrived periods late)")
    assert np.allclose(m["iae"], ref, rtol=0.25), (m["iae"], ref)


def test_sigterm_stops_the_rig_with_zero_volts_files_kept_and_exit_143(tmp_path):
    out = tmp_path / "rig"
    # the rig writes the twin's scenario file (heli2dof-twin-*.toml) into its own temporary folder:
    # its appearance says this test's twin is starting, not another test's (pytest-xdist runs two at a
    # time) nor a file an earlier run left in /tmp
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**_env(), "TMPDIR": str(tmp)}
    proc = subprocess.Popen([sys.executable, "-m", "heli2dof", "rig", "case1_fair", "--io", "twin", "--out", str(out),
                             "--set", "duration=60", "--set", "loop.mode=sampled", "--set", "rig.watchdog=100000",
                             # the 15 V default clip makes case1_fair trip the angle limit at about 1.6 s
                             "--set", "rig.voltage_limit=24"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end and not any(p.name.startswith("heli2dof-twin-") for p in tmp.iterdir()):
            time.sleep(0.05)
        time.sleep(3)  # the twin process has started and the loop runs
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err.decode()
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "safety_stop" and m["safety_reason"] == "terminated (SIGTERM)"
    assert "kept the complete results" in err.decode()


# -- the Quanser adapter against the stand-in of quanser.hardware


@pytest.fixture
def hw(monkeypatch):
    monkeypatch.syspath_prepend(STANDINS)
    import quanser.hardware as hardware

    hardware.reset()
    yield hardware
    hardware.reset()
    for name in [n for n in sys.modules if n == "quanser" or n.startswith("quanser.")]:
        del sys.modules[name]  # the stand-in must not be found by a later test


START = ["open", "set_encoder_counts", "write_analog", "write_digital", "task_create_reader",
         "task_set_buffer_overflow_mode", "task_start"]
EXIT = ["write_analog", "write_digital", "task_stop", "task_delete", "close"]


def _quanser(hw, overrides=(), controller=None):
    sc = heli2dof.load_scenario("case1_fair", FAST + ["duration=0.02", *overrides])
    return runtime.run(sc, QuanserIO(sc, "0", sdk=hw), controller=controller), sc


def _names(hw):
    return [c[0] for c in hw.CALLS]


def test_quanser_start_zeroes_encoders_before_enabling_then_reads_and_writes_every_period(hw):
    rr, sc = _quanser(hw)
    names = _names(hw)
    assert names[:7] == START and names[-5:] == EXIT
    calls = dict((n, a) for n, a in hw.CALLS[:7])
    assert calls["open"] == ("quanser_aero2_usb", "0")
    assert calls["set_encoder_counts"] == ([0, 1, 2, 3], 4, [0, 0, 0, 0])
    assert hw.CALLS[2] == ("write_analog", ([0, 1], 2, [0.0, 0.0]))  # 0 V before the enable
    assert hw.CALLS[3] == ("write_digital", ([0, 1], 2, [1, 1]))
    assert calls["task_create_reader"] == (500, [0, 1], 2, [0, 1, 2, 3], 4, None, 0, [14002, 14003], 2)
    assert calls["task_set_buffer_overflow_mode"] == (hw.BufferOverflowMode.OVERWRITE_ON_OVERFLOW,)
    assert calls["task_start"] == (hw.Clock.HARDWARE_CLOCK_0, 500.0, hw.HIL.INFINITE)
    assert names[7:-5] == ["task_read", "write_analog"] * 10  # 0.02 s at 500 Hz
    assert all(abs(v) <= 24 for n, a in hw.CALLS[7:-5] if n == "write_analog" for v in a[2])
    assert hw.CALLS[-5] == ("write_analog", ([0, 1], 2, [0.0, 0.0])) and hw.CALLS[-4] == ("write_digital", ([0, 1], 2, [0, 0]))
    assert rr.result.status == runtime.COMPLETED


def test_quanser_clips_the_written_voltage_to_the_rig_limit(hw):
    _quanser(hw, ["rig.voltage_limit=5"])
    written = [v for n, a in hw.CALLS[7:-5] if n == "write_analog" for v in a[2]]
    assert max(abs(v) for v in written) == 5.0


def test_quanser_encoder_counts_become_angles_from_the_initial_position(hw):
    hw.SCRIPT["encoders"] = lambda k: np.array([0, 0, 720, -1024], dtype=np.int32)  # a quarter turn each
    rr, sc = _quanser(hw, ["rig.angle_limit=[10, 10]"])
    assert rr.result["theta"][0] == pytest.approx(sc.initial.x1[0] + np.pi / 2)
    assert rr.result["psi"][0] == pytest.approx(sc.initial.x1[1] - np.pi / 2)


@pytest.mark.parametrize("fail,reason", [
    ({"task_read": (4, KeyboardInterrupt())}, "interrupted (Ctrl-C)"),
    ("hilerror", "quanser: task_read: stand-in HIL error"),
    ("trip", "pitch angle"),
])
def test_quanser_every_exit_writes_zero_volts_disables_stops_and_closes(hw, fail, reason):
    if fail == "hilerror":
        fail = {"task_read": (3, hw.HILError())}
    if fail == "trip":
        hw.SCRIPT["encoders"] = lambda k: np.array([0, 0, 2880 if k >= 2 else 0, 0], dtype=np.int32)
        fail = {}
    hw.SCRIPT["fail"] = fail
    rr, sc = _quanser(hw)
    assert rr.result.status == "safety_stop" and reason in rr.reason
    assert _names(hw)[:7] == START and _names(hw)[-5:] == EXIT
    assert hw.CALLS[-5][1][2] == [0.0, 0.0] and hw.CALLS[-4][1][2] == [0, 0]


def test_quanser_an_sdk_exception_that_is_not_a_hilerror_is_a_safety_stop_with_zero_volts(hw):
    # a driver that raises something else (a RuntimeError here) must not skip the exit or end the tool
    hw.SCRIPT["fail"] = {"task_read": (3, RuntimeError("usb gone"))}
    rr, sc = _quanser(hw)
    assert rr.result.status == "safety_stop" and "quanser: task_read: RuntimeError: usb gone" in rr.reason
    assert _names(hw)[-5:] == EXIT
    assert hw.CALLS[-5][1][2] == [0.0, 0.0] and hw.CALLS[-4][1][2] == [0, 0]
    assert rr.result.signals.shape[0] == 3  # the periods before it are kept


@pytest.mark.parametrize("exc", ["hil", RuntimeError("analog out dead")])
def test_quanser_safe_stop_still_disables_the_motors_when_the_zero_volt_write_fails(hw, exc):
    # write_analog works for the start's 0 V and two periods, then fails for good: the loop's
    # write stops the run, safe_stop's 0 V write fails too, and the disable must still go out
    exc = hw.HILError(message="analog out dead") if exc == "hil" else exc
    hw.SCRIPT["fail"] = {"write_analog": (3, exc)}
    rr, sc = _quanser(hw)
    assert _names(hw)[-6:] == ["write_analog", "write_analog", "write_digital", "task_stop", "task_delete", "close"]
    assert hw.CALLS[-4] == ("write_digital", ([0, 1], 2, [0, 0]))
    assert rr.result.status == "safety_stop"
    assert "quanser: write_analog 0 V:" in rr.reason and "analog out dead" in rr.reason
    assert rr.io_errors == [e for e in rr.io_errors if e.startswith("quanser: ")] and len(rr.io_errors) == 1


def test_quanser_close_attempts_every_step_whatever_the_others_raise(hw):
    # a message-less exception is named by its type alone, not "TimeoutError: "
    hw.SCRIPT["fail"] = {"task_stop": (None, RuntimeError("stuck")), "task_delete": (None, hw.HILError(message="gone")),
                         "close": (None, TimeoutError())}
    rr, sc = _quanser(hw)
    assert _names(hw)[-3:] == ["task_stop", "task_delete", "close"]
    assert rr.io_errors == ["quanser: task_stop: RuntimeError: stuck", "quanser: task_delete: gone",
                            "quanser: close: TimeoutError"]


def test_quanser_hilerror_on_open_is_reported_and_nothing_is_enabled(hw):
    hw.SCRIPT["fail"] = {"open": (None, hw.HILError(message="no board"))}
    rr, sc = _quanser(hw)
    assert rr.result.status == "safety_stop" and rr.reason.startswith("quanser: open('quanser_aero2_usb', '0'): no board")
    # never enabled; the exit still writes 0 V and the disable, then closes
    assert hw.CALLS == [("open", ("quanser_aero2_usb", "0")), ("write_analog", ([0, 1], 2, [0.0, 0.0])),
                        ("write_digital", ([0, 1], 2, [0, 0])), ("close", ())]


def test_io_quanser_without_the_sdk_is_bad_input(capsys):
    assert "quanser" not in sys.modules
    rc = main(["rig", "case1", "--io", "quanser", "--out", "/nonexistent/never"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "quanser.hardware" in err[0] and "Quanser's installers" in err[0]


def test_io_virtual_uses_the_interactive_labs_board(hw, tmp_path, monkeypatch):
    from heli2dof.rig import io as rig_io

    monkeypatch.setattr(rig_io, "load_sdk", lambda module=rig_io.SDK_MODULE: hw)
    rc = main(["rig", "case1_fair", "--io", "virtual", "--out", str(tmp_path / "v")] + sum((["--set", s] for s in FAST + ["duration=0.02"]), []))
    assert rc == 0 and hw.CALLS[0] == ("open", ("quanser_aero2_usb", "0@tcpip://localhost:18950"))
    assert ("task_set_buffer_overflow_mode", (hw.BufferOverflowMode.WAIT_ON_OVERFLOW,)) in hw.CALLS


def test_rig_report_runs_a_short_configuration_and_writes_its_sections(tmp_path):
    from heli2dof.reports.rig import write_rig

    res = write_rig(tmp_path / "docs", tmp_path / "out", log=lambda s: None, duration=0.5, controllers=("pid",),
                    rates=(500.0,))
    text = (tmp_path / "docs" / "RIG.md").read_text()
    for heading in ("## Deadlines, jitter and compute time", "## The twin against the sampled simulation",
                    "## The safety supervisor", "bare sleep-then-spin UDP round trip (anchor)", "| pid | 500 Hz | 250 |"):
        assert heading in text, heading
    assert "not been run on hardware" in text and "load average" in text
    assert "pitch angle" in res["trip"]  # the live trip: the angle limit below what case 1 reaches
    assert (tmp_path / "docs" / "figures" / "rig_twin_vs_sim.png").stat().st_size > 1000
    assert json.loads((tmp_path / "out" / "pid_500hz" / "metrics.json").read_text())["periods"] == 250
