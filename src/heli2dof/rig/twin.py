"""The digital twin: the true plant of a scenario in its own process, clocked by the wall clock.

``heli2dof twin SCENARIO --port P`` (or ``--io twin`` of ``heli2dof rig``, which starts it)
serves the protocol of :mod:`heli2dof.rig.protocol` on 127.0.0.1 only. The plant is the
simulator's (:func:`heli2dof.sim.loop.advance_plant`: the same compiled right-hand side with
saturation, DAC, actuator lag, thrust map and disturbance); on every packet it is advanced by
the wall-clock time that passed since the last one, with the voltages last written held, so a
late command has its physical consequence. The encoders are the sensor's quantisation and
noise (``sensor.counts_per_rev``, ``sensor.noise_std``, drawn from ``seed`` one pair per READ,
the order of the simulator's stream); the velocity filter and the delay are the runner's (on a
rig they are software). The twin stops by itself: on STOP, after ``rig.twin_timeout`` seconds
without a packet, and once its clock passes ``duration + rig.twin_timeout``.
"""

from __future__ import annotations

import gc
import math
import socket
import sys
import time

import numpy as np

from ..components.quantiser import quantise
from ..controllers.base import EV_OK
from ..layout import SP_Q1, SP_Q2, SP_STD1, SP_STD2, XP_LAG, XP_PSI, XP_PSI_DOT, XP_THETA, XP_THETA_DOT
from ..scenario.config import Scenario
from ..sim.compose import compose, initial_plant
from ..sim.loop import ADVANCE_WORKSPACE, advance_plant
from . import protocol as P

#: Address the twin binds to: the loopback interface only.
HOST = "127.0.0.1"


class Twin:
    """The true plant of ``scenario`` advanced to given times (no sockets: :func:`serve` adds them).

    Parameters
    ----------
    scenario : Scenario
        Plant (nominal, uncertainty, thrust), actuator, disturbance, sensor's quantisation and noise.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = sc = scenario
        L = compose(sc)
        self._arrays = (L.plant_true, L.env, L.ap)
        self.sp = L.sp
        self.ws = np.zeros(ADVANCE_WORKSPACE)
        self.rpc = np.array([P.radians_per_count(c) for c in sc.sensor.counts_per_rev])
        self.x10 = np.array(sc.initial.x1, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: the initial state, motors disabled, the noise stream from ``seed``."""
        self.xp = initial_plant(self.scenario)
        self.t = 0.0
        self.u = (0.0, 0.0)
        self.enabled = False
        self.started = False
        self.diverged = False
        self.rng = np.random.default_rng(self.scenario.seed)

    def advance_to(self, t: float) -> None:
        """Advance the plant to time ``t`` with the held voltages (zero while disabled)."""
        if t <= self.t or self.diverged:
            self.t = max(self.t, t)
            return
        u1, u2 = self.u if self.enabled else (0.0, 0.0)
        ev = advance_plant(self.xp, self.t, t, self.scenario.dt, u1, u2, *self._arrays, self.ws)
        self.diverged = ev != EV_OK
        self.t = t

    def write(self, v1: float, v2: float, enable: bool) -> None:
        """The voltages from now on; the actuator lag starts at the first enabled command."""
        v1 = v1 if math.isfinite(v1) else 0.0  # a rig's DAC cannot output NaN: a broken packet is 0 V
        v2 = v2 if math.isfinite(v2) else 0.0
        if enable and not self.started:
            from ..components.actuator import first_applied

            if any(tc > 0 for tc in self.scenario.actuator.time_constant):
                self.xp[XP_LAG] = first_applied(self.scenario, v1, v2)
            self.started = True
        self.u = (v1, v2)
        self.enabled = bool(enable)

    def measure(self, noise: bool = True) -> tuple[tuple, tuple]:
        """Encoder counts (motor 0, motor 1, pitch, yaw) and rates (pitch, yaw) in counts/s, now;
        ``noise = False`` leaves the noise stream alone (the reply to HELLO: the stream's first pair
        is the first READ's, as the simulator's first pair is the first sampling instant's)."""
        n = self.rng.standard_normal(2) if noise else (0.0, 0.0)
        counts = [0.0, 0.0]
        for i, (angle, q, std) in enumerate(((XP_THETA, SP_Q1, SP_STD1), (XP_PSI, SP_Q2, SP_STD2))):
            y = quantise(self.xp[angle], self.sp[q]) + self.sp[std] * n[i]
            counts.append(float((y - self.x10[i]) / self.rpc[i]))
        rates = tuple(float(self.xp[rate] / self.rpc[i]) for i, rate in enumerate((XP_THETA_DOT, XP_PSI_DOT)))
        return tuple(counts), rates


