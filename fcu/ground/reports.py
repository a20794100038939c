"""The messages the vehicle reports: each stream's content, SYS_STATUS, AUTOPILOT_VERSION, HOME_POSITION.

They read the vehicle's state (`fcu.ground.state`) and one step's telemetry (`fcu.ground.streams.Telemetry`) and
change neither. Frame conversions are the HIL contract's (`plant.hil.contract`).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import (
    ABSENT_OK,
    ALT_BIT,
    CAPABILITIES,
    CONTROL_BITS,
    FW_VERSION,
    MASK_IGNORE_RATES,
    MASK_IGNORE_THRUST,
    MOTOR_BIT,
    PREARM_BIT,
    SENSORS_HIL,
    SENSORS_PRESENT,
)
from fcu.ground.state import VehicleState
from fcu.ground.streams import Telemetry
from plant.frames import quat_from_euler
from plant.hil import contract as hil


def message(mid: int, tel: Telemetry, g: VehicleState) -> list[mav.MAVLink_message]:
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
        return [sys_status(g, tel)]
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


def heartbeat(g: VehicleState) -> mav.MAVLink_message:
    """HEARTBEAT: quadrotor, autopilot GENERIC, PX4-layout custom_mode."""
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if g.armed else 0)
    status = (mav.MAV_STATE_FLIGHT_TERMINATION if g.terminated else mav.MAV_STATE_CRITICAL if g.hil_lost
              else mav.MAV_STATE_ACTIVE if g.armed else mav.MAV_STATE_STANDBY)
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC, base, g.custom_mode(),
                                         status, 3)


def sys_status(g: VehicleState, tel: Telemetry) -> mav.MAVLink_message:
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
