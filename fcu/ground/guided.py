"""Guided flight as ground tools ask for it: PX4's modes, take-off, reposition, offboard and stick messages decoded.

Pure functions from MAVLink messages to the flight modes' terms (`fcu.navigator`): a mode, a world target (the
thesis' NWU frame, metres from the world origin), a setpoint or stick vector, or a refusal with its reason in
one line. What PX4, MAVSDK and QGroundControl send is in docs/spec/modes.md: MAVSDK's all-NaN take-off takes
MIS_TAKEOFF_ALT, QGroundControl's has p1 = -1 and p7 = the AMSL altitude; QGroundControl's Pause is a
DO_REPOSITION with p1 = -1, CHANGE_MODE and NaN elsewhere; MAVSDK's goto_location a COMMAND_INT DO_REPOSITION in
GLOBAL_INT with x, y in degE7 and z AMSL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu import navigator as nav
from plant.hil.contract import HOME_ALT_M, HOME_LAT_DEG, HOME_LON_DEG, vec_from_mav, world_from_geodetic

#: PX4's main and sub modes (`px4_custom_mode.h`).
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED = 1, 2, 3, 4, 5, 6, 7
SUB_READY, SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_RTL, SUB_LAND = 1, 2, 3, 4, 5, 6

#: (main, sub) -> the navigator's mode, for the modes this vehicle flies.
PX4_MODES: dict[tuple[int, int], int] = {
    (MAIN_STABILIZED, 0): nav.NAV_STAB, (MAIN_ALTCTL, 0): nav.NAV_ALTCTL, (MAIN_POSCTL, 0): nav.NAV_POSCTL,
    (MAIN_OFFBOARD, 0): nav.NAV_OFFBOARD, (MAIN_AUTO, SUB_TAKEOFF): nav.NAV_TAKEOFF,
    (MAIN_AUTO, SUB_LOITER): nav.NAV_LOITER, (MAIN_AUTO, SUB_RTL): nav.NAV_RTL, (MAIN_AUTO, SUB_LAND): nav.NAV_LAND,
}
#: the navigator's mode -> (main, sub) for HEARTBEAT.custom_mode
PX4_OF_NAV: dict[int, tuple[int, int]] = {v: k for k, v in PX4_MODES.items()}

#: The names `gcs mode` takes (case-insensitive) and PX4's own names, -> (main, sub).
MODE_NAMES: dict[str, tuple[int, int]] = {
    "stabilized": (MAIN_STABILIZED, 0), "altitude": (MAIN_ALTCTL, 0), "altctl": (MAIN_ALTCTL, 0),
    "position": (MAIN_POSCTL, 0), "posctl": (MAIN_POSCTL, 0), "offboard": (MAIN_OFFBOARD, 0),
    "takeoff": (MAIN_AUTO, SUB_TAKEOFF), "auto.takeoff": (MAIN_AUTO, SUB_TAKEOFF),
    "hold": (MAIN_AUTO, SUB_LOITER), "loiter": (MAIN_AUTO, SUB_LOITER), "auto.loiter": (MAIN_AUTO, SUB_LOITER),
    "rtl": (MAIN_AUTO, SUB_RTL), "auto.rtl": (MAIN_AUTO, SUB_RTL), "return": (MAIN_AUTO, SUB_RTL),
    "land": (MAIN_AUTO, SUB_LAND), "auto.land": (MAIN_AUTO, SUB_LAND),
    "mission": (MAIN_AUTO, SUB_MISSION), "auto.mission": (MAIN_AUTO, SUB_MISSION),
}

#: SET_POSITION_TARGET_*.type_mask bits (POSITION_TARGET_TYPEMASK).
TM_X, TM_Y, TM_Z, TM_VX, TM_VY, TM_VZ, TM_AX, TM_AY, TM_AZ = (1 << i for i in range(9))
TM_FORCE, TM_YAW, TM_YAW_RATE = 1 << 9, 1 << 10, 1 << 11
TM_POS, TM_VEL, TM_ACC = TM_X | TM_Y | TM_Z, TM_VX | TM_VY | TM_VZ, TM_AX | TM_AY | TM_AZ

REPOSITION_CHANGE_MODE = 1           # MAV_DO_REPOSITION_FLAGS_CHANGE_MODE


@dataclass(frozen=True)
class Refusal:
    """A command this vehicle will not fly: the MAV_RESULT and one line saying why."""

    result: int
    reason: str


@dataclass(frozen=True)
class Target:
    """A world point to fly to (NWU, m) and the heading there (rad, NWU: counter-clockwise from north; NaN: keep)."""

    p: np.ndarray
    yaw: float
    change_mode: bool = True


@dataclass(frozen=True)
class Setpoint:
    """An offboard setpoint (world NWU; NaN where the sender ignores a field) and its yaw rate (rad/s, NWU)."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    yaw: float
    yaw_rate: float


