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
from typing import NamedTuple

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from plant import hilcodec, kernels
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
_ZERO3_F32 = np.zeros(3, dtype=np.float32)
_ZERO3_F32.setflags(write=False)
COS_HOME_LAT = math.cos(math.radians(HOME_LAT_DEG))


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
    east = math.radians(lon_e7 * 1e-7 - HOME_LON_DEG) * EARTH_RADIUS_M * COS_HOME_LAT
    return np.array([north, -east, alt_mm * 1e-3 - HOME_ALT_M])


def _cm_s(v: float) -> tuple[int, bool]:
    c = int(round(v * 100.0))
    if c > INT16_MAX:
        return INT16_MAX, True
    if c < -INT16_MAX:
        return -INT16_MAX, True
    return c, False


# --- plant -> fcu -------------------------------------------------------------------------------------------

class Measurement(NamedTuple):
    """What the fcu receives for step t_us, exactly as it is on the wire (MAVLink frames and types).

    Immutable (a NamedTuple: built twice per 2.5 ms step, ~5x cheaper than a frozen dataclass).
    """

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
        return CoreMeasurement(
            t=self.time_us * 1e-6,
            quat=quat_from_mav(self.quat.astype(np.float64)),
            w_B=vec_from_mav(self.rates.astype(np.float64)),
            q=arm[:n], q_dot=arm[n:2 * n], tau=arm[2 * n:3 * n],
            p_W=world_from_geodetic(self.lat, self.lon, self.alt),
            v_W=vec_from_mav(self.vel.astype(np.float64) * 0.01),
        )


    def core_vector(self) -> np.ndarray:
        """`core()` packed as the control kernel reads it: [quat, w_B, p_W, v_W, q, q_dot, tau], float64.

        The same numbers as `core()` to the bit (the same float operations on the same wire values), without
        the intermediate arrays: the lockstep fcu and the in-process path both feed the controller this.
        """
        q = self.quat.tolist()
        r = self.rates.tolist()
        v = self.vel.tolist()
        north = math.radians(self.lat * 1e-7 - HOME_LAT_DEG) * EARTH_RADIUS_M
        east = math.radians(self.lon * 1e-7 - HOME_LON_DEG) * EARTH_RADIUS_M * COS_HOME_LAT
        return np.array([q[0], q[1], -q[2], -q[3], r[0], -r[1], -r[2], north, -east,
                         self.alt * 1e-3 - HOME_ALT_M, v[0] * 0.01, -(v[1] * 0.01), -(v[2] * 0.01),
                         *self.arm.tolist()])


class CoreMeasurement(NamedTuple):
    """A measurement in the thesis' frames (float64 values of the wire's numbers)."""

    t: float               # s
    quat: np.ndarray       # [w,x,y,z] body -> world NWU
    w_B: np.ndarray        # rad/s, body
    q: np.ndarray          # rad
    q_dot: np.ndarray      # rad/s
    tau: np.ndarray        # N m, delivered joint torques
    p_W: np.ndarray        # m, world NWU
    v_W: np.ndarray        # m/s, world NWU


_ARM_INDEX: dict[int, np.ndarray] = {}


def _arm_index(n: int) -> np.ndarray:
    """Indices of [q, q_dot, tau] in the state vector (the layout of plant.kernels)."""
    idx = _ARM_INDEX.get(n)
    if idx is None:
        a = kernels.ARM0
        idx = np.r_[a:a + 2 * n, a + 2 * n + 4:a + 3 * n + 4]
        _ARM_INDEX[n] = idx
    return idx


def measure(x: np.ndarray, time_us: int, n_links: int, accel_B: np.ndarray | None = None) -> Measurement:
    """What the plant sends for state x at time_us: the one rounding of the contract (float32, int16 cm/s).

    accel_B: specific force in body FLU coordinates (m/s^2); zeros if not given.
    """
    v = vec_to_mav(x[kernels.V_W:kernels.V_W + 3]).tolist()
    c0, s0 = _cm_s(v[0])
    c1, s1 = _cm_s(v[1])
    c2, s2 = _cm_s(v[2])
    lat, lon, alt = geodetic_from_world(x[kernels.P_W:kernels.P_W + 3])
    rates = vec_to_mav(x[kernels.W_B:kernels.W_B + 3]).astype(np.float32)
    acc = _ZERO3_F32 if accel_B is None else vec_to_mav(accel_B).astype(np.float32)
    return Measurement(int(time_us), quat_to_mav(x[kernels.QUAT:kernels.QUAT + 4]).astype(np.float32), rates, rates,
                       acc, lat, lon, alt, np.array((c0, c1, c2), dtype=np.int16),
                       x[_arm_index(n_links)].astype(np.float32), s0 + s1 + s2)


# --- fcu -> plant -------------------------------------------------------------------------------------------

def encode_controls(omega_c: np.ndarray, tau_c: np.ndarray, gripper: bool) -> np.ndarray:
    """HIL_ACTUATOR_CONTROLS.controls (float32[16]): omega_c/OMEGA_MAX, tau_c/TAU_MAX, gripper.

    Clipped to [0, 1] and [-1, 1]; a NaN passes through (the plant refuses it). Python floats, not numpy
    ufuncs: six numbers, a third of the call cost.
    """
    c = [0.0] * N_CONTROLS
    for i, v in enumerate(_floats(omega_c)):
        v /= OMEGA_MAX
        c[i] = 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)
    for i, v in enumerate(_floats(tau_c)):
        v /= TAU_MAX
        c[4 + i] = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
    c[GRIPPER_CHANNEL] = 1.0 if gripper else 0.0
    return np.array(c, dtype=np.float32)


def _floats(a: np.ndarray) -> list[float]:
    return a.tolist() if isinstance(a, np.ndarray) else [float(v) for v in a]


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


def encode_controls_msg(mav: mavlink2.MAVLink, time_us: int, controls: np.ndarray, armed: bool) -> bytes:
    """HIL_ACTUATOR_CONTROLS for step time_us: lockstep flag set, the armed flag in `mode`."""
    return hilcodec.pack(mav, _ID_CONTROLS, (int(time_us), LOCKSTEP_FLAG, *np.asarray(controls, np.float32).tolist(),
                                             MODE_ARMED if armed else 0))


def decode_controls_msg(msg: object) -> tuple[int, np.ndarray, bool]:
    """(time_us, controls float32[16], armed) of a HIL_ACTUATOR_CONTROLS message."""
    return int(msg.time_usec), np.array(msg.controls, dtype=np.float32), bool(msg.mode & MODE_ARMED)
