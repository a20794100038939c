"""The HIL contract between plant and fcu: what crosses the wire, frames, units, rounding (spec/wire.md).

One function turns a plant state into what the fcu receives (`measure`), one turns the fcu's output into what
the plant applies (`encode_controls` / `decode_controls`). Both the lockstep MAVLink path and the in-process
path call exactly these, so they round the same way and fly the same trajectory to the bit.

Frames: the core uses the thesis' frames (world NWU, body x fwd / y left / z up); MAVLink uses NED / FRD. Both
pairs differ by a rotation of pi about x:

| quantity | thesis core | MAVLink |
|---|---|---|
| roll, pitch, yaw | (phi, theta, psi) | (phi, -theta, -psi) |
| body rates | (p, q, r) | (p, -q, -r) |
| world / body vectors | (x, y, z) | (x, -y, -z) |
| quaternion [w,x,y,z] | body -> world | [w, x, -y, -z] (FRD -> NED) |
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from plant import hilcodec
from plant.params import VALUES

OMEGA_MAX = VALUES["omega_max"]      # rad/s: controls[0:4] = omega_c / OMEGA_MAX
TAU_MAX = VALUES["tau_max"]          # N m:   controls[4:6] = tau_c / TAU_MAX
HOME_LAT_DEG = 37.4597               # the thesis' campus
HOME_LON_DEG = 126.9519
HOME_ALT_M = 0.0
EARTH_RADIUS_M = 6_378_137.0
N_CONTROLS = 16
GRIPPER_CHANNEL = 6
INT16_MAX = 32767


# --- frame conversions (the only place they are written) ----------------------------------------------------

def vec_to_mav(v: np.ndarray) -> np.ndarray:
    """A world NWU or body FLU vector (or body rates) to NED / FRD: (x, -y, -z)."""
    return np.array([v[0], -v[1], -v[2]])


vec_from_mav = vec_to_mav          # the conversion is its own inverse


def quat_to_mav(qt: np.ndarray) -> np.ndarray:
    """Thesis attitude quaternion (FLU body -> NWU world) to MAVLink's (FRD body -> NED world)."""
    return np.array([qt[0], qt[1], -qt[2], -qt[3]])


quat_from_mav = quat_to_mav


def euler_to_mav(e: np.ndarray) -> np.ndarray:
    """Thesis (phi, theta, psi) to MAVLink roll, pitch, yaw: (phi, -theta, -psi)."""
    return np.array([e[0], -e[1], -e[2]])


euler_from_mav = euler_to_mav


def geodetic_from_world(p_W: np.ndarray) -> tuple[int, int, int]:
    """lat, lon (degE7) and altitude (mm) of a world NWU position by a flat-earth projection about home."""
    north, east, up = float(p_W[0]), -float(p_W[1]), float(p_W[2])
    lat = HOME_LAT_DEG + math.degrees(north / EARTH_RADIUS_M)
    lon = HOME_LON_DEG + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))))
    return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round((HOME_ALT_M + up) * 1000.0))


def world_from_geodetic(lat_e7: int, lon_e7: int, alt_mm: int) -> np.ndarray:
    """Inverse of `geodetic_from_world` (world NWU position, m)."""
    north = math.radians(lat_e7 * 1e-7 - HOME_LAT_DEG) * EARTH_RADIUS_M
    east = math.radians(lon_e7 * 1e-7 - HOME_LON_DEG) * EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))
    return np.array([north, -east, alt_mm * 1e-3 - HOME_ALT_M])


def _cm_s(v: float) -> tuple[int, bool]:
    c = int(round(v * 100.0))
    if c > INT16_MAX:
        return INT16_MAX, True
    if c < -INT16_MAX:
        return -INT16_MAX, True
    return c, False


