"""Rig interfaces of the real-time runner: the digital twin (UDP) and Quanser's AERO 2 (HIL API).

Every interface has the same five calls, in this order::

    open()               connect; the motors stay disabled
    start(rate)          zero the encoders, then enable the motors (and start a hardware-clocked reader)
    read(k, t)           the measurement of period k: angles [pitch, yaw] (rad), rates (rad/s)
    write(k, t, v1, v2)  the voltages (already checked and clipped by the supervisor)
    safe_stop()          zero volts, motors disabled; never raises, may be called again
    close()              release everything; never raises

Angles are counted from the scenario's initial angles: the encoders are zeroed at the start with
the rig resting there (``initial.x1``). ``paced`` says whether ``read`` itself waits for the
period's sample (Quanser's task-based reader, clocked by the board): the runner then does not
sleep, it only times.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import os
import select
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..errors import InputError, RigError, exception_text  # noqa: F401 - RigError re-exported
from ..scenario.config import Scenario
from . import protocol as P


class TwinIO:
    """The digital twin in its own process (:mod:`heli2dof.rig.twin`), over UDP on 127.0.0.1.

    Parameters
    ----------
    scenario : Scenario
        Written to a temporary TOML file that the twin process loads (so both see the same plant).
    reply_timeout : float
        Seconds to wait for a STATE before the run is stopped (RigError).
    start_timeout : float
        Seconds to wait for the process to say it listens (its numba kernels load first).
    """

    paced = False
    name = "twin"

    def __init__(self, scenario: Scenario, reply_timeout: float = 0.5, start_timeout: float = 120.0):
        self.scenario = scenario
        self.reply_timeout = reply_timeout
        self.start_timeout = start_timeout
        self.proc = None
        self.sock = None
        self.addr = None
        self._file = None
        self.rpc = np.array([P.radians_per_count(c) for c in scenario.sensor.counts_per_rev])
        self.x10 = np.array(scenario.initial.x1, dtype=float)
        self.twin_log = ""

    def open(self) -> None:
        """Write the scenario to a temporary TOML file, start ``python -m heli2dof twin`` on it (any free
        port), wait up to ``start_timeout`` for its "listening on" line and open a UDP socket to that
        port (replies awaited ``reply_timeout``). RigError if the process does not start. No WRITE yet:
        the motors stay disabled."""
        from ..scenario.files import save

        fd, path = tempfile.mkstemp(prefix="heli2dof-twin-", suffix=".toml")
        os.close(fd)
        self._file = path
        save(self.scenario, path)
        self.proc = subprocess.Popen([sys.executable, "-m", "heli2dof", "twin", path, "--port", "0",
                                      "--wait", str(self.start_timeout)],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
        line = self._ready_line()
        port = int(line.rsplit(":", 1)[1])
        self.addr = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(self.reply_timeout)

    def _ready_line(self) -> str:
        end = time.monotonic() + self.start_timeout
        buf = b""
        fd = self.proc.stdout.fileno()
        while b"\n" not in buf:
            left = end - time.monotonic()
            if left <= 0 or self.proc.poll() is not None:
                err = self.proc.stderr.read().decode(errors="replace").strip().splitlines() if self.proc.poll() is not None else []
                raise RigError("twin: the twin process did not start" + (f": {err[-1]}" if err else
                               f" within {self.start_timeout:g} s"))
            r, _, _ = select.select([fd], [], [], min(left, 0.5))
            if r:
                chunk = os.read(fd, 4096)
                if not chunk:
                    continue
                buf += chunk
        line = buf.split(b"\n", 1)[0].decode()
        if "listening on" not in line:
            raise RigError(f"twin: unexpected first line from the twin process: {line!r}")
        return line

    def _state(self, seq: int):
        """The STATE answering ``seq`` (stale replies of earlier requests are dropped)."""
        end = time.perf_counter() + self.reply_timeout
        while True:
            try:
                data = self.sock.recv(P.MAX_PACKET + 1)
            except socket.timeout:
                raise RigError(f"twin: no reply to request {seq} within {self.reply_timeout:g} s") from None
            except OSError as exc:
                raise RigError(f"twin: reply to request {seq}: {exception_text(exc)}") from None
            msg = P.unpack(data)
            if msg[0] == P.STATE and msg[1] == (seq & 0xFFFFFFFF):
                return msg
            if time.perf_counter() > end:
                raise RigError(f"twin: no reply to request {seq} within {self.reply_timeout:g} s")

    def _send(self, what: str, packet: bytes) -> None:
        """``sendto`` the twin; an OSError (the socket or the network failed) is a RigError, so that
        the runner stops safely and keeps the periods before it."""
        try:
            self.sock.sendto(packet, self.addr)
        except OSError as exc:
            raise RigError(f"twin: {what}: {exception_text(exc)}") from None

    def start(self, rate: float) -> None:
        """Send HELLO and wait for its STATE: the twin's clock starts and its encoders are zeroed
        (``rate`` is not used: the runner paces the twin)."""
        # The twin's clock starts and its encoders are zeroed; the motors are enabled by the first
        # WRITE (every WRITE of a run carries enable = 1), so the actuator lag starts at the first
        # command, as in the simulator.
        self._send("HELLO", P.pack_time(P.HELLO, 0, 0.0))
        self._state(0)

    def read(self, k: int, t: float):
        """Send READ ``k`` and wait for its STATE (RigError after ``reply_timeout``); returns ``(y, y_dot)``:
        the initial angles plus the pitch and yaw counts (channels 2, 3) in rad, and the rates in rad/s.
        The twin's plant time is kept in ``twin_time``."""
        self._send(f"READ {k}", P.pack_time(P.READ, k, t))
        _, _, self.twin_time, counts, rates = self._state(k)
        y = self.x10 + np.array(counts[2:4]) * self.rpc
        return y, np.array(rates) * self.rpc

    def write(self, k: int, t: float, v1: float, v2: float) -> None:
        """Send WRITE ``k`` with the voltages ``v1``, ``v2`` (V, as given: the supervisor clipped them)
        and enable = 1; no reply is awaited."""
        self._send(f"WRITE {k}", P.pack_write(k, t, v1, v2, True))

    def safe_stop(self) -> list[str]:
        """Send a WRITE of 0 V with enable = 0 (motors disabled); returns the problems instead of
        raising (a message if it could not be sent; none before :meth:`open`)."""
        if self.sock is None or self.addr is None:
            return []
        try:
            self.sock.sendto(P.pack_write(0, 0.0, 0.0, 0.0, False), self.addr)
            return []
        except Exception as exc:  # any exception: safe_stop never raises
            return [f"twin: zero volts not sent: {exception_text(exc)}"]

    def close(self) -> None:
        """Send STOP, wait up to 5 s for the twin process to exit (its stderr kept in ``twin_log``;
        killed if it does not), close the socket and remove the temporary scenario file; a STOP that
        cannot be sent is ignored."""
        with contextlib.suppress(OSError):
            if self.sock is not None and self.addr is not None:
                self.sock.sendto(P.pack_time(P.STOP, 0, 0.0), self.addr)
        if self.proc is not None:
            try:
                _, err = self.proc.communicate(timeout=5.0)
                self.twin_log = err.decode(errors="replace").strip()
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.communicate()
        if self.sock is not None:
            self.sock.close()
        if self._file:
            with contextlib.suppress(OSError):
                os.unlink(self._file)
        self.sock = self.proc = self._file = None


