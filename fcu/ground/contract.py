"""The vehicle's ground-station contract, its constants: ports, ids, modes, results, what SYS_STATUS claims.

| PX4 main mode | here |
|---|---|
| 7 STABILIZED | holds the last attitude target from any ground tool (PX4 takes sticks instead) |
| 6 OFFBOARD | as PX4: entered only once a setpoint exists; setpoints lost for COM_OF_LOSS_T -> STABILIZED level |
| 4.3 AUTO.LOITER (Hold) | accepted as STABILIZED level hold (what MAVSDK's offboard.stop() asks for) |

Ports are PX4 SITL's two MAVLink instances; `--instance N` adds N to all but GCS_REMOTE (docs/spec/wire.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from plant.hil.ids import HIL_PORT

if TYPE_CHECKING:
    import numpy as np

#: SET_ATTITUDE_TARGET / ATTITUDE_TARGET type_mask bits (as PX4): ignore the body rates, the thrust, the attitude.
MASK_IGNORE_RATES, MASK_IGNORE_THRUST, MASK_IGNORE_ATTITUDE = 7, 64, 128
MASK_ATTITUDE_HOLD_ALT = MASK_IGNORE_RATES | MASK_IGNORE_THRUST      # an attitude target, altitude held

GCS_PORT = 18570                     # the fcu's ground-tool port (QGroundControl, MAVProxy)
GCS_REMOTE = 14550                   # where the fcu sends to ground tools (not shifted by --instance)
API_PORT = 14580                     # the fcu's API port (gcs, MAVSDK)
API_REMOTE = 14540                   # where the fcu sends to API clients


@dataclass
class Ports:
    """Every port of one vehicle instance (PX4's -i: +N on all but GCS_REMOTE)."""

    hil: int
    gcs: int
    api: int
    api_remote: int
    gcs_remote: int = GCS_REMOTE

    @staticmethod
    def of(instance: int = 0) -> Ports:
        n = int(instance)
        return Ports(HIL_PORT + n, GCS_PORT + n, API_PORT + n, API_REMOTE + n)


MAIN_OFFBOARD, MAIN_STABILIZED, MAIN_AUTO, SUB_LOITER = 6, 7, 4, 3
FORCE_DISARM = 21196                 # PX4's force value for MAV_CMD_COMPONENT_ARM_DISARM param2
QUAT_UNIT_TOL = 1e-3                 # |‖q‖ - 1| accepted as unit (float32 senders normalise imperfectly)
STATUSTEXT_REPEAT_S = 1.0            # the same refusal text is repeated at most this often (it is always counted)
FW_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 255   # 0.1.0 official
INT32_MAX = 2**31 - 1                # MESSAGE_INTERVAL.interval_us is int32: a longer interval is refused
MSG_ID_MAX = 2**24 - 1               # MAVLink 2 message ids are 24 bits
N_ACTUATORS = 6                      # MAV_CMD_DO_SET_ACTUATOR's value slots (param1..param6)

#: COMMAND_ACK.result_param2 of a refused arming: why (the STATUSTEXT says it in words).
PREARM_TILT, PREARM_NO_PLANT, PREARM_NO_ATTITUDE, PREARM_JOINT, PREARM_CONTACT = 1, 2, 3, 4, 5
#: m: a rotor hub, link tip or payload this close to the ground (or below) touches it: no take-off from there.
CONTACT_TOL_M = 0.02

#: SYS_STATUS bits this vehicle has (MAV_SYS_STATUS_SENSOR): sensors from the plant, the control it runs.
SENSORS_HIL = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
               | mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_AHRS)
CONTROL_BITS = (mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION)
ALT_BIT = mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
MOTOR_BIT = mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
PREARM_BIT = mav.MAV_SYS_STATUS_PREARM_CHECK
SENSORS_PRESENT = SENSORS_HIL | CONTROL_BITS | ALT_BIT | MOTOR_BIT | PREARM_BIT
#: Every bit MAV_SYS_STATUS_SENSOR defines: one the vehicle does not have is reported as not in error (health 1),
#: which is what the bit means and what MAVProxy's fence module reads (health 0 there: "fence breach").
SENSORS_ALL = 0
for _bit in mav.enums["MAV_SYS_STATUS_SENSOR"]:
    if _bit & (_bit - 1) == 0:                     # the single bits (not the enum's end marker)
        SENSORS_ALL |= _bit

#: The bits of what the vehicle does not have that read as healthy (not in error): all but the battery's. The vehicle
#: has no battery (the thesis' model has none): its bit is clear in present, enabled and health, and SYS_STATUS
#: says "not sent" in its fields (voltage UINT16_MAX, current -1, remaining -1), as MAVLink defines.
ABSENT_OK = SENSORS_ALL & ~SENSORS_PRESENT & ~mav.MAV_SYS_STATUS_SENSOR_BATTERY

CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT)

ACCEPTED, DENIED, UNSUPPORTED, FAILED = (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED,
                                         mav.MAV_RESULT_UNSUPPORTED, mav.MAV_RESULT_FAILED)



def custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode layout: main mode << 16 | sub mode << 24."""
    return (int(main) << 16) | (int(sub) << 24)


def mode_of(custom: int) -> tuple[int, int]:
    """(main, sub) of a PX4-layout custom_mode."""
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF


def int_arg(v: float, lo: int, hi: int) -> int | None:
    """A command argument that must be a whole number in [lo, hi] (an index, selector or enum), or None if not.

    NaN, infinities, fractions and values out of range are all None: the caller refuses the command.
    """
    if not math.isfinite(v) or v != math.floor(v) or not lo <= v <= hi:
        return None
    return int(v)


def text_of(s: str | bytes) -> str:
    """A MAVLink char[] field as text (up to its first NUL)."""
    if isinstance(s, bytes):
        s = s.decode("ascii", "replace")
    return s.split("\x00", 1)[0]


def tilt_of(quat: np.ndarray) -> float:
    """Tilt of an attitude quaternion [w,x,y,z]: the angle of the body z axis from the vertical, rad (any frame
    pair with a vertical z axis: thesis FLU/NWU or FRD/NED)."""
    x, y = float(quat[1]), float(quat[2])
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))



@dataclass
class Out:
    """A message to send: to the link it came from (`reply`) or to every ground link (`all`)."""

    msg: mav.MAVLink_message
    to: str = "reply"