# --- plant -> fcu -------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Measurement:
    """What the fcu receives for step t_us, exactly as it is on the wire (MAVLink frames and types)."""

    time_us: int
    quat: np.ndarray       # float32 [w,x,y,z], FRD -> NED (HIL_STATE_QUATERNION.attitude_quaternion)
    rates: np.ndarray      # float32 [p, q, r], rad/s, FRD (HIL_STATE_QUATERNION roll/pitch/yawspeed)
    gyro: np.ndarray       # float32 rad/s, FRD (HIL_SENSOR x/y/zgyro)
    accel: np.ndarray      # float32 specific force, m/s^2, FRD (HIL_SENSOR x/y/zacc)
    lat: int               # degE7
    lon: int               # degE7
    alt: int               # mm
    vel: np.ndarray        # int16 [vx, vy, vz], cm/s, NED (saturating)
    arm: np.ndarray        # float32 [q1, q2, q1_dot, q2_dot, tau1, tau2] (DEBUG_FLOAT_ARRAY "ARM")
    vel_saturated: int     # how many velocity components saturated int16

    def core(self) -> CoreMeasurement:
        """The measurement in the thesis' frames, float64, as the control core takes it."""
        n = self.arm.size // 3
        arm = self.arm.astype(np.float64)
        qt = quat_from_mav(self.quat.astype(np.float64))
        return CoreMeasurement(
            t=self.time_us * 1e-6,
            quat=qt,
            w_B=vec_from_mav(self.rates.astype(np.float64)),
            q=arm[:n], q_dot=arm[n:2 * n], tau=arm[2 * n:3 * n],
            p_W=world_from_geodetic(self.lat, self.lon, self.alt),
            v_W=vec_from_mav(self.vel.astype(np.float64) * 0.01),
        )


@dataclass(frozen=True)
class CoreMeasurement:
    """A measurement in the thesis' frames (float64 values of the wire's numbers)."""

    t: float               # s
    quat: np.ndarray       # [w,x,y,z] body -> world NWU
    w_B: np.ndarray        # rad/s, body
    q: np.ndarray          # rad
    q_dot: np.ndarray      # rad/s
    tau: np.ndarray        # N m, delivered joint torques
    p_W: np.ndarray        # m, world NWU
    v_W: np.ndarray        # m/s, world NWU


def measure(x: np.ndarray, time_us: int, n_links: int, accel_B: np.ndarray | None = None) -> Measurement:
    """What the plant sends for state x at time_us: the one rounding of the contract (float32, int16 cm/s).

    accel_B: specific force in body FLU coordinates (m/s^2); zeros if not given.
    """
    from plant.state import Layout  # local: plant.state imports the kernels

    lay = Layout(n_links)
    qt = x[lay.quat]
    w = x[lay.w_B]
    v = vec_to_mav(x[lay.v_W])
    vel = np.zeros(3, dtype=np.int16)
    sat = 0
    for i in range(3):
        c, s = _cm_s(float(v[i]))
        vel[i] = c
        sat += s
    lat, lon, alt = geodetic_from_world(x[lay.p_W])
    rates = vec_to_mav(w).astype(np.float32)
    acc = np.zeros(3) if accel_B is None else vec_to_mav(accel_B)
    arm = np.concatenate([x[lay.q], x[lay.q_dot], x[lay.tau]]).astype(np.float32)
    return Measurement(time_us=int(time_us), quat=quat_to_mav(qt).astype(np.float32), rates=rates, gyro=rates,
                       accel=acc.astype(np.float32), lat=lat, lon=lon, alt=alt, vel=vel, arm=arm,
                       vel_saturated=sat)


# --- fcu -> plant -------------------------------------------------------------------------------------------

def encode_controls(omega_c: np.ndarray, tau_c: np.ndarray, gripper: bool) -> np.ndarray:
    """HIL_ACTUATOR_CONTROLS.controls (float32[16]): omega_c/OMEGA_MAX, tau_c/TAU_MAX, gripper."""
    c = np.zeros(N_CONTROLS, dtype=np.float32)
    c[0:4] = np.clip(np.asarray(omega_c, dtype=float) / OMEGA_MAX, 0.0, 1.0)
    n = len(tau_c)
    c[4:4 + n] = np.clip(np.asarray(tau_c, dtype=float) / TAU_MAX, -1.0, 1.0)
    c[GRIPPER_CHANNEL] = 1.0 if gripper else 0.0
    return c


def decode_controls(controls: np.ndarray, n_links: int = 2) -> tuple[np.ndarray, np.ndarray, bool]:
    """What the plant applies: (omega_c rad/s, tau_c N m, gripper held) from float32 controls."""
    c = np.asarray(controls, dtype=np.float32).astype(np.float64)
    return c[0:4] * OMEGA_MAX, c[4:4 + n_links] * TAU_MAX, bool(c[GRIPPER_CHANNEL] >= 0.5)


# --- ids and the MAVLink encoding of the lockstep messages --------------------------------------------------

