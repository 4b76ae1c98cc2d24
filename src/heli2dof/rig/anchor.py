"""The timing anchor: a bare sleep-then-spin loop doing one loopback UDP round trip a period.

The same waiting (:func:`heli2dof.rig.runtime.wait_until`) and the same timing definitions as the
runner, against an echo peer in its own process, with nothing else in the loop: what this
machine's scheduler and loopback allow, measured in the same run as the runner's figures
(``benchmarks/rig.py``, docs/RIG.md).
"""

from __future__ import annotations

import gc
import socket
import subprocess
import sys
import time

import numpy as np

from .runtime import timing_metrics, wait_until

#: The echo peer: answers every datagram on 127.0.0.1 until 2 s of silence.
_ECHO = ("import socket;s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM);s.bind(('127.0.0.1',0));"
         "print(s.getsockname()[1],flush=True);s.settimeout(2.0)\n"
         "while True:\n try:\n  d,a=s.recvfrom(64)\n except socket.timeout:\n  break\n s.sendto(d,a)\n")


def round_trip_loop(rate: float, seconds: float) -> dict:
    """Timing metrics of ``seconds`` of the bare loop at ``rate`` Hz (keys of
    :func:`~heli2dof.rig.runtime.timing_metrics`; a period is missed when its round trip ends after
    the next deadline)."""
    proc = subprocess.Popen([sys.executable, "-c", _ECHO], stdout=subprocess.PIPE)
    try:
        port = int(proc.stdout.readline())
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(1.0)
        addr = ("127.0.0.1", port)
        n = int(round(seconds * rate))
        h = 1.0 / rate
        late, comp = np.zeros(n), np.zeros(n)
        missed = 0
        payload = bytes(16)
        s.sendto(payload, addr)
        s.recv(64)
        gc.collect()
        gc.disable()
        try:
            t0 = time.perf_counter()
            for k in range(n):
                deadline = t0 + k * h
                wait_until(deadline)
                start = time.perf_counter()
                s.sendto(payload, addr)
                s.recv(64)
                end = time.perf_counter()
                late[k], comp[k] = start - deadline, end - start
                missed += end > deadline + h
        finally:
            gc.enable()
        s.close()
        return timing_metrics(late, comp, missed, n, 0, rate)
    finally:
        proc.kill()
        proc.wait()
