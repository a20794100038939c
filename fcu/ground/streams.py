"""The vehicle's telemetry streams on simulated time: their rates, when each is due, and a step's numbers.

Rates are in Hz of simulated time (so a stream carries the same content at any --speed, judged by its
time_boot_ms); SET_MESSAGE_INTERVAL changes them. The messages they carry are `fcu.ground.reports`'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import ACCEPTED, DENIED, INT32_MAX, UNSUPPORTED
from plant.frames import euler_from_quat
from plant.hil import contract as hil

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

    def due(self, tel: Telemetry) -> list[int]:
        """The ids of the streams due at tel.time_us (each stream at its rate, on simulated time), in rate order."""
        self.last = tel
        t = tel.time_us
        if t < self._next_any:                  # nothing due before then (most steps)
            return []
        out: list[int] = []
        nxt = math.inf
        for mid, rate in self.rates.items():
            if rate <= 0.0:
                continue
            due = self._next_due.get(mid)
            if due is None or t >= due:
                period = int(round(1e6 / rate))
                due = self._next_due[mid] = (t // period + 1) * period
                out.append(mid)
            nxt = min(nxt, due)
        self._next_any = nxt
        return out
