"""Position cascade above the attitude loop: P on position, PID on velocity, acceleration -> thrust and attitude.

The multicopter position controller of PX4 (`mc_pos_control`'s PositionControl), in the thesis' frames (world NWU,
z up; thrust positive up) and in numba so the compiled flight and the fcu process run the same code. One call of
`position_step` turns a setpoint (position, velocity and acceleration, each component NaN when not given) and the
estimate (position, velocity, measured acceleration) into the attitude target (3-2-1 Euler angles) and the
collective thrust the existing attitude loop flies. Thrust is normalised: 1 is the rotors' full collective, the
hover thrust h is the fraction that holds the vehicle against gravity. Symbols:

| symbol | meaning | unit | PX4 |
|---|---|---|---|
| p, v, a_meas | position, velocity, measured acceleration (world) | m, m/s, m/s^2 | _pos, _vel, _vel_dot |
| p_sp, v_ff, a_ff | position setpoint, velocity, acceleration feed-forward (NaN: none) | m, m/s, m/s^2 | _pos_sp... |
| v_sp | K_p (p_sp - p) + v_ff, horizontal capped at v_xy_max, vertical in [-v_dn, v_up] | m/s | _positionControl |
| a_sp | K_v (v_sp - v) + v_int - K_d a_meas + a_ff | m/s^2 | _velocityControl |
| b | thrust direction normalize(a_x, a_y, g), tilt-limited | - | _accelerationControl |
| T | collective h (1 + a_z / g) / b_z, at least T_min; vertical first, horizontal margin | - | _velocityControl |
| v_int | velocity integral: vertical frozen while saturated, horizontal anti-windup 2 / K_v | m/s^2 | _vel_int |

PX4 decouples horizontal and vertical acceleration by default (MPC_ACC_DECOUPLE 1): the tilt is computed from g,
not g + a_z; so is this.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.layout import VectorLayout, field

#: The position loop's gains and limits, in SI units (angles in rad); PX4's defaults in `DEFAULTS`.
POS_GAINS = VectorLayout("PositionGains", (
    field("xy_p"), field("z_p"),                                   # MPC_XY_P, MPC_Z_P (1/s)
    field("xy_vel_p"), field("xy_vel_i"), field("xy_vel_d"),       # MPC_XY_VEL_P/I/D_ACC (1/s, 1/s^2, -)
    field("z_vel_p"), field("z_vel_i"), field("z_vel_d"),          # MPC_Z_VEL_P/I/D_ACC
    field("xy_vel_max"), field("z_vel_max_up"), field("z_vel_max_dn"),   # MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP/DN (m/s)
    field("tilt_max"),                                             # MPC_TILTMAX_AIR (rad)
    field("thr_min"), field("thr_max"), field("thr_xy_marg"),      # MPC_THR_MIN, MPC_THR_MAX, MPC_THR_XY_MARG (-)
    field("g"),                                                    # gravity (m/s^2)
))
PG = POS_GAINS.enum("PG")

#: PX4's defaults (`mc_pos_control_params.c`, v1.14), gravity 9.81.
DEFAULTS: dict[str, float] = {
    "xy_p": 0.95, "z_p": 1.0, "xy_vel_p": 1.8, "xy_vel_i": 0.4, "xy_vel_d": 0.2,
    "z_vel_p": 4.0, "z_vel_i": 2.0, "z_vel_d": 0.0, "xy_vel_max": 12.0, "z_vel_max_up": 3.0, "z_vel_max_dn": 1.5,
    "tilt_max": math.radians(45.0), "thr_min": 0.12, "thr_max": 1.0, "thr_xy_marg": 0.3, "g": 9.81,
}

#: What one step is asked: p_sp, v_ff, a_ff (world, NaN where not given) and the yaw setpoint (rad).
POS_SETPOINT = VectorLayout("PositionSetpoint", (field("p", 3), field("v", 3), field("a", 3), field("yaw")))
PSP = POS_SETPOINT.enum("PSP")

#: The estimate the loop reads: position, velocity, measured acceleration (world) and the hover thrust (-).
POS_ESTIMATE = VectorLayout("PositionEstimate", (field("p", 3), field("v", 3), field("a", 3), field("hover")))
PE = POS_ESTIMATE.enum("PE")

#: What the loop carries between steps: the velocity integral (m/s^2).
POS_STATE = VectorLayout("PositionState", (field("v_int", 3),))
PS = POS_STATE.enum("PS")

#: One step's result: the attitude target (3-2-1 Euler, rad), the collective (-), the thrust vector (-), and the
#: intermediate setpoints; `valid` is 0 when the setpoint does not determine every axis (nothing else is written).
POS_OUT = VectorLayout("PositionOutput", (
    field("euler", 3), field("collective"), field("thrust", 3), field("v_sp", 3), field("a_sp", 3),
    field("valid", (), "flag"),
))
PO = POS_OUT.enum("PO")


def gains(**overrides: float) -> np.ndarray:
    """The gain vector: PX4's defaults with `overrides` (names of `POS_GAINS`, SI units)."""
    values: dict[str, object] = {**DEFAULTS, **overrides}
    return POS_GAINS.pack(2, **values)             # an unknown name: the layout's ValueError names it and the fields