def mode_name(main: int, sub: int) -> str:
    """PX4's name of a main/sub mode, e.g. 'AUTO.LOITER', or 'custom 0x...' for one PX4 does not have."""
    for nav_mode, (m, s) in PX4_OF_NAV.items():
        if (m, s) == (main, sub):
            return nav.NAV_NAMES[nav_mode]
    if (main, sub) == (MAIN_AUTO, SUB_MISSION):
        return "AUTO.MISSION"
    return f"custom 0x{(main << 16) | (sub << 24):08x}"


def yaw_from_mav(yaw_ned: float) -> float:
    """A MAVLink yaw (rad, clockwise from north, NED) as the thesis' (counter-clockwise, NWU); NaN stays NaN."""
    return -yaw_ned if math.isfinite(yaw_ned) else math.nan


def takeoff_altitude(p1: float, p7: float, default_alt: float, home_z: float) -> float | Refusal:
    """The take-off altitude above home (m) of a MAV_CMD_NAV_TAKEOFF: p7 is an AMSL altitude (QGroundControl: p1 =
    -1 and p7 = requested + current AMSL), NaN (MAVSDK: every parameter NaN) takes MIS_TAKEOFF_ALT."""
    if not math.isfinite(p7):
        return default_alt
    rel = p7 - (HOME_ALT_M + home_z)
    if not 0.5 <= rel <= 1000.0:
        return Refusal(mav.MAV_RESULT_DENIED,
                       f"takeoff refused: altitude {p7:.1f} m AMSL is {rel:.1f} m above home (0.5..1000 m)")
    return rel


def reposition(cmd_int: bool, frame: int, params: tuple[float, ...], x: float, y: float, z: float,
               here: np.ndarray, home_z: float, goto_max: float) -> Target | Refusal:
    """The target of a MAV_CMD_DO_REPOSITION (COMMAND_INT: x, y in degE7, frame GLOBAL(_INT) with z AMSL or
    GLOBAL_RELATIVE_ALT(_INT) with z above home; COMMAND_LONG: p5, p6 in degrees, p7 AMSL). NaN coordinates keep
    the current position (QGroundControl's Pause: every one NaN); yaw is p4 (NaN: keep). Refused: coordinates out
    of range, and a target farther than NAV_GOTO_MAX."""
    p4 = params[3] if len(params) > 3 else math.nan
    flags = params[1] if len(params) > 1 and math.isfinite(params[1]) else 0.0
    if cmd_int:
        lat = x * 1e-7 if x not in (0, 0x7FFFFFFF) else math.nan
        lon = y * 1e-7 if y not in (0, 0x7FFFFFFF) else math.nan
    else:
        lat, lon = x, y
    rel_frames = (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    if frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT) + rel_frames:
        return Refusal(mav.MAV_RESULT_UNSUPPORTED, f"reposition refused: frame {frame} (use GLOBAL or "
                                                   "GLOBAL_RELATIVE_ALT)")
    if math.isfinite(lat) != math.isfinite(lon):
        return Refusal(mav.MAV_RESULT_DENIED, "reposition refused: latitude and longitude must both be given")
    if math.isfinite(lat) and not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        return Refusal(mav.MAV_RESULT_DENIED, f"reposition refused: lat {lat} lon {lon} out of range")
    p = np.array(here, dtype=float)
    if math.isfinite(lat):
        w = world_from_geodetic(int(round(lat * 1e7)), int(round(lon * 1e7)), 0)
        p[0], p[1] = w[0], w[1]
    if math.isfinite(z):
        p[2] = z + home_z if frame in rel_frames else z - HOME_ALT_M
    dist = float(np.linalg.norm(p - here))
    if not dist <= goto_max:
        return Refusal(mav.MAV_RESULT_DENIED,
                       f"reposition refused: {dist:.0f} m away, beyond NAV_GOTO_MAX {goto_max:.0f} m")
    return Target(p, yaw_from_mav(p4), bool(int(flags) & REPOSITION_CHANGE_MODE))


