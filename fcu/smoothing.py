"""Jerk-limited setpoints for the auto modes: go-to, take-off and landing move smoothly (PX4's motion planning).

Per axis, `VelocitySmoothing` of PX4 (`src/lib/motion_planning/VelocitySmoothing.cpp`): a time-optimal profile that
brings the setpoint's velocity to a target with jerk and acceleration bounded, in three phases (jerk +j for T1,
constant acceleration for T2, jerk -j for T3), the axes synchronised to one total time so that the path stays
straight. Above it, the velocity target of PX4's `PositionSmoothing`: along the line to the destination, at the
cruise speed or at the speed from which the remaining distance still lets it stop (`max_speed_from_distance`).
Symbols:

| symbol | meaning | unit |
|---|---|---|
| j, a, v, x | the setpoint's jerk, acceleration, velocity, position on one axis | m/s^3, m/s^2, m/s, m |
| T1, T2, T3 | durations of the +j, constant-a and -j phases | s |
| d | direction of the velocity change (+1, -1, 0) | - |
| j_max, a_max, v_max | the limits (MPC_JERK_AUTO, MPC_ACC_HOR / _UP / _DOWN, MPC_XY_CRUISE / MPC_Z_V_AUTO_*) | |
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.layout import VectorLayout, field

#: One axis' profile: the setpoint now (j, a, v, x), where the current profile started, its durations, its time.
AXIS = VectorLayout("SmoothingAxis", (
    field("j"), field("a"), field("v"), field("x"),
    field("a0"), field("v0"), field("x0"),
    field("t1"), field("t2"), field("t3"), field("t"), field("d"), field("v_sp"),
))
AX = AXIS.enum("AX")

#: The limits: per axis jerk, acceleration and speed (x, y, z; z's going up), z's acceleration and speed going
#: down, and the distance within which the setpoint snaps onto the destination.
LIMITS = VectorLayout("SmoothingLimits", (
    field("j_max", 3), field("a_max", 3), field("v_max", 3), field("a_down"), field("v_down"), field("snap"),
))
LIM = LIMITS.enum("LIM")


@njit(cache=True)
def _poly(j: float, a0: float, v0: float, x0: float, t: float, ax: np.ndarray) -> None:
    """The state after t at constant jerk j from (a0, v0, x0) into ax's j, a, v, x."""
    ax[AX.J] = j
    ax[AX.A] = a0 + j * t
    ax[AX.V] = v0 + a0 * t + 0.5 * j * t * t
    ax[AX.X] = x0 + v0 * t + 0.5 * a0 * t * t + j * t * t * t / 6.0


@njit(cache=True)
def _t1_for_accel(a0: float, j: float, t1: float, a_max: float) -> float:
    """T1 cut so the acceleration at its end stays within +-a_max (PX4's saturateT1ForAccel)."""
    a1 = a0 + j * t1
    if a1 > a_max:
        t1 = (a_max - a0) / j
    elif a1 < -a_max:
        t1 = (-a_max - a0) / j
    return t1


@njit(cache=True)
def _t1_min_time(a0: float, dv: float, j: float, a_max: float) -> float:
    """T1 of the fastest profile changing the velocity by dv from acceleration a0 (PX4's computeT1)."""
    delta = 2.0 * a0 * a0 + 4.0 * j * dv
    if delta < 0.0:
        return 0.0
    sq = math.sqrt(delta)
    t1p = (-a0 + 0.5 * sq) / j
    t1m = (-a0 - 0.5 * sq) / j
    t1 = 0.0
    if t1p >= 0.0 and a0 / j + t1p >= 0.0:
        t1 = t1p
    elif t1m >= 0.0 and a0 / j + t1m >= 0.0:
        t1 = t1m
    return max(_t1_for_accel(a0, j, t1, a_max), 0.0)


@njit(cache=True)
def _t1_given_total(total: float, a0: float, dv: float, j: float, a_max: float) -> float:
    """T1 of the profile changing the velocity by dv in the given total time (PX4's computeT1 with T123)."""
    qa = -j
    qb = j * total - a0
    delta = total * total * j * j + 2.0 * total * a0 * j - a0 * a0 - 4.0 * j * dv
    if delta < 0.0:
        return 0.0
    sq = math.sqrt(delta)
    t1p = max((-qb + sq) / (2.0 * qa), 0.0)
    t1m = max((-qb - sq) / (2.0 * qa), 0.0)
    t1 = 0.0
    if t1p + a0 / j + t1p > total:
        t1 = t1m
    elif t1m + a0 / j + t1m > total:
        t1 = t1p
    return _t1_for_accel(a0, j, t1, a_max)