@njit(cache=True)
def _add_if_not_nan(sp: float, add: float) -> float:
    """PX4's ControlMath::addIfNotNan: sp + add, add alone when sp is NaN, sp alone when add is NaN."""
    if math.isfinite(sp) and math.isfinite(add):
        return sp + add
    if not math.isfinite(sp):
        return add
    return sp


@njit(cache=True)
def constrain_xy(v0x: float, v0y: float, v1x: float, v1y: float, vmax: float) -> tuple[float, float]:
    """v0 + v1 capped at vmax in magnitude, v0 first (PX4's ControlMath::constrainXY): v0 + s u1, s >= 0."""
    sx, sy = v0x + v1x, v0y + v1y
    if math.hypot(sx, sy) <= vmax:
        return sx, sy
    n0 = math.hypot(v0x, v0y)
    if n0 >= vmax:
        return v0x / n0 * vmax, v0y / n0 * vmax
    if math.hypot(v1x - v0x, v1y - v0y) < 0.001:
        return v0x / n0 * vmax, v0y / n0 * vmax
    n1 = math.hypot(v1x, v1y)
    if n0 < 0.001:
        return v1x / n1 * vmax, v1y / n1 * vmax
    ux, uy = v1x / n1, v1y / n1
    m = ux * v0x + uy * v0y
    c = v0x * v0x + v0y * v0y - vmax * vmax
    s = -m + math.sqrt(m * m - c)
    return v0x + ux * s, v0y + uy * s


@njit(cache=True)
def limit_tilt(b: np.ndarray, tilt_max: float) -> None:
    """Tilt the unit vector b (world) back to at most tilt_max from the vertical, keeping its azimuth (in place;
    PX4's ControlMath::limitTilt). A b within the limit is left as it is: PX4 rebuilds it from its azimuth always,
    and its float32 "parallel" test (|b_xy|^2 < FLT_EPSILON) then points tilts under 0.02 deg along +x, which its
    horizontal anti-windup reads as a saturated output."""
    dot = min(1.0, max(-1.0, b[2]))
    angle = math.acos(dot)
    if angle <= tilt_max:
        return
    rx, ry = b[0], b[1]
    nr = math.hypot(rx, ry)
    if nr < 1e-300:                                            # straight down: any azimuth
        rx, ry, nr = 1.0, 0.0, 1.0
    sa, ca = math.sin(tilt_max), math.cos(tilt_max)
    b[0] = sa * rx / nr
    b[1] = sa * ry / nr
    b[2] = ca


