"""The HIL contract between plant and fcu: ids, ports, frames, units, rounding (docs/spec/wire.md); no I/O.

One function turns a plant state into what the fcu receives (`measure`), one turns that into the core's vector
(`core_vector`), one turns the fcu's output into what crosses back (`encode_controls`) and one into what the plant
applies (`decode_controls`). Each is written once, compiled: the kernels call them on the lockstep's critical path
and Python calls the same functions, so every path rounds the same way and flies the same trajectory to the bit.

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
from numba import njit

from plant.hil.ids import (  # noqa: F401  (re-exported: the contract's ids and ports)
    COMP_FCU,
    COMP_PLANT,
    GCS_COMPONENT,
    GCS_SYSTEM,
    HIL_PORT,
    system_id,
)
from plant.layout import PER_JOINT, VectorLayout, field
from plant.params import VALUES
from plant.state import STATE, X

OMEGA_MAX = VALUES["omega_max"]      # rad/s: controls[0:4] = omega_c / OMEGA_MAX
TAU_MAX = VALUES["tau_max"]          # N m:   controls[4:6] = tau_c / TAU_MAX
HOME_LAT_DEG = 37.4597               # the thesis' campus
HOME_LON_DEG = 126.9519
HOME_ALT_M = 0.0
EARTH_RADIUS_M = 6_378_137.0
N_CONTROLS = 16
GRIPPER_CHANNEL = 6
INT16_MAX = 32767
COS_HOME_LAT = math.cos(math.radians(HOME_LAT_DEG))

#: The measurement in the thesis' frames, float64, as the control core reads it (`core_vector`).
MEAS = VectorLayout("M", (
    field("quat", 4), field("w_B", 3), field("p_W", 3), field("v_W", 3),
    field("q", PER_JOINT), field("q_dot", PER_JOINT), field("tau", PER_JOINT),
))
M = MEAS.enum("M")


# --- frame conversions (the only place they are written) ----------------------------------------------------

#: NED/FRD from NWU/FLU, componentwise: vectors, body rates and Euler angles (x, -y, -z), quaternions
#: [w, x, -y, -z]. Each is its own inverse; multiplying by -1.0 is an exact negation, so every path that uses these
#: (the kernels' loops, the numpy functions below) gives the same bits.
NED_VEC = np.array([1.0, -1.0, -1.0])
NED_QUAT = np.array([1.0, 1.0, -1.0, -1.0])
NED_VEC.setflags(write=False)
NED_QUAT.setflags(write=False)


def vec_to_mav(v: np.ndarray) -> np.ndarray:
    """World NWU / body FLU vectors (or body rates), the last axis of v, to NED / FRD: (x, -y, -z)."""
    return np.asarray(v, dtype=float) * NED_VEC


vec_from_mav = vec_to_mav          # the conversion is its own inverse


def quat_to_mav(qt: np.ndarray) -> np.ndarray:
    """Thesis attitude quaternions (FLU body -> NWU world), the last axis, to MAVLink's (FRD -> NED)."""
    return np.asarray(qt, dtype=float) * NED_QUAT


quat_from_mav = quat_to_mav


def euler_to_mav(e: np.ndarray) -> np.ndarray:
    """Thesis (phi, theta, psi), the last axis, to MAVLink roll, pitch, yaw: (phi, -theta, -psi)."""
    return np.asarray(e, dtype=float) * NED_VEC


euler_from_mav = euler_to_mav


@njit(cache=True)
def geodetic_from_world(p_W: np.ndarray) -> tuple[int, int, int]:
    """lat, lon (degE7) and altitude (mm) of a world NWU position by a flat-earth projection about home."""
    north, east, up = p_W[0], -p_W[1], p_W[2]
    lat = HOME_LAT_DEG + math.degrees(north / EARTH_RADIUS_M)
    lon = HOME_LON_DEG + math.degrees(east / (EARTH_RADIUS_M * COS_HOME_LAT))
    return round(lat * 1e7), round(lon * 1e7), round((HOME_ALT_M + up) * 1000.0)


@njit(cache=True)
def world_from_geodetic(lat_e7: int, lon_e7: int, alt_mm: int) -> np.ndarray:
    """Inverse of `geodetic_from_world` (world NWU position, m)."""
    north = math.radians(lat_e7 * 1e-7 - HOME_LAT_DEG) * EARTH_RADIUS_M
    east = math.radians(lon_e7 * 1e-7 - HOME_LON_DEG) * EARTH_RADIUS_M * COS_HOME_LAT
    return np.array([north, -east, alt_mm * 1e-3 - HOME_ALT_M])