def serve(scenario: Scenario, port: int = 0, first_wait: float | None = None, log=None) -> dict:
    """Serve the twin on ``127.0.0.1:port`` (0: a free port) until STOP or a timeout; a summary dict.

    Prints ``heli2dof twin: listening on 127.0.0.1:PORT`` (through ``log``) once it is ready.
    ``first_wait``: seconds to wait for the first packet (default ``rig.twin_timeout``).
    """
    log = log or (lambda m: print(m, flush=True))
    sc = scenario
    twin = Twin(sc)
    timeout = sc.rig.twin_timeout
    horizon = sc.duration + timeout
    twin.advance_to(sc.dt)  # compile / load the plant kernel before saying ready
    twin.reset()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    packets = bad = 0
    why = "stopped"
    try:
        sock.bind((HOST, port))
        log(f"heli2dof twin: listening on {HOST}:{sock.getsockname()[1]}")
        sock.settimeout(first_wait if first_wait is not None else timeout)
        epoch = None
        gc.collect()
        gc.disable()
        try:
            # Bounded: each pass takes a packet or ends the loop (timeout); the clock bounds the run.
            while True:
                try:
                    data, addr = sock.recvfrom(P.MAX_PACKET + 1)
                except socket.timeout:
                    why = f"no packet for {sock.gettimeout():g} s"
                    break
                now = time.perf_counter()
                packets += 1
                try:
                    msg = P.unpack(data)
                except P.ProtocolError:
                    bad += 1
                    continue
                kind, seq = msg[0], msg[1]
                if kind == P.HELLO:
                    twin.reset()
                    epoch = now
                    sock.settimeout(timeout)
                    counts, rates = twin.measure(noise=False)
                    sock.sendto(P.pack_state(seq, 0.0, counts, rates), addr)
                    continue
                if epoch is None:
                    bad += 1  # nothing before HELLO
                    continue
                t = now - epoch
                twin.advance_to(t)
                if kind == P.READ:
                    counts, rates = twin.measure()
                    sock.sendto(P.pack_state(seq, twin.t, counts, rates), addr)
                elif kind == P.WRITE:
                    twin.write(msg[3], msg[4], msg[5])
                elif kind == P.STOP:
                    twin.write(0.0, 0.0, False)
                    why = "STOP received"
                    break
                if t > horizon:
                    why = f"clock past duration + rig.twin_timeout ({horizon:g} s)"
                    break
        finally:
            gc.enable()
            twin.write(0.0, 0.0, False)
    finally:
        sock.close()
    return {"packets": packets, "bad_packets": bad, "end_time": twin.t, "diverged": twin.diverged, "why": why}


def main(scenario: Scenario, port: int, first_wait: float | None) -> int:
    """``heli2dof twin``: serve, then one line saying why it stopped."""
    s = serve(scenario, port, first_wait)
    print(f"heli2dof twin: {s['why']}; {s['packets']} packets ({s['bad_packets']} refused), plant time "
          f"{s['end_time']:.3f} s{'; the plant diverged' if s['diverged'] else ''}", file=sys.stderr, flush=True)
    return 0
