"""The vehicle's telemetry streams on simulated time: their rates, when each is due, and the messages they carry.

Rates are in Hz of simulated time (so a stream carries the same content at any --speed, judged by its
time_boot_ms); SET_MESSAGE_INTERVAL changes them. Frame conversions are the HIL contract's (`plant.hil.contract`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import (
    ABSENT_OK,
    ACCEPTED,
    ALT_BIT,
    CAPABILITIES,
    CONTROL_BITS,
    DENIED,
    FW_VERSION,
    INT32_MAX,
    MASK_IGNORE_RATES,
    MASK_IGNORE_THRUST,
    MOTOR_BIT,
    PREARM_BIT,
    SENSORS_HIL,
    SENSORS_PRESENT,
    UNSUPPORTED,
)
from plant.frames import euler_from_quat, quat_from_euler
from plant.hil import contract as hil

if TYPE_CHECKING:
    from fcu.ground.core import Ground

#: Default stream rates (Hz, simulated time); SET_MESSAGE_INTERVAL changes them.
DEFAULT_RATES: dict[int, float] = {
    mav.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    mav.MAVLINK_MSG_ID_ATTITUDE_TARGET: 10.0,
    mav.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 10.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 10.0,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 0.0,
}
MAX_RATE_HZ = 400.0                  # a stream is sent at most once per control step


@dataclass
class Telemetry:
    """One control step's numbers for the streams (MAVLink frames where marked)."""

    time_us: int
    meas: hil.Measurement                  # the wire measurement (FRD/NED)
    quat: np.ndarray                       # [w,x,y,z] measured attitude, thesis frames (body FLU -> world NWU)
    omega_c: np.ndarray                    # rad/s, rotor speed commands
    tau_c: np.ndarray                      # N m, joint torque commands
    nn_delta: np.ndarray                   # N m, thesis body frame
    load: float                            # control-step compute time / 2.5 ms
    euler_limited: np.ndarray | None = None   # rad, thesis frame: the target as flown when the tilt limit acted
    cut: int = 0                           # why the safety envelope cut the motors (fcu.kernels.CUT_*), 0: it has not
    nn_on: bool = False                    # the adaptive term is flying (enabled, not switched off by its supervisor)

    @cached_property
    def euler_thesis(self) -> np.ndarray:
        """rad, thesis frame, of `quat` (computed when a stream needs it, not on every step)."""
        return euler_from_quat(self.quat)