@njit(cache=True)
def _direction(ax: np.ndarray, j_max: float) -> float:
    """The sign of the velocity change still needed once the current acceleration is brought to zero."""
    v_zero = ax[AX.V]
    a = ax[AX.A]
    if abs(a) > 1e-12:
        jz = -math.copysign(j_max, a)
        tz = -a / jz
        v_zero = ax[AX.V] + a * tz + 0.5 * jz * tz * tz
    d = ax[AX.V_SP] - v_zero
    if d > 0.0:
        return 1.0
    if d < 0.0:
        return -1.0
    return math.copysign(1.0, a) if a != 0.0 else 0.0


@njit(cache=True)
def plan_axis(ax: np.ndarray, v_sp: float, j_max: float, a_max: float, v_max: float) -> float:
    """Start a new fastest profile from the axis' current setpoint to the velocity v_sp (clipped to +-v_max);
    returns its total time T1 + T2 + T3 (PX4's updateDurations)."""
    ax[AX.V_SP] = min(v_max, max(-v_max, v_sp))
    ax[AX.A0], ax[AX.V0], ax[AX.X0], ax[AX.T] = ax[AX.A], ax[AX.V], ax[AX.X], 0.0
    d = _direction(ax, j_max)
    ax[AX.D] = d
    if d == 0.0:
        ax[AX.T1] = ax[AX.T2] = ax[AX.T3] = 0.0
        return 0.0
    j = d * j_max
    dv = ax[AX.V_SP] - ax[AX.V]
    t1 = _t1_min_time(ax[AX.A], dv, j, a_max)
    t3 = max(ax[AX.A] / j + t1, 0.0)
    den = ax[AX.A] + j * t1
    t2 = 0.0
    if abs(den) > 1e-12:
        t2 = (-0.5 * t1 * t1 * j - t1 * t3 * j - t1 * ax[AX.A] + 0.5 * t3 * t3 * j - t3 * ax[AX.A] + dv) / den
    t2 = max(t2, 0.0)
    ax[AX.T1], ax[AX.T2], ax[AX.T3] = t1, t2, t3
    return t1 + t2 + t3


@njit(cache=True)
def stretch_axis(ax: np.ndarray, total: float, j_max: float, a_max: float) -> None:
    """Re-plan the axis' current profile to last `total` seconds (PX4's updateDurationsGivenTotalTime)."""
    d = ax[AX.D]
    if d == 0.0:
        return
    j = d * j_max
    dv = ax[AX.V_SP] - ax[AX.V0]
    t1 = _t1_given_total(total, ax[AX.A0], dv, j, a_max)
    t3 = max(ax[AX.A0] / j + t1, 0.0)
    ax[AX.T1], ax[AX.T2], ax[AX.T3] = t1, max(total - t1 - t3, 0.0), t3


@njit(cache=True)
def advance_axis(ax: np.ndarray, dt: float, j_max: float) -> None:
    """Move the axis' setpoint dt along its profile (PX4's updateTraj): +j for T1, 0 for T2, -j for T3, then
    constant velocity."""
    ax[AX.T] += dt
    rem = ax[AX.T]
    j = ax[AX.D] * j_max
    t = min(rem, ax[AX.T1])
    _poly(j, ax[AX.A0], ax[AX.V0], ax[AX.X0], t, ax)
    rem -= t
    if rem > 0.0:
        t = min(rem, ax[AX.T2])
        _poly(0.0, ax[AX.A], ax[AX.V], ax[AX.X], t, ax)
        rem -= t
    if rem > 0.0:
        t = min(rem, ax[AX.T3])
        _poly(-j, ax[AX.A], ax[AX.V], ax[AX.X], t, ax)
        rem -= t
    if rem > 0.0:
        _poly(0.0, 0.0, ax[AX.V], ax[AX.X], rem, ax)


@njit(cache=True)
def max_speed_from_distance(j: float, a: float, dist: float, v_end: float) -> float:
    """The highest speed from which a jerk- and acceleration-limited stop ends at v_end within dist (PX4's
    computeMaxSpeedFromDistance, a conservative acceleration ramp)."""
    b = 4.0 * a * a / j
    c = -2.0 * a * dist - v_end * v_end
    return max(0.5 * (-b + math.sqrt(b * b - 4.0 * c)), v_end)


@njit(cache=True)
def _snap(axes: np.ndarray, target: np.ndarray) -> None:
    """Put the setpoint on target, at rest, with no profile running."""
    for i in range(3):
        axes[i, :] = 0.0
        axes[i, AX.X] = target[i]
        axes[i, AX.X0] = target[i]