COMP_FCU = 1                       # MAV_COMP_ID_AUTOPILOT1
COMP_PLANT = 25                    # MAV_COMP_ID_USER1
GCS_SYSTEM, GCS_COMPONENT = 255, 190
ARM_NAME = "ARM"                   # DEBUG_FLOAT_ARRAY.name
ARM_ARRAY_ID = 1                   # DEBUG_FLOAT_ARRAY.array_id
LOCKSTEP_FLAG = 1                  # HIL_ACTUATOR_CONTROLS.flags bit 0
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


def system_id(instance: int = 0) -> int:
    """The vehicle's MAVLink system id for `--instance N` (fcu and plant share it): 1 + N."""
    return 1 + int(instance)


def mav_link(system: int, component: int) -> mavlink2.MAVLink:
    """A MAVLink 2 encoder/parser with no file behind it (the shells own the sockets)."""
    mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
    mav.robust_parsing = True
    return mav


def pack(mav: mavlink2.MAVLink, msg: mavlink2.MAVLink_message) -> bytes:
    """One frame's bytes; advances the link's sequence number (pack() alone does not)."""
    b = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return b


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
    sensor = hilcodec.pack(mav, _ID_SENSOR, (t, a[0], a[1], a[2], g[0], g[1], g[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                             0.0, SENSOR_FIELDS, 0))
    state = hilcodec.pack(mav, _ID_STATE, (t, q[0], q[1], q[2], q[3], r[0], r[1], r[2], m.lat, m.lon, m.alt,
                                           int(m.vel[0]), int(m.vel[1]), int(m.vel[2]), 0, 0,
                                           acc_mg[0], acc_mg[1], acc_mg[2]))
    arm = hilcodec.pack(mav, _ID_ARM, (t, ARM_ARRAY_ID, _ARM_NAME, *data, *_ZEROS58[len(data):]))
    return sensor + state + arm


def decode_measurement(sensor: object, state: object, arm: object, n_links: int) -> Measurement:
    """The Measurement carried by the three frames of one step (inverse of `encode_measurement`).

    Raises ValueError when the frames disagree on time_usec or the ARM array is not ours.
    """
    t = int(sensor.time_usec)
    if state.time_usec != t or arm.time_usec != t:
        raise ValueError(f"frames of different steps: {t}, {state.time_usec}, {arm.time_usec}")
    if arm.array_id != ARM_ARRAY_ID:
        raise ValueError(f"DEBUG_FLOAT_ARRAY array_id {arm.array_id}, expected {ARM_ARRAY_ID}")
    vel = np.array([state.vx, state.vy, state.vz], dtype=np.int16)
    sat = int(np.count_nonzero(np.abs(vel.astype(np.int32)) == INT16_MAX))
    return Measurement(
        time_us=t,
        quat=np.array(state.attitude_quaternion, dtype=np.float32),
        rates=np.array([state.rollspeed, state.pitchspeed, state.yawspeed], dtype=np.float32),
        gyro=np.array([sensor.xgyro, sensor.ygyro, sensor.zgyro], dtype=np.float32),
        accel=np.array([sensor.xacc, sensor.yacc, sensor.zacc], dtype=np.float32),
        lat=int(state.lat), lon=int(state.lon), alt=int(state.alt), vel=vel,
        arm=np.array(arm.data[:3 * n_links], dtype=np.float32),
        vel_saturated=sat)


def same_measurement(a: Measurement, b: Measurement) -> bool:
    """Whether two measurements carry the same numbers, bit for bit."""
    arrays = ("quat", "rates", "gyro", "accel", "vel", "arm")
    return (a.time_us == b.time_us and (a.lat, a.lon, a.alt) == (b.lat, b.lon, b.alt)
            and all(getattr(a, f).dtype == getattr(b, f).dtype
                    and getattr(a, f).tobytes() == getattr(b, f).tobytes() for f in arrays))


def encode_controls_msg(mav: mavlink2.MAVLink, time_us: int, controls: np.ndarray, armed: bool) -> bytes:
    """HIL_ACTUATOR_CONTROLS for step time_us: lockstep flag set, the armed flag in `mode`."""
    return hilcodec.pack(mav, _ID_CONTROLS, (int(time_us), LOCKSTEP_FLAG, *np.asarray(controls, np.float32).tolist(),
                                             MODE_ARMED if armed else 0))


def decode_controls_msg(msg: object) -> tuple[int, np.ndarray, bool]:
    """(time_us, controls float32[16], armed) of a HIL_ACTUATOR_CONTROLS message."""
    return int(msg.time_usec), np.array(msg.controls, dtype=np.float32), bool(msg.mode & MODE_ARMED)
