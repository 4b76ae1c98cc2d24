"""The digital twin's UDP protocol: small fixed-size little-endian packets on 127.0.0.1.

Every packet starts with the header ``<2sBBI``: magic ``b"H2"``, protocol :data:`VERSION`, the
packet type and a sequence number (uint32; the runner numbers its periods, the twin echoes the
number of the request it answers). Then, by type (``struct`` formats, sizes in bytes)::

    HELLO 0  runner -> twin  header + t (f64)                       16   start: the twin's clock starts at 0
    READ  1  runner -> twin  header + t (f64)                       16   "sample the encoders now"
    STATE 2  twin -> runner  header + t (f64) + counts 4 x f64       64   reply to HELLO and READ
                             + rates 2 x f64
    WRITE 3  runner -> twin  header + t (f64) + volts 2 x f64        36   the voltages, from now on
                             + enable (u8) + 3 pad
    STOP  4  runner -> twin  header + t (f64)                       16   zero volts, disable, exit

``t`` is the sender's time since the start, s. In STATE, ``t`` is the twin's plant time (the
wall-clock time since HELLO, to which it has advanced the plant); ``counts`` are the encoder
channels as on the AERO 2 (0, 1 the motors, which the twin does not model and reports as 0; 2
pitch, 3 yaw), counted from the angles at the start (the encoders are zeroed there); ``rates``
pitch and yaw in counts/s (the AERO 2's "other" channels 14002, 14003). Counts are float64:
whole numbers for a quantised sensor without noise (``sensor.counts_per_rev``), fractional with
``sensor.noise_std`` or without quantisation (then :data:`IDEAL_COUNTS_PER_REV` a revolution).
A WRITE with ``enable = 0`` disables the motors (zero torque whatever the volts). The runner
sends READ, waits for STATE, computes, sends WRITE: one round trip and one packet a period.
"""

from __future__ import annotations

import math
import struct

from ..errors import ProtocolError  # noqa: F401 - re-exported

MAGIC = b"H2"
VERSION = 1
HELLO, READ, STATE, WRITE, STOP = range(5)
HEADER = struct.Struct("<2sBBI")
_TIME = struct.Struct("<2sBBId")
_STATE = struct.Struct("<2sBBId4d2d")
_WRITE = struct.Struct("<2sBBIdddB3x")
#: Counts per revolution reported for an axis without quantisation (``counts_per_rev = 0``).
IDEAL_COUNTS_PER_REV = 1 << 24
#: Largest packet (STATE).
MAX_PACKET = _STATE.size


def counts_per_rev(sensor_counts: int) -> int:
    """Counts a revolution on the wire for an axis with ``sensor.counts_per_rev = sensor_counts``."""
    return sensor_counts if sensor_counts > 0 else IDEAL_COUNTS_PER_REV


def radians_per_count(sensor_counts: int) -> float:
    """Radians a count on the wire for an axis with ``sensor.counts_per_rev = sensor_counts``:
    ``2 pi /`` :func:`counts_per_rev`."""
    return 2.0 * math.pi / counts_per_rev(sensor_counts)


def pack_time(kind: int, seq: int, t: float) -> bytes:
    """HELLO, READ or STOP."""
    return _TIME.pack(MAGIC, VERSION, kind, seq & 0xFFFFFFFF, t)


def pack_state(seq: int, t: float, counts, rates) -> bytes:
    """STATE answering request ``seq``: the twin's plant time ``t``, ``counts`` (4) and ``rates`` (2, counts/s)."""
    return _STATE.pack(MAGIC, VERSION, STATE, seq & 0xFFFFFFFF, t, *counts, *rates)


def pack_write(seq: int, t: float, v1: float, v2: float, enable: bool) -> bytes:
    """WRITE of the voltages ``v1``, ``v2`` at time ``t``, with ``enable`` as 1 or 0."""
    return _WRITE.pack(MAGIC, VERSION, WRITE, seq & 0xFFFFFFFF, t, v1, v2, 1 if enable else 0)


_SIZES = {HELLO: _TIME.size, READ: _TIME.size, STOP: _TIME.size, STATE: _STATE.size, WRITE: _WRITE.size}


def unpack(data: bytes) -> tuple:
    """``(kind, seq, t, *payload)``: payload ``counts (4), rates (2)`` for STATE, ``v1, v2, enable``
    for WRITE, nothing for the others. ProtocolError for anything else."""
    if len(data) < HEADER.size:
        raise ProtocolError(f"packet of {len(data)} bytes, shorter than the {HEADER.size}-byte header")
    magic, version, kind, seq = HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION:
        raise ProtocolError(f"not a heli2dof twin packet (magic {magic!r}, version {version})")
    if kind not in _SIZES or len(data) != _SIZES[kind]:
        raise ProtocolError(f"packet type {kind} of {len(data)} bytes is not one of this protocol's")
    if kind == STATE:
        _, _, _, seq, t, c0, c1, c2, c3, r0, r1 = _STATE.unpack(data)
        return kind, seq, t, (c0, c1, c2, c3), (r0, r1)
    if kind == WRITE:
        _, _, _, seq, t, v1, v2, en = _WRITE.unpack(data)
        return kind, seq, t, v1, v2, bool(en)
    _, _, _, seq, t = _TIME.unpack(data)
    return kind, seq, t