@dataclass
class StreamScheduler:
    """Which stream is due when (simulated µs), and the rates SET_MESSAGE_INTERVAL sets."""

    rates: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_RATES))
    last: Telemetry | None = None                  # the latest telemetry (what REQUEST_MESSAGE answers from)
    _next_due: dict[int, int] = field(default_factory=dict)
    _next_any: float = -1                          # µs: the earliest stream due (-1: look at every stream)

    def restart(self) -> None:
        """Streams due again from the next step (a new plant started its simulated time again at 0)."""
        self._next_due.clear()
        self._next_any = -1

    def set_interval(self, mid: int, iv: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL's result: -1 stops the stream, 0 restores its default, 0 < iv <= INT32_MAX
        µs sets it (at most MAX_RATE_HZ); anything else (NaN, inf, < -1, longer than MESSAGE_INTERVAL can carry)
        is DENIED."""
        if not (iv in (-1.0, 0.0) or 0.0 < iv <= INT32_MAX):
            return DENIED
        if mid not in self.rates:
            return UNSUPPORTED
        self.rates[mid] = 0.0 if iv == -1 else DEFAULT_RATES[mid] if iv == 0 else min(MAX_RATE_HZ, 1e6 / iv)
        self._next_due.pop(mid, None)
        self._next_any = -1
        return ACCEPTED

    def interval_us(self, mid: int) -> int:
        """MESSAGE_INTERVAL.interval_us of a stream: its period, -1 when stopped (fits int32)."""
        r = self.rates[mid]
        return min(INT32_MAX, int(round(1e6 / r))) if r > 0 else -1

    def due(self, tel: Telemetry, g: Ground) -> list[mav.MAVLink_message]:
        """The stream messages due at tel.time_us (each stream at its rate, on simulated time)."""
        self.last = tel
        t = tel.time_us
        if t < self._next_any:                  # nothing due before then (most steps)
            return []
        out: list[mav.MAVLink_message] = []
        nxt = math.inf
        for mid, rate in self.rates.items():
            if rate <= 0.0:
                continue
            due = self._next_due.get(mid)
            if due is None or t >= due:
                period = int(round(1e6 / rate))
                due = self._next_due[mid] = (t // period + 1) * period
                out.extend(message(mid, tel, g))
            nxt = min(nxt, due)
        self._next_any = nxt
        return out


def message(mid: int, tel: Telemetry, g: Ground) -> list[mav.MAVLink_message]:
    """The message(s) of one stream for this telemetry and the vehicle's state g."""
    ms = tel.time_us // 1000 & 0xFFFFFFFF
    m = tel.meas
    rates = [float(v) for v in m.rates]
    if mid == mav.MAVLINK_MSG_ID_ATTITUDE:
        e = hil.euler_to_mav(tel.euler_thesis)
        return [mav.MAVLink_attitude_message(ms, float(e[0]), float(e[1]), float(e[2]), *rates)]
    if mid == mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
        q = [float(v) for v in m.quat]
        return [mav.MAVLink_attitude_quaternion_message(ms, *q, *rates, [0.0] * 4)]
    if mid == mav.MAVLINK_MSG_ID_ATTITUDE_TARGET:             # the target in force, as flown
        mask = MASK_IGNORE_RATES | (MASK_IGNORE_THRUST if g.thrust is None else 0)
        qt = g.q_target_ned if tel.euler_limited is None else hil.quat_to_mav(quat_from_euler(*tel.euler_limited))
        return [mav.MAVLink_attitude_target_message(ms, mask, [float(v) for v in qt], 0.0, 0.0, 0.0,
                                                    float(g.thrust or 0.0))]
    if mid == mav.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS:
        a = [float(v) for v in tel.omega_c] + [float(v) for v in tel.tau_c]
        return [mav.MAVLink_actuator_output_status_message(tel.time_us, len(a), a + [0.0] * (32 - len(a)))]
    if mid == mav.MAVLINK_MSG_ID_SYS_STATUS:
        return [g.sys_status(tel)]
    if mid == mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
        n = g.n_links
        arm = m.arm
        nn = hil.vec_to_mav(tel.nn_delta)
        vals = [("Q1", arm[0]), ("Q2", arm[1] if n > 1 else 0.0), ("Q1_C", g.q_joint[0]),
                ("Q2_C", g.q_joint[1] if n > 1 else 0.0), ("NN_DX", nn[0]), ("NN_DY", nn[1]), ("NN_DZ", nn[2]),
                ("NN_ON", 1.0 if tel.nn_on else 0.0), ("GRIP", 1.0 if g.gripper else 0.0)]
        return [mav.MAVLink_named_value_float_message(ms, k.encode(), float(v)) for k, v in vals]
    if mid == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        hdg = int(round(math.degrees(hil.euler_to_mav(tel.euler_thesis)[2]) * 100)) % 36000
        rel = m.alt - int(round(hil.HOME_ALT_M * 1000))
        return [mav.MAVLink_global_position_int_message(ms, m.lat, m.lon, m.alt, rel, int(m.vel[0]), int(m.vel[1]),
                                                        int(m.vel[2]), hdg)]
    if mid == mav.MAVLINK_MSG_ID_HOME_POSITION:
        return [home_position(tel.time_us)]
    return []


def sys_status(g: Ground, tel: Telemetry) -> mav.MAVLink_message:
    """SYS_STATUS as it is: the plant's sensors (healthy while the HIL link is up), the control the fcu runs
    (enabled while armed; altitude hold while no thrust is given), motor outputs, the pre-arm checks; no
    geofence (not present, not in error: health 1), no battery (its bit clear everywhere, its fields "not sent":
    UINT16_MAX mV, -1 cA, -1 %). load = control-step compute time /
    2.5 ms; errors_comm = unparsable frames."""
    hil_ok = g.hil_up and not g.hil_lost
    flying = g.armed and not g.terminated
    alt_on = g.thrust is None and g.params.values["ALT_HOLD"] >= 0.5
    enabled = SENSORS_HIL | PREARM_BIT | ((CONTROL_BITS | MOTOR_BIT | (ALT_BIT if alt_on else 0)) if flying else 0)
    health = ((SENSORS_HIL if hil_ok else 0) | (CONTROL_BITS | ALT_BIT | MOTOR_BIT if tel.cut == 0 else 0)
              | (PREARM_BIT if g.prearm_failure() is None else 0) | ABSENT_OK)
    load = max(0, min(1000, int(round(tel.load * 1000))))
    return mav.MAVLink_sys_status_message(SENSORS_PRESENT, enabled, health, load, 65535, -1, -1, 0,
                                          min(65535, g.bad_packets), 0, 0, 0, 0, 0, 0, 0)


def autopilot_version(sysid: int) -> mav.MAVLink_message:
    """AUTOPILOT_VERSION: the capabilities (MAVLink 2, bytewise parameters, attitude targets, COMMAND_INT)."""
    return mav.MAVLink_autopilot_version_message(CAPABILITIES, FW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                 0, 0, sysid, [0] * 18)


def home_position(t_us: int) -> mav.MAVLink_message:
    """HOME_POSITION: the thesis' campus (plant.hil.contract's home), at sim time t_us."""
    return mav.MAVLink_home_position_message(int(round(hil.HOME_LAT_DEG * 1e7)), int(round(hil.HOME_LON_DEG * 1e7)),
                                             int(round(hil.HOME_ALT_M * 1e3)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                             0.0, 0.0, 0.0, int(t_us))