#: type_masks of SET_POSITION_TARGET_* this vehicle flies: any of position, velocity, acceleration, each whole,
#: with yaw or yaw rate (MAVSDK's position 0x9F8, velocity 0x9C7, position + velocity 0x9C0, acceleration 0x83F).
def setpoint(type_mask: int, p_ned: tuple[float, float, float], v_ned: tuple[float, float, float],
             a_ned: tuple[float, float, float], yaw: float, yaw_rate: float) -> Setpoint | Refusal:
    """An offboard setpoint from SET_POSITION_TARGET_LOCAL_NED's fields (NED, yaw clockwise), in the thesis' NWU.
    Refused: a force setpoint, a vector given in part (x without y, ...), or nothing at all."""
    m = int(type_mask)
    if m & TM_FORCE:
        return Refusal(mav.MAV_RESULT_UNSUPPORTED, f"setpoint type_mask 0x{m:03X}: force setpoints not supported")
    groups = []
    for bits, vec in ((TM_POS, p_ned), (TM_VEL, v_ned), (TM_ACC, a_ned)):
        used = ~m & bits
        if used not in (0, bits):
            return Refusal(mav.MAV_RESULT_UNSUPPORTED,
                           f"setpoint type_mask 0x{m:03X}: x, y and z of a vector must be used together")
        groups.append(vec_from_mav(np.array(vec, float)) if used else np.full(3, math.nan))
    if all(not np.isfinite(g).any() for g in groups):
        return Refusal(mav.MAV_RESULT_UNSUPPORTED, f"setpoint type_mask 0x{m:03X}: no position, velocity or "
                                                   "acceleration in it")
    for g in groups:
        if np.isnan(g).any() and np.isfinite(g).any():
            return Refusal(mav.MAV_RESULT_DENIED, f"setpoint type_mask 0x{m:03X}: a used field is NaN")
    y = yaw_from_mav(yaw) if not m & TM_YAW else math.nan
    yr = -yaw_rate if not m & TM_YAW_RATE and math.isfinite(yaw_rate) else math.nan
    return Setpoint(groups[0], groups[1], groups[2], y, yr)


def sticks(x: int, y: int, z: int, r: int) -> np.ndarray:
    """MANUAL_CONTROL's axes as the navigator's sticks: x forward and y right in [-1, 1] (from +-1000), z the
    throttle in [0, 1] (PX4 reads z 0..1000; QGroundControl's virtual joystick centres it at 500), r yaw right in
    [-1, 1]. INT16_MAX marks an axis not sent (NaN)."""
    def axis(v: int, lo: float, scale: float) -> float:
        if v == 0x7FFF:
            return math.nan
        return min(1.0, max(lo, v / scale))
    return np.array([axis(x, -1.0, 1000.0), axis(y, -1.0, 1000.0), axis(z, 0.0, 1000.0), axis(r, -1.0, 1000.0)])


def landed_state(armed: bool, landed: bool, nav_mode: int) -> int:
    """MAV_LANDED_STATE for EXTENDED_SYS_STATE: on the ground, in the air, taking off or landing (MAVSDK's
    `in_air` is true for the last three)."""
    if landed or not armed:
        return mav.MAV_LANDED_STATE_ON_GROUND
    if nav_mode == nav.NAV_TAKEOFF:
        return mav.MAV_LANDED_STATE_TAKEOFF
    if nav_mode == nav.NAV_LAND:
        return mav.MAV_LANDED_STATE_LANDING
    return mav.MAV_LANDED_STATE_IN_AIR


HOME_GEODETIC = (HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)