#: Quanser AERO 2 channels (NOTES 6; as Quanser's own wrapper pal/products/aero2.py uses them).
AERO2_CARD = "quanser_aero2_usb"
AERO2_ANALOG_OUT = (0, 1)          # motor voltages
AERO2_DIGITAL_ENABLE = (0, 1)      # motor enables
AERO2_ANALOG_IN = (0, 1)           # motor currents
AERO2_ENCODERS = (0, 1, 2, 3)      # motor 0, motor 1, pitch, yaw
AERO2_RATES = (14002, 14003)       # pitch and yaw rates, counts/s
AERO2_COUNTS = (2880, 4096)        # pitch, yaw counts per revolution
#: Board identifiers: the hardware, and the virtual AERO 2 of Quanser Interactive Labs.
BOARDS = {"quanser": "0", "virtual": "0@tcpip://localhost:18950"}
SDK_MODULE = "quanser.hardware"


def load_sdk(module: str = SDK_MODULE):
    """Quanser's HIL module, imported only here; InputError (exit 2) without it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"--io quanser/virtual: the Quanser HIL SDK (Python module {module}) is not installed; "
                         "it comes with Quanser's installers (QUARC or the Quanser SDK), not from PyPI") from None


class QuanserIO:
    """Quanser's AERO 2 through its HIL API (``quanser.hardware``), board ``"0"`` (``--io quanser``)
    or the virtual AERO 2 ``"0@tcpip://localhost:18950"`` (``--io virtual``). Not run on hardware.

    The sequence follows Quanser's own wrapper: ``HIL().open("quanser_aero2_usb", board)``;
    on start the encoders are zeroed (``set_encoder_counts`` on channels 0-3), 0 V written, then
    the motors enabled (``write_digital`` 1 on channels 0, 1), and a task-based reader created at
    the loop rate (analog inputs 0, 1, encoders 0-3, other channels 14002, 14003; buffer overflow
    mode overwrite on the hardware, wait on the virtual AERO 2) and started on
    ``Clock.HARDWARE_CLOCK_0``; ``read`` is one ``task_read`` (it waits for the board's sample:
    ``paced``); ``write`` one ``write_analog`` on channels 0, 1. On every exit: 0 V, motors
    disabled, ``task_stop``, ``task_delete``, ``close``, each attempted whatever the others did;
    an ``HILError`` is reported with ``get_error_message()``.
    """

    paced = True
    name = "quanser"

    def __init__(self, scenario: Scenario, board: str = BOARDS["quanser"], sdk=None):
        self.scenario = scenario
        self.board = board
        self.hw = sdk if sdk is not None else load_sdk()
        self.card = None
        self.task = None
        self.enabled = False
        self.x10 = np.array(scenario.initial.x1, dtype=float)
        self.rpc = np.array([2.0 * math.pi / c for c in AERO2_COUNTS])
        u32 = np.uint32
        self._aout = np.array(AERO2_ANALOG_OUT, dtype=u32)
        self._dout = np.array(AERO2_DIGITAL_ENABLE, dtype=u32)
        self._ain = np.array(AERO2_ANALOG_IN, dtype=u32)
        self._enc = np.array(AERO2_ENCODERS, dtype=u32)
        self._oth = np.array(AERO2_RATES, dtype=u32)
        self._abuf = np.zeros(len(AERO2_ANALOG_IN))
        self._ebuf = np.zeros(len(AERO2_ENCODERS), dtype=np.int32)
        self._obuf = np.zeros(len(AERO2_RATES))
        self._volts = np.zeros(2)

    def _message(self, what: str, exc: Exception) -> str:
        """``quanser: what: ...``: an HILError's own message; anything else the SDK or its driver
        raised with its type in front (a RuntimeError from a failing USB stack is a rig error too)."""
        text = exc.get_error_message() if isinstance(exc, self.hw.HILError) else exception_text(exc)
        return f"quanser: {what}: {text}"

    def _hil(self, what: str, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:
            raise RigError(self._message(what, exc)) from None

    def open(self) -> None:
        """``HIL().open("quanser_aero2_usb", board)``; RigError with the SDK's message if it fails. The
        motors stay disabled."""
        self.card = self.hw.HIL()
        self._hil(f"open({AERO2_CARD!r}, {self.board!r})", self.card.open, AERO2_CARD, self.board)

    def start(self, rate: float) -> None:
        """Zero the encoders (channels 0-3), write 0 V, enable the motors (``write_digital`` 1 on 0, 1),
        then create and start the task-based reader at ``rate`` Hz on ``HARDWARE_CLOCK_0`` (buffer
        overflow: overwrite on the hardware, wait on the virtual AERO 2). RigError on any HIL error."""
        c = self.card
        self._hil("set_encoder_counts", c.set_encoder_counts, self._enc, len(self._enc),
                  np.zeros(len(self._enc), dtype=np.int32))
        self._hil("write_analog", c.write_analog, self._aout, len(self._aout), np.zeros(2))
        self.enabled = True  # from here on, every exit disables
        self._hil("write_digital", c.write_digital, self._dout, len(self._dout), np.ones(2, dtype=np.int8))
        self.task = self._hil("task_create_reader", c.task_create_reader, int(round(rate)), self._ain, len(self._ain),
                              self._enc, len(self._enc), None, 0, self._oth, len(self._oth))
        # As Quanser's wrapper: the hardware overwrites old samples when the reader falls behind (the
        # loop reads the newest, not a backlog); the virtual AERO 2 waits instead.
        modes = importlib.import_module(self.hw.__name__ + ".enumerations").BufferOverflowMode
        mode = modes.OVERWRITE_ON_OVERFLOW if self.board == BOARDS["quanser"] else modes.WAIT_ON_OVERFLOW
        self._hil("task_set_buffer_overflow_mode", c.task_set_buffer_overflow_mode, self.task, mode)
        self._hil("task_start", c.task_start, self.task, self.hw.Clock.HARDWARE_CLOCK_0, float(rate),
                  self.hw.HIL.INFINITE)

    def read(self, k: int, t: float):
        """One ``task_read`` of one sample (it waits for the board's sample); returns ``(y, y_dot)``: the
        initial angles plus the pitch and yaw encoder counts (channels 2, 3; 2880 and 4096 counts a
        revolution) in rad, and the rates of channels 14002, 14003 in rad/s. ``k``, ``t`` are not used."""
        self._hil("task_read", self.card.task_read, self.task, 1, self._abuf, self._ebuf, None, self._obuf)
        y = self.x10 + self._ebuf[2:4].astype(float) * self.rpc
        return y, self._obuf * self.rpc

    def write(self, k: int, t: float, v1: float, v2: float) -> None:
        """``write_analog`` of ``v1``, ``v2`` (V) on the motor channels 0, 1, as given (not clipped here: the
        supervisor clipped them to ``rig.voltage_limit``); RigError on an error of the SDK."""
        self._volts[0] = v1
        self._volts[1] = v2
        self._hil("write_analog", self.card.write_analog, self._aout, len(self._aout), self._volts)

    def safe_stop(self) -> list[str]:
        """Write 0 V on channels 0, 1, then disable the motors (``write_digital`` 0), each attempted
        whatever the other did; returns the errors (an HILError or any other exception) as messages
        instead of raising (none before :meth:`open`)."""
        errors = []
        if self.card is None:
            return errors
        for what, fn, args in (("write_analog 0 V", self.card.write_analog, (self._aout, len(self._aout), np.zeros(2))),
                               ("write_digital disable", self.card.write_digital,
                                (self._dout, len(self._dout), np.zeros(2, dtype=np.int8)))):
            try:
                fn(*args)
            except Exception as exc:  # any exception: the disable must go out even if the 0 V write raised
                errors.append(self._message(what, exc))
        self.enabled = False
        return errors

    def close(self) -> None:
        """``task_stop`` and ``task_delete`` of the reader (if created), then ``close`` the card, each
        attempted whatever the others did; their errors (of any type) are kept in ``close_errors``,
        never raised."""
        if self.card is None:
            return
        steps = []
        if self.task is not None:
            steps += [("task_stop", self.card.task_stop, (self.task,)), ("task_delete", self.card.task_delete, (self.task,))]
        steps.append(("close", self.card.close, ()))
        for what, fn, args in steps:
            try:
                fn(*args)
            except Exception as exc:
                self.close_errors = getattr(self, "close_errors", []) + [self._message(what, exc)]
        self.task = self.card = None


def make(kind: str, scenario: Scenario, sdk=None):
    """The interface of ``--io kind``: ``twin``, ``quanser`` or ``virtual``."""
    if kind == "twin":
        return TwinIO(scenario)
    if kind in BOARDS:
        return QuanserIO(scenario, BOARDS[kind], sdk=sdk)
    raise InputError(f"--io {kind!r}: expected twin, quanser or virtual")
