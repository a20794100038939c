"""The lockstep's MAVLink 2 messages: one step's sensor datagram and the fcu's answer, packed and parsed.

HIL_SENSOR + HIL_STATE_QUATERNION + DEBUG_FLOAT_ARRAY "ARM" carry a `plant.hil.contract.Measurement`;
HIL_ACTUATOR_CONTROLS carries the fcu's controls. Packed by `plant.hil.codec` (byte-identical to pymavlink).
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from plant.hil import codec
from plant.hil.codec import Message, mav_link  # noqa: F401  (re-exported)
from plant.hil.codec import pack_message as pack  # noqa: F401  (re-exported)
from plant.hil.contract import INT16_MAX, Measurement

ARM_NAME = "ARM"                   # DEBUG_FLOAT_ARRAY.name
ARM_ARRAY_ID = 1                   # DEBUG_FLOAT_ARRAY.array_id
LOCKSTEP_FLAG = 1                  # HIL_ACTUATOR_CONTROLS.flags bit 0
RESET_FLAG = 2                     # HIL_ACTUATOR_CONTROLS.flags bit 1: return to the start state (a vehicle reset)
MODE_ARMED = 128                   # HIL_ACTUATOR_CONTROLS.mode: MAV_MODE_FLAG_SAFETY_ARMED
SENSOR_FIELDS = 0x3F               # HIL_SENSOR.fields_updated: x/y/z acc and x/y/z gyro
FRAME_TYPES = ("HIL_SENSOR", "HIL_STATE_QUATERNION", "DEBUG_FLOAT_ARRAY")
G_MG = 9.80665 / 1000.0            # m/s^2 per mG (HIL_STATE_QUATERNION x/y/zacc)


_ID_SENSOR = mavlink2.MAVLINK_MSG_ID_HIL_SENSOR
_ID_STATE = mavlink2.MAVLINK_MSG_ID_HIL_STATE_QUATERNION
_ID_ARM = mavlink2.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY
_ID_CONTROLS = mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
_ARM_NAME = ARM_NAME.encode()
_ZEROS58 = (0.0,) * 58


def encode_measurement(mav: mavlink2.MAVLink, m: Measurement) -> bytes:
    """The lockstep datagram of step m.time_us: HIL_SENSOR + HIL_STATE_QUATERNION + DEBUG_FLOAT_ARRAY "ARM".

    Lossless: every number of `m` crosses in its own wire type, so `decode_measurement` gives `m` back.
    """
    t = m.time_us
    a = m.accel.tolist()
    g = m.gyro.tolist()
    r = m.rates.tolist()
    acc_mg = [max(-32767, min(32767, int(round(v / G_MG)))) for v in a]
    q = m.quat.tolist()
    data = m.arm.tolist()
    # wire order of each message (pymavlink's generated field order; hilcodec checks it against pymavlink)
    sensor = codec.pack(mav, _ID_SENSOR, (t, a[0], a[1], a[2], g[0], g[1], g[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                             0.0, SENSOR_FIELDS, 0))
    state = codec.pack(mav, _ID_STATE, (t, q[0], q[1], q[2], q[3], r[0], r[1], r[2], m.lat, m.lon, m.alt,
                                           int(m.vel[0]), int(m.vel[1]), int(m.vel[2]), 0, 0,
                                           acc_mg[0], acc_mg[1], acc_mg[2]))
    arm = codec.pack(mav, _ID_ARM, (t, ARM_ARRAY_ID, _ARM_NAME, *data, *_ZEROS58[len(data):]))
    return sensor + state + arm


def decode_measurement(sensor: Message, state: Message, arm: Message, n_links: int) -> Measurement:
    """The Measurement carried by the three frames of one step (inverse of `encode_measurement`).

    Raises ValueError when the frames disagree on time_usec or the ARM array is not ours.
    """
    t = int(sensor.time_usec)
    if state.time_usec != t or arm.time_usec != t:
        raise ValueError(f"frames of different steps: {t}, {state.time_usec}, {arm.time_usec}")
    if arm.array_id != ARM_ARRAY_ID:
        raise ValueError(f"DEBUG_FLOAT_ARRAY array_id {arm.array_id}, expected {ARM_ARRAY_ID}")
    vx, vy, vz = state.vx, state.vy, state.vz
    sat = (abs(vx) == INT16_MAX) + (abs(vy) == INT16_MAX) + (abs(vz) == INT16_MAX)
    return Measurement(t, np.array(state.attitude_quaternion, dtype=np.float32),
                       np.array((state.rollspeed, state.pitchspeed, state.yawspeed), dtype=np.float32),
                       np.array((sensor.xgyro, sensor.ygyro, sensor.zgyro), dtype=np.float32),
                       np.array((sensor.xacc, sensor.yacc, sensor.zacc), dtype=np.float32),
                       int(state.lat), int(state.lon), int(state.alt), np.array((vx, vy, vz), dtype=np.int16),
                       np.array(arm.data[:3 * n_links], dtype=np.float32), int(sat))


def same_measurement(a: Measurement, b: Measurement) -> bool:
    """Whether two measurements carry the same numbers, bit for bit."""
    arrays = ("quat", "rates", "gyro", "accel", "vel", "arm")
    return (a.time_us == b.time_us and (a.lat, a.lon, a.alt) == (b.lat, b.lon, b.alt)
            and all(getattr(a, f).dtype == getattr(b, f).dtype
                    and getattr(a, f).tobytes() == getattr(b, f).tobytes() for f in arrays))


def encode_controls_msg(mav: mavlink2.MAVLink, time_us: int, controls: np.ndarray, armed: bool,
                        reset: bool = False) -> bytes:
    """HIL_ACTUATOR_CONTROLS for step time_us: lockstep flag set (and the reset flag if asked), the armed flag
    in `mode`."""
    flags = LOCKSTEP_FLAG | (RESET_FLAG if reset else 0)
    return codec.pack(mav, _ID_CONTROLS, (int(time_us), flags, *np.asarray(controls, np.float32).tolist(),
                                             MODE_ARMED if armed else 0))


def decode_controls_msg(msg: Message) -> tuple[int, np.ndarray, bool]:
    """(time_us, controls float32[16], armed) of a HIL_ACTUATOR_CONTROLS message."""
    return int(msg.time_usec), np.array(msg.controls, dtype=np.float32), bool(msg.mode & MODE_ARMED)


def wants_reset(msg: Message) -> bool:
    """Whether a HIL_ACTUATOR_CONTROLS asks the plant to return to its start state (flags bit 1)."""
    return bool(int(msg.flags) & RESET_FLAG)


class StepFrames:
    """One step's three sensor frames put back together from the datagrams, whatever the order they arrive in.

    A datagram usually carries one step's three frames in order (`add` hands that step on at once); otherwise each
    frame waits in its step's slot until the other two arrive. At most KEEP incomplete steps wait; older ones are
    dropped (a lost frame must not grow the table).
    """

    KEEP = 8

    def __init__(self) -> None:
        self.pending: dict[int, dict[str, Message]] = {}

    def add(self, frames: list[Message]) -> tuple[list[tuple[int, Message, Message, Message]], int]:
        """The steps these frames complete, in completion order, as (time_usec, HIL_SENSOR, HIL_STATE_QUATERNION,
        DEBUG_FLOAT_ARRAY "ARM"), and how many incomplete steps were dropped. Frames of other types are skipped."""
        if len(frames) == 3 and not self.pending:
            a, b, c = frames
            if (a.get_type() == "HIL_SENSOR" and b.get_type() == "HIL_STATE_QUATERNION"
                    and c.get_type() == "DEBUG_FLOAT_ARRAY" and c.array_id == ARM_ARRAY_ID
                    and a.time_usec == b.time_usec == c.time_usec):
                return [(int(a.time_usec), a, b, c)], 0
        done = []
        for m in frames:
            kind = m.get_type()
            if kind not in FRAME_TYPES or (kind == "DEBUG_FLOAT_ARRAY" and m.array_id != ARM_ARRAY_ID):
                continue
            t = int(m.time_usec)
            slot = self.pending.setdefault(t, {})
            slot[kind] = m
            if len(slot) == 3:
                del self.pending[t]
                done.append((t, slot["HIL_SENSOR"], slot["HIL_STATE_QUATERNION"], slot["DEBUG_FLOAT_ARRAY"]))
        dropped = 0
        if len(self.pending) > self.KEEP:
            for t in sorted(self.pending)[:-self.KEEP]:
                del self.pending[t]
                dropped += 1
        return done, dropped