@njit(cache=True)
def cm_s(v: float) -> tuple[int, int]:
    """A speed (m/s) as int16 cm/s, saturating: (value, 1 if it saturated)."""
    c = round(v * 100.0)
    if c > INT16_MAX:
        return INT16_MAX, 1
    if c < -INT16_MAX:
        return -INT16_MAX, 1
    return c, 0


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

    def core_vector(self) -> np.ndarray:
        """The measurement in the thesis' frames, float64, as the control kernel reads it (`MEAS`)."""
        out = np.empty(MEAS.size(self.arm.size // 3))
        core_vector(self.quat, self.rates, self.lat, self.lon, self.alt, self.vel, self.arm, out)
        return out


@njit(cache=True)
def core_vector(quat32: np.ndarray, rates32: np.ndarray, lat: int, lon: int, alt: int, vel16: np.ndarray,
                arm32: np.ndarray, out: np.ndarray) -> None:
    """The wire's numbers (float32 quaternion FRD->NED and rates FRD, degE7, mm, int16 cm/s NED, float32 arm) in
    the thesis' frames, float64, into out (`MEAS`): what the fcu's control kernel reads."""
    for i in range(4):
        out[M.QUAT + i] = np.float64(quat32[i]) * NED_QUAT[i]
    for i in range(3):
        out[M.W_B + i] = np.float64(rates32[i]) * NED_VEC[i]
    p = world_from_geodetic(lat, lon, alt)
    for i in range(3):
        out[M.P_W + i] = p[i]
        out[M.V_W + i] = (np.float64(vel16[i]) * 0.01) * NED_VEC[i]
    for i in range(arm32.shape[0]):
        out[M.Q + i] = np.float64(arm32[i])


@njit(cache=True)
def measure_into(x: np.ndarray, n: int, accel_B: np.ndarray, quat32: np.ndarray, rates32: np.ndarray,
                 acc32: np.ndarray, geo: np.ndarray, vel16: np.ndarray, arm32: np.ndarray) -> int:
    """What the plant sends for state x (`plant.state.X`): the contract's one rounding (float32, int16 cm/s,
    degE7 / mm), into the wire arrays; returns how many velocity components saturated int16."""
    for i in range(4):
        quat32[i] = np.float32(x[X.QUAT + i] * NED_QUAT[i])
    sat = 0
    for i in range(3):
        rates32[i] = np.float32(x[X.W_B + i] * NED_VEC[i])
        acc32[i] = np.float32(accel_B[i] * NED_VEC[i])
        c, s = cm_s(x[X.V_W + i] * NED_VEC[i])
        vel16[i] = c
        sat += s
    lat, lon, alt = geodetic_from_world(x[X.P_W:X.P_W + 3])
    geo[0], geo[1], geo[2] = lat, lon, alt
    iq, iqd, itau = X.Q, X.Q_DOT + X.Q_DOT_N * n, X.TAU + X.TAU_N * n
    for i in range(n):
        arm32[i] = np.float32(x[iq + i])
        arm32[n + i] = np.float32(x[iqd + i])
        arm32[2 * n + i] = np.float32(x[itau + i])
    return sat


_NO_ACCEL = np.zeros(3)
_NO_ACCEL.setflags(write=False)


def measure(x: np.ndarray, time_us: int, n_links: int, accel_B: np.ndarray | None = None) -> Measurement:
    """What the plant sends for state x at time_us (`measure_into`). accel_B: specific force in body FLU (m/s^2);
    zeros if not given."""
    quat32, rates32, acc32 = np.empty(4, np.float32), np.empty(3, np.float32), np.empty(3, np.float32)
    geo, vel16, arm32 = np.empty(3, np.int64), np.empty(3, np.int16), np.empty(3 * n_links, np.float32)
    sat = measure_into(x, n_links, _NO_ACCEL if accel_B is None else accel_B, quat32, rates32, acc32, geo, vel16,
                       arm32)
    return Measurement(int(time_us), quat32, rates32, rates32, acc32, int(geo[0]), int(geo[1]), int(geo[2]), vel16,
                       arm32, int(sat))


# --- fcu -> plant -------------------------------------------------------------------------------------------

@njit(cache=True)
def encode_controls(omega_c: np.ndarray, tau_c: np.ndarray, gripper: bool, armed: bool, out: np.ndarray) -> None:
    """HIL_ACTUATOR_CONTROLS.controls (float32[16]) into out: omega_c/OMEGA_MAX in [0, 1], tau_c/TAU_MAX in
    [-1, 1] (zeros unless armed), the gripper channel. A NaN passes through (the plant refuses it)."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    if armed:
        for i in range(4):
            v = omega_c[i] / OMEGA_MAX
            out[i] = 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)
        for i in range(tau_c.shape[0]):
            v = tau_c[i] / TAU_MAX
            out[4 + i] = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
    out[GRIPPER_CHANNEL] = 1.0 if gripper else 0.0


def controls(omega_c: np.ndarray, tau_c: np.ndarray, gripper: bool, armed: bool = True) -> np.ndarray:
    """`encode_controls` into a new float32[16]."""
    out = np.empty(N_CONTROLS, dtype=np.float32)
    encode_controls(np.asarray(omega_c, dtype=float), np.asarray(tau_c, dtype=float), bool(gripper), bool(armed),
                    out)
    return out


@njit(cache=True)
def decode_controls(controls32: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """What the plant applies: (omega_c rad/s, tau_c N m, gripper held) from float32 controls, in float64."""
    wc = np.empty(4)
    for i in range(4):
        wc[i] = np.float64(controls32[i]) * OMEGA_MAX
    tc = np.empty(n)
    for i in range(n):
        tc[i] = np.float64(controls32[4 + i]) * TAU_MAX
    return wc, tc, controls32[GRIPPER_CHANNEL] >= 0.5


def warm(n_links: int = 2) -> None:
    """Compile (or load from cache) the contract's functions for the argument types Python calls them with."""
    x = np.zeros(STATE.size(n_links))
    x[X.QUAT] = 1.0
    m = measure(x, 0, n_links)
    m.core_vector()
    c = controls(np.zeros(4), np.zeros(n_links), False)
    decode_controls(c, n_links)
    geodetic_from_world(np.zeros(3))
    world_from_geodetic(0, 0, 0)


# --- ids and ports: plant.hil.ids (re-exported here) -----------------------------------------------------