@njit(cache=True)
def _plan_synchronised(axes: np.ndarray, v_sp: np.ndarray, lim: np.ndarray, amax: np.ndarray,
                       vmax: np.ndarray) -> None:
    """Plan each axis to its velocity target, then stretch the shorter ones to the longest's total time (PX4's
    timeSynchronization)."""
    longest = 0.0
    for i in range(3):
        longest = max(longest, plan_axis(axes[i], v_sp[i], lim[LIM.J_MAX + i], amax[i], vmax[i]))
    if longest > 1e-9:
        for i in range(3):
            if axes[i, AX.T1] + axes[i, AX.T2] + axes[i, AX.T3] < longest:
                stretch_axis(axes[i], longest, lim[LIM.J_MAX + i], amax[i])


@njit(cache=True)
def smooth_to(axes: np.ndarray, target: np.ndarray, lim: np.ndarray, dt: float) -> bool:
    """One step of a jerk-limited move of the setpoint (axes: 3 x `AXIS`, x y z) to the world point target; returns
    True once the setpoint sits on it. The velocity target points along the straight line to the target at the
    cruise speed or the stopping speed of the remaining distance, whichever is lower, per axis group (horizontal,
    vertical); the three axes are then synchronised to the longest one's time (PX4's timeSynchronization)."""
    d = np.empty(3)
    for i in range(3):
        d[i] = target[i] - axes[i, AX.X]
    dxy = math.hypot(d[0], d[1])
    dist = math.sqrt(dxy * dxy + d[2] * d[2])
    speed = 0.0
    for i in range(3):
        speed += axes[i, AX.V] * axes[i, AX.V]
    if dist <= lim[LIM.SNAP] and math.sqrt(speed) <= 2.0 * lim[LIM.SNAP]:
        _snap(axes, target)
        return True
    amax = np.empty(3)
    vmax = np.empty(3)
    for i in range(3):
        amax[i], vmax[i] = lim[LIM.A_MAX + i], lim[LIM.V_MAX + i]
    if d[2] < 0.0:
        amax[2], vmax[2] = lim[LIM.A_DOWN], lim[LIM.V_DOWN]
    s_xy = min(vmax[0], max_speed_from_distance(lim[LIM.J_MAX], amax[0], dxy, 0.0))
    s_z = min(vmax[2], max_speed_from_distance(lim[LIM.J_MAX + 2], amax[2], abs(d[2]), 0.0))
    speed = math.sqrt(s_xy * s_xy + s_z * s_z)           # along the line, then scaled into both norms (PX4's
    v_sp = np.empty(3)                                   # clampToXYNorm, clampToZNorm): the direction is kept
    for i in range(3):
        v_sp[i] = d[i] / dist * speed
    nxy = math.hypot(v_sp[0], v_sp[1])
    if nxy > s_xy:
        for i in range(3):
            v_sp[i] *= s_xy / nxy
    if abs(v_sp[2]) > s_z:
        f = s_z / abs(v_sp[2])
        for i in range(3):
            v_sp[i] *= f
    _plan_synchronised(axes, v_sp, lim, amax, vmax)
    for i in range(3):
        advance_axis(axes[i], dt, lim[LIM.J_MAX + i])
    return False


def start_at(p: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
    """Axes (3 x `AXIS`) whose setpoint starts at the world point p (and velocity v), at rest otherwise."""
    axes = np.zeros((3, AX.SIZE))
    axes[:, AX.X] = p
    axes[:, AX.X0] = p
    if v is not None:
        axes[:, AX.V] = v
        axes[:, AX.V0] = v
    return axes


def limits(j_max: float = 4.0, acc_hor: float = 3.0, acc_up: float = 4.0, acc_down: float = 3.0,
           cruise: float = 5.0, v_up: float = 3.0, v_down: float = 1.0, snap: float = 0.01) -> np.ndarray:
    """The limits vector; PX4's defaults (MPC_JERK_AUTO 4, MPC_ACC_HOR 3, MPC_ACC_UP_MAX 4, MPC_ACC_DOWN_MAX 3,
    MPC_XY_CRUISE 5, MPC_Z_V_AUTO_UP 3, MPC_Z_V_AUTO_DN 1)."""
    return LIMITS.pack(2, j_max=(j_max, j_max, j_max), a_max=(acc_hor, acc_hor, acc_up),
                       v_max=(cruise, cruise, v_up), a_down=acc_down, v_down=v_down, snap=snap)
