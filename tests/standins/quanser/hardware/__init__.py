"""Stand-in for ``quanser.hardware`` (tests only): the HIL calls heli2dof's adapter uses, with the
signatures of Quanser's Python HIL API (as its AERO 2 wrapper calls them), recording every call.

``CALLS`` collects ``(name, args)``; ``SCRIPT`` lets a test shape the rig: ``encoders(k)`` the four
encoder counts of sample ``k`` (default zeros), ``fail`` a dict ``{call name: (k or None, exception)}``
raising at the ``k``-th ``task_read``; for another call at every call when ``k`` is None, else from
its ``k``-th call on (counted from 0).
"""

import time

import numpy as np

from .enumerations import BufferOverflowMode  # noqa: F401

CALLS = []
SCRIPT = {}


def reset():
    CALLS.clear()
    SCRIPT.clear()


class HILError(Exception):
    def __init__(self, code=-1, message="stand-in HIL error"):
        super().__init__(message)
        self.error_code = code
        self._message = message

    def get_error_message(self):
        return self._message


class Clock:
    SYSTEM_CLOCK_1 = -1
    HARDWARE_CLOCK_0 = 0


class _Task:
    def __init__(self, frequency):
        self.frequency = frequency
        self.samples = 0
        self.t0 = None


class HIL:
    INFINITE = -1

    def __init__(self):
        self._open = False

    def _record(self, name, *args):
        nth = sum(1 for c in CALLS if c[0] == name)
        CALLS.append((name, args))
        fail = SCRIPT.get("fail", {}).get(name)
        if fail is not None and (fail[0] is None or nth >= fail[0]):
            raise fail[1]

    def open(self, card_type, card_identifier):
        self._record("open", card_type, card_identifier)
        self._open = True

    def is_valid(self):
        return self._open

    def close(self):
        self._record("close")
        self._open = False

    def set_encoder_counts(self, channels, num_channels, buffer):
        self._record("set_encoder_counts", list(np.asarray(channels)), num_channels, list(np.asarray(buffer)))

    def write_digital(self, channels, num_channels, buffer):
        self._record("write_digital", list(np.asarray(channels)), num_channels, list(np.asarray(buffer)))

    def write_analog(self, channels, num_channels, buffer):
        self._record("write_analog", list(np.asarray(channels)), num_channels, [float(v) for v in np.asarray(buffer)])

    def task_create_reader(self, samples_in_buffer, analog_channels, num_analog_channels, encoder_channels,
                           num_encoder_channels, digital_channels, num_digital_channels, other_channels,
                           num_other_channels):
        self._record("task_create_reader", samples_in_buffer, list(np.asarray(analog_channels)), num_analog_channels,
                     list(np.asarray(encoder_channels)), num_encoder_channels, digital_channels, num_digital_channels,
                     list(np.asarray(other_channels)), num_other_channels)
        return _Task(samples_in_buffer)

    def task_set_buffer_overflow_mode(self, task, mode):
        self._record("task_set_buffer_overflow_mode", mode)

    def task_start(self, task, clock, frequency, num_samples):
        self._record("task_start", clock, frequency, num_samples)
        task.frequency = frequency
        task.t0 = time.perf_counter()

    def task_read(self, task, num_samples, analog_buffer, encoder_buffer, digital_buffer, other_buffer):
        k = task.samples
        CALLS.append(("task_read", (num_samples,)))
        fail = SCRIPT.get("fail", {}).get("task_read")
        if fail is not None and fail[0] == k:
            raise fail[1]
        due = task.t0 + k / task.frequency  # the board's clock: block until sample k exists
        while time.perf_counter() < due:
            pass
        enc = SCRIPT.get("encoders")
        encoder_buffer[:] = enc(k) if enc else 0
        analog_buffer[:] = 0.0
        other_buffer[:] = 0.0
        task.samples += 1
        return num_samples

    def task_stop(self, task):
        self._record("task_stop")

    def task_delete(self, task):
        self._record("task_delete")