@njit(cache=True)
def thrust_to_euler(thr: np.ndarray, yaw: float, out: np.ndarray) -> float:
    """3-2-1 Euler angles (phi, theta, psi = yaw) whose body z axis is along the thrust vector thr (world); returns
    |thr|. R_WB = Rz(psi) Ry(theta) Rx(phi) has body z = [c psi s theta c phi + s psi s phi, s psi s theta c phi
    - c psi s phi, c theta c phi]; in the heading frame (rotated by -psi) that is [s theta c phi, -s phi, c theta
    c phi], which gives theta and phi (PX4's bodyzToAttitude, as Euler angles)."""
    n = math.sqrt(thr[0] * thr[0] + thr[1] * thr[1] + thr[2] * thr[2])
    if n < 1e-9:
        out[0], out[1], out[2] = 0.0, 0.0, yaw
        return 0.0
    bx, by, bz = thr[0] / n, thr[1] / n, thr[2] / n
    cy, sy = math.cos(yaw), math.sin(yaw)
    hx = cy * bx + sy * by                                   # Rz(-psi) b
    hy = -sy * bx + cy * by
    out[0] = math.atan2(-hy, math.sqrt(hx * hx + bz * bz))    # phi
    out[1] = math.atan2(hx, bz)                              # theta
    out[2] = yaw
    return n


@njit(cache=True)
def _velocity_setpoint(G: np.ndarray, sp: np.ndarray, est: np.ndarray, out: np.ndarray) -> None:
    """v_sp = K_p (p_sp - p) + v_ff, horizontal capped with the position term first, vertical clamped to
    [-v_dn, v_up] (PX4's _positionControl). Writes out[PO.V_SP:]."""
    kp = (G[PG.XY_P], G[PG.XY_P], G[PG.Z_P])
    vp = np.empty(3)
    for i in range(3):
        vp[i] = (sp[PSP.P + i] - est[PE.P + i]) * kp[i]        # NaN where no position is set
        out[PO.V_SP + i] = _add_if_not_nan(sp[PSP.V + i], vp[i])
    if math.isfinite(vp[0]) and math.isfinite(vp[1]) and math.isfinite(out[PO.V_SP]) \
            and math.isfinite(out[PO.V_SP + 1]):
        out[PO.V_SP], out[PO.V_SP + 1] = constrain_xy(vp[0], vp[1], out[PO.V_SP] - vp[0], out[PO.V_SP + 1] - vp[1],
                                                      G[PG.XY_VEL_MAX])
    elif math.isfinite(out[PO.V_SP]) and math.isfinite(out[PO.V_SP + 1]):
        out[PO.V_SP], out[PO.V_SP + 1] = constrain_xy(out[PO.V_SP], out[PO.V_SP + 1], 0.0, 0.0, G[PG.XY_VEL_MAX])
    vz = out[PO.V_SP + 2]
    if math.isfinite(vz):
        out[PO.V_SP + 2] = min(G[PG.Z_VEL_MAX_UP], max(-G[PG.Z_VEL_MAX_DN], vz))


@njit(cache=True)
def _acceleration_to_thrust(G: np.ndarray, hover: float, out: np.ndarray) -> None:
    """Thrust vector of the acceleration setpoint out[PO.A_SP:]: direction normalize(a_x, a_y, g) tilt-limited,
    collective h (1 + a_z / g) / b_z at least T_min (PX4's _accelerationControl, decoupled). Writes out[PO.THRUST:]."""
    g = G[PG.G]
    ax, ay, az = out[PO.A_SP], out[PO.A_SP + 1], out[PO.A_SP + 2]
    n = math.sqrt(ax * ax + ay * ay + g * g)
    b = np.empty(3)
    b[0], b[1], b[2] = ax / n, ay / n, g / n
    limit_tilt(b, G[PG.TILT_MAX])
    coll = hover * (1.0 + az / g) / b[2]
    coll = max(coll, G[PG.THR_MIN])
    for i in range(3):
        out[PO.THRUST + i] = b[i] * coll


@njit(cache=True)
def position_step(G: np.ndarray, sp: np.ndarray, est: np.ndarray, s: np.ndarray, s_out: np.ndarray, dt: float,
                  out: np.ndarray) -> bool:
    """One step of the position cascade (PX4's PositionControl::update): setpoint sp (`POS_SETPOINT`), estimate est
    (`POS_ESTIMATE`), state s -> s_out (`POS_STATE`), outputs out (`POS_OUT`). Returns out's `valid`: False (and
    the state carried unchanged) when an axis has neither a position, a velocity nor an acceleration setpoint, when
    x and y are not given alike, or when the estimate or the hover thrust is not finite."""
    for i in range(3):
        s_out[PS.V_INT + i] = s[PS.V_INT + i]
    out[PO.VALID] = 0.0
    hover = est[PE.HOVER]
    if not (math.isfinite(hover) and hover > 0.0 and math.isfinite(sp[PSP.YAW])):
        return False
    for i in range(9):
        if not math.isfinite(est[PE.P + i]):
            return False
    for i in range(3):
        if not (math.isfinite(sp[PSP.P + i]) or math.isfinite(sp[PSP.V + i]) or math.isfinite(sp[PSP.A + i])):
            return False
    for k in (PSP.P, PSP.V, PSP.A):
        if math.isfinite(sp[k]) != math.isfinite(sp[k + 1]):
            return False
    _velocity_setpoint(G, sp, est, out)
    kv = (G[PG.XY_VEL_P], G[PG.XY_VEL_P], G[PG.Z_VEL_P])
    kd = (G[PG.XY_VEL_D], G[PG.XY_VEL_D], G[PG.Z_VEL_D])
    ki = (G[PG.XY_VEL_I], G[PG.XY_VEL_I], G[PG.Z_VEL_I])
    ev = np.empty(3)
    for i in range(3):                                         # PX4's _velocityControl
        ev[i] = out[PO.V_SP + i] - est[PE.V + i]
        a_vel = ev[i] * kv[i] + s[PS.V_INT + i] - est[PE.A + i] * kd[i]
        out[PO.A_SP + i] = _add_if_not_nan(sp[PSP.A + i], a_vel)
    _acceleration_to_thrust(G, hover, out)
    tz = out[PO.THRUST + 2]
    if (tz <= G[PG.THR_MIN] and ev[2] <= 0.0) or (tz >= G[PG.THR_MAX] and ev[2] >= 0.0):
        ev[2] = 0.0                                            # vertical anti-windup: frozen while saturated
    tx, ty = out[PO.THRUST], out[PO.THRUST + 1]                # vertical first, keeping a horizontal margin
    nxy = math.hypot(tx, ty)
    tmax2 = G[PG.THR_MAX] * G[PG.THR_MAX]
    alloc_xy = min(nxy, G[PG.THR_XY_MARG])
    tz = min(tz, math.sqrt(max(tmax2 - alloc_xy * alloc_xy, 0.0)))
    out[PO.THRUST + 2] = tz
    txy_max = math.sqrt(max(tmax2 - tz * tz, 0.0))
    if nxy > txy_max:
        out[PO.THRUST] = tx / nxy * txy_max
        out[PO.THRUST + 1] = ty / nxy * txy_max
    g = G[PG.G]                                                # horizontal tracking anti-windup, gain 2 / K_v
    px, py = out[PO.THRUST] * g / hover, out[PO.THRUST + 1] * g / hover
    ax, ay = out[PO.A_SP], out[PO.A_SP + 1]
    if ax * ax + ay * ay > px * px + py * py:
        lx, ly = px, py
    else:
        lx, ly = ax, ay
    arw = 2.0 / kv[0] if kv[0] > 0.0 else 0.0
    ev[0] -= arw * (ax - lx)
    ev[1] -= arw * (ay - ly)
    for i in range(3):
        e = ev[i] if math.isfinite(ev[i]) else 0.0
        s_out[PS.V_INT + i] = s[PS.V_INT + i] + e * ki[i] * dt
    thr = out[PO.THRUST:PO.THRUST + 3]
    out[PO.COLLECTIVE] = thrust_to_euler(thr, sp[PSP.YAW], out[PO.EULER:PO.EULER + 3])
    out[PO.VALID] = 1.0
    return True
