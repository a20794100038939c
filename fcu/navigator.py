"""The flight modes above the position loop: what each asks of it, step by step (PX4's flight tasks and navigator).

One compiled call per control step, `navigate`, turns the mode, the estimate, the sticks, the offboard setpoint
and the guided target into the position setpoint `fcu.position` flies, and carries the mode's own progress:
take-off done, the return's legs, touchdown and auto-disarm. The modes follow PX4's (`px4_custom_mode.h`); the
ground contract maps their main/sub numbers to `NAV_*` here:

| mode | PX4 | the setpoint |
|---|---|---|
| ALTCTL | 2 | sticks tilt as an acceleration g tan(tilt); throttle a climb rate, centred: hold the altitude |
| POSCTL | 3 | sticks a velocity (MPC_VEL_MANUAL, slewed at MPC_ACC_HOR_MAX); centred: hold the position |
| OFFBOARD | 6 | the ground's SET_POSITION_TARGET (position, velocity, acceleration, yaw), as given |
| AUTO.TAKEOFF | 4/2 | a jerk-limited climb to the take-off altitude at MPC_TKO_SPEED, then Hold |
| AUTO.LOITER | 4/3 | Hold: a jerk-limited stop, then the point; a guided target (DO_REPOSITION) is flown to |
| AUTO.RTL | 4/5 | climb to RTL_RETURN_ALT, fly home at that altitude, then Land |
| AUTO.LAND | 4/6 | hold the point, descend at MPC_LAND_SPEED (MPC_Z_V_AUTO_DN above MPC_LAND_ALT1) |

STABILIZED (7) has no position setpoint: the attitude loop flies the attitude target, as before. Frames: the
thesis' world NWU, z up; yaw about z, counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fcu.position import PSP
from fcu.smoothing import AX, LIM, smooth_to
from plant.layout import VectorLayout, field

NAV_STAB, NAV_ALTCTL, NAV_POSCTL, NAV_OFFBOARD, NAV_TAKEOFF, NAV_LOITER, NAV_RTL, NAV_LAND = range(8)
NAV_NAMES = ("STABILIZED", "ALTCTL", "POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.RTL", "AUTO.LAND")
RTL_CLIMB, RTL_RETURN, RTL_DESCEND = 0, 1, 2

#: The modes' parameters, SI units (PX4's names and defaults in `DEFAULTS`).
NAV_GAINS = VectorLayout("NavGains", (
    field("takeoff_alt"), field("tko_speed"), field("land_speed"), field("land_alt1"), field("z_v_auto_dn"),
    field("rtl_return_alt"), field("disarm_land"), field("acc_rad"), field("alt_rad"),
    field("vel_manual"), field("acc_hor_max"), field("man_yaw_max"), field("man_tilt_max"), field("hold_dz"),
    field("z_vel_max_up"), field("z_vel_max_dn"), field("g"),
))
NG = NAV_GAINS.enum("NG")

DEFAULTS: dict[str, float] = {
    "takeoff_alt": 2.5,          # MIS_TAKEOFF_ALT (m above home)
    "tko_speed": 1.5,            # MPC_TKO_SPEED (m/s)
    "land_speed": 0.7,           # MPC_LAND_SPEED (m/s)
    "land_alt1": 10.0,           # MPC_LAND_ALT1 (m above home): faster above it
    "z_v_auto_dn": 1.5,          # MPC_Z_V_AUTO_DN (m/s)
    "rtl_return_alt": 60.0,      # RTL_RETURN_ALT (m above home)
    "disarm_land": 2.0,          # COM_DISARM_LAND (s; <= 0: never)
    "acc_rad": 2.0,              # NAV_ACC_RAD (m): a leg is done within this horizontally
    "alt_rad": 0.8,              # NAV_MC_ALT_RAD (m): ... and this vertically
    "vel_manual": 10.0,          # MPC_VEL_MANUAL (m/s)
    "acc_hor_max": 5.0,          # MPC_ACC_HOR_MAX (m/s^2)
    "man_yaw_max": math.radians(150.0),   # MPC_MAN_Y_MAX (rad/s)
    "man_tilt_max": math.radians(35.0),   # MPC_MAN_TILT_MAX (rad)
    "hold_dz": 0.1,              # MPC_HOLD_DZ: stick deadzone
    "z_vel_max_up": 3.0,         # MPC_Z_VEL_MAX_UP (m/s)
    "z_vel_max_dn": 1.5,         # MPC_Z_VEL_MAX_DN (m/s)
    "g": 9.81,
}

#: The navigator's state: the mode and its progress, home, the point held and the target flown to, the manual
#: velocity and yaw setpoints, time on the ground.
NAV_STATE = VectorLayout("NavState", (
    field("mode", (), "int"), field("phase", (), "int"), field("entered", (), "flag"),
    field("home", 3), field("home_yaw"), field("hold", 3), field("hold_yaw"),
    field("target", 3), field("target_yaw"), field("has_target", (), "flag"), field("locked", (), "flag"),
    field("v_manual", 3), field("t_landed"), field("done", (), "flag"),
))
NS = NAV_STATE.enum("NS")

#: What a step reads: the estimate (position, velocity, yaw), landed and armed, the sticks (x forward, y right in
#: [-1, 1], z throttle in [0, 1], r yaw right in [-1, 1]; NaN: none), the offboard setpoint (p, v, a, yaw, world).
NAV_INPUT = VectorLayout("NavInput", (
    field("p", 3), field("v", 3), field("yaw"), field("landed", (), "flag"), field("armed", (), "flag"),
    field("sticks", 4), field("ob_p", 3), field("ob_v", 3), field("ob_a", 3), field("ob_yaw"),
))
NI = NAV_INPUT.enum("NI")

#: What a step gives: the position setpoint (`fcu.position.POS_SETPOINT`), whether to disarm now, whether the
#: position loop flies it, and whether to keep its integral at zero (on the ground: PX4's mc_pos_control does not
#: integrate before take-off).
NAV_OUT = VectorLayout("NavOutput", (field("sp", PSP.SIZE), field("disarm", (), "flag"),
                                     field("position", (), "flag"), field("hold_integral", (), "flag")))
NO = NAV_OUT.enum("NO")


def gains(**overrides: float) -> np.ndarray:
    """The parameter vector: PX4's defaults with `overrides` (names of `NAV_GAINS`, SI units)."""
    values: dict[str, object] = {**DEFAULTS, **overrides}
    return NAV_GAINS.pack(2, **values)             # an unknown name: the layout's ValueError names it and the fields


def start(home: np.ndarray, home_yaw: float = 0.0, mode: int = NAV_STAB) -> np.ndarray:
    """A navigator in `mode` with home at the world point home."""
    return NAV_STATE.pack(2, mode=mode, home=home, home_yaw=home_yaw, hold=home, hold_yaw=home_yaw, target=home,
                          target_yaw=home_yaw)


@njit(cache=True)
def _set_sp(out: np.ndarray, p0: float, p1: float, p2: float, v0: float, v1: float, v2: float, yaw: float) -> None:
    sp = out[NO.SP:NO.SP + PSP.SIZE]
    sp[PSP.P], sp[PSP.P + 1], sp[PSP.P + 2] = p0, p1, p2
    sp[PSP.V], sp[PSP.V + 1], sp[PSP.V + 2] = v0, v1, v2
    sp[PSP.A] = sp[PSP.A + 1] = sp[PSP.A + 2] = math.nan
    sp[PSP.YAW] = yaw
    out[NO.POSITION] = 1.0


@njit(cache=True)
def _sp_from_axes(out: np.ndarray, axes: np.ndarray, yaw: float) -> None:
    """The smoothed trajectory's position, velocity and acceleration as the setpoint (PX4's auto flight tasks)."""
    _set_sp(out, axes[0, AX.X], axes[1, AX.X], axes[2, AX.X], axes[0, AX.V], axes[1, AX.V], axes[2, AX.V], yaw)
    for i in range(3):
        out[NO.SP + PSP.A + i] = axes[i, AX.A]


@njit(cache=True)
def _axes_from(axes: np.ndarray, p: np.ndarray, v: np.ndarray) -> None:
    """Start the smoothed trajectory where the vehicle is, at its velocity (no jump in the setpoint)."""
    for i in range(3):
        axes[i, :] = 0.0
        axes[i, AX.X] = axes[i, AX.X0] = p[i]
        axes[i, AX.V] = axes[i, AX.V0] = v[i]


@njit(cache=True)
def _enter(G: np.ndarray, st: np.ndarray, axes: np.ndarray, inp: np.ndarray) -> None:
    """What entering st's mode sets up: the point to hold, the take-off target, the return's first leg."""
    p, v = inp[NI.P:NI.P + 3], inp[NI.V:NI.V + 3]
    _axes_from(axes, p, v)
    for i in range(3):
        st[NS.HOLD + i] = p[i]
        st[NS.V_MANUAL + i] = v[i]
    st[NS.HOLD_YAW] = inp[NI.YAW]
    st[NS.PHASE] = 0.0
    st[NS.LOCKED] = 0.0
    st[NS.DONE] = 0.0
    mode = int(st[NS.MODE])
    if mode == NAV_TAKEOFF:
        st[NS.TARGET], st[NS.TARGET + 1] = p[0], p[1]
        st[NS.TARGET + 2] = st[NS.HOME + 2] + G[NG.TAKEOFF_ALT] if st[NS.HAS_TARGET] < 0.5 else st[NS.TARGET + 2]
        st[NS.TARGET_YAW] = inp[NI.YAW]
    elif mode == NAV_LOITER and st[NS.HAS_TARGET] < 0.5:
        for i in range(3):
            st[NS.TARGET + i] = p[i]           # Hold: brake to a stop, then hold the point where it stopped
        st[NS.TARGET_YAW] = inp[NI.YAW]
    elif mode == NAV_RTL:
        st[NS.PHASE] = RTL_CLIMB
        st[NS.TARGET], st[NS.TARGET + 1] = p[0], p[1]
        st[NS.TARGET + 2] = max(p[2], st[NS.HOME + 2] + G[NG.RTL_RETURN_ALT])
        st[NS.TARGET_YAW] = inp[NI.YAW]
    elif mode == NAV_LAND:
        st[NS.T_LANDED] = 0.0
    st[NS.HAS_TARGET] = 0.0
    st[NS.ENTERED] = 1.0


@njit(cache=True)
def _auto(G: np.ndarray, lim: np.ndarray, st: np.ndarray, axes: np.ndarray, inp: np.ndarray, dt: float,
          out: np.ndarray) -> None:
    """TAKEOFF, LOITER and the return's legs: a jerk-limited trajectory to st's target (the vertical speed of a
    take-off is MPC_TKO_SPEED); a leg is done when the trajectory is there and the vehicle within NAV_ACC_RAD
    horizontally and NAV_MC_ALT_RAD vertically."""
    mode = int(st[NS.MODE])
    lk = lim.copy()
    if mode == NAV_TAKEOFF:
        lk[LIM.V_MAX + 2] = min(lk[LIM.V_MAX + 2], G[NG.TKO_SPEED])
    tgt = st[NS.TARGET:NS.TARGET + 3]
    at = smooth_to(axes, tgt, lk, dt)
    _sp_from_axes(out, axes, st[NS.TARGET_YAW])
    p = inp[NI.P:NI.P + 3]
    near = math.hypot(p[0] - tgt[0], p[1] - tgt[1]) <= G[NG.ACC_RAD] and abs(p[2] - tgt[2]) <= G[NG.ALT_RAD]
    st[NS.DONE] = 1.0 if (at and near) else 0.0


@njit(cache=True)
def _rtl(G: np.ndarray, lim: np.ndarray, st: np.ndarray, axes: np.ndarray, inp: np.ndarray, dt: float,
         out: np.ndarray) -> None:
    """AUTO.RTL: climb where it is to RTL_RETURN_ALT above home (or stay higher), fly home at that altitude, then
    land there (`_enter` set the climb's target)."""
    _auto(G, lim, st, axes, inp, dt, out)
    if st[NS.DONE] < 0.5:
        return
    if st[NS.PHASE] == RTL_CLIMB:
        st[NS.PHASE] = RTL_RETURN
        st[NS.TARGET], st[NS.TARGET + 1] = st[NS.HOME], st[NS.HOME + 1]
        st[NS.DONE] = 0.0
    else:
        st[NS.MODE] = NAV_LAND                 # over home: land (PX4's RTL lands at home)
        _enter(G, st, axes, inp)


@njit(cache=True)
def _land(G: np.ndarray, st: np.ndarray, inp: np.ndarray, dt: float, out: np.ndarray) -> None:
    """AUTO.LAND: hold the point where the landing began, descend at MPC_LAND_SPEED below MPC_LAND_ALT1 (at
    MPC_Z_V_AUTO_DN above it), and ask for a disarm COM_DISARM_LAND after touchdown."""
    above = inp[NI.P + 2] - st[NS.HOME + 2]
    vz = G[NG.Z_V_AUTO_DN] if above > G[NG.LAND_ALT1] else G[NG.LAND_SPEED]
    _set_sp(out, st[NS.HOLD], st[NS.HOLD + 1], math.nan, math.nan, math.nan, -vz, st[NS.HOLD_YAW])
    if inp[NI.LANDED] > 0.5:
        st[NS.T_LANDED] += dt
        if G[NG.DISARM_LAND] > 0.0 and st[NS.T_LANDED] >= G[NG.DISARM_LAND]:
            out[NO.DISARM] = 1.0
    else:
        st[NS.T_LANDED] = 0.0


@njit(cache=True)
def _stick(x: float, dz: float) -> float:
    """A stick value with PX4's deadzone: 0 within +-dz, then rescaled to reach +-1; NaN (no sticks) is 0."""
    if not math.isfinite(x):
        return 0.0
    x = min(1.0, max(-1.0, x))
    if abs(x) <= dz:
        return 0.0
    return (x - math.copysign(dz, x)) / (1.0 - dz)


@njit(cache=True)
def _manual(G: np.ndarray, st: np.ndarray, inp: np.ndarray, dt: float, out: np.ndarray) -> None:
    """ALTCTL and POSCTL from the sticks: the yaw from r (rate MPC_MAN_Y_MAX), the climb rate from the throttle
    (centred: hold the altitude), the horizontal as a tilt (ALTCTL) or a velocity (POSCTL; centred and slow: hold
    the position)."""
    s = inp[NI.STICKS:NI.STICKS + 4]
    dz = G[NG.HOLD_DZ]
    sx, sy, sr = _stick(s[0], dz), _stick(s[1], dz), _stick(s[3], dz)
    sz = _stick(2.0 * s[2] - 1.0, dz) if math.isfinite(s[2]) else 0.0
    st[NS.HOLD_YAW] = (st[NS.HOLD_YAW] - sr * G[NG.MAN_YAW_MAX] * dt + math.pi) % (2.0 * math.pi) - math.pi
    yaw = st[NS.HOLD_YAW]
    c, sn = math.cos(yaw), math.sin(yaw)
    p = inp[NI.P:NI.P + 3]
    pz, vz = math.nan, math.nan
    if sz == 0.0:
        pz = st[NS.HOLD + 2]
    else:
        vz = sz * (G[NG.Z_VEL_MAX_UP] if sz > 0.0 else G[NG.Z_VEL_MAX_DN])
        st[NS.HOLD + 2] = p[2]
    # stick x forward, y right; world NWU: forward = (c, s), right = (s, -c)
    fx, fy = sx * c + sy * sn, sx * sn - sy * c
    if int(st[NS.MODE]) == NAV_ALTCTL:
        t = math.tan(G[NG.MAN_TILT_MAX]) * G[NG.G]
        _set_sp(out, math.nan, math.nan, pz, math.nan, math.nan, vz, yaw)
        out[NO.SP + PSP.A], out[NO.SP + PSP.A + 1] = fx * t, fy * t
        return
    vmax, amax = G[NG.VEL_MANUAL], G[NG.ACC_HOR_MAX]
    want = (fx * vmax, fy * vmax)
    acc = np.zeros(2)
    for i in range(2):                                       # the velocity setpoint slews at MPC_ACC_HOR_MAX,
        dv = min(amax * dt, max(-amax * dt, want[i] - st[NS.V_MANUAL + i]))   # its slope fed forward
        st[NS.V_MANUAL + i] += dv
        acc[i] = dv / dt
    moving = sx != 0.0 or sy != 0.0
    slow = math.hypot(inp[NI.V], inp[NI.V + 1]) < 0.1 and math.hypot(st[NS.V_MANUAL], st[NS.V_MANUAL + 1]) < 0.1
    if moving or not slow:
        st[NS.LOCKED] = 0.0
        _set_sp(out, math.nan, math.nan, pz, st[NS.V_MANUAL], st[NS.V_MANUAL + 1], vz, yaw)
        out[NO.SP + PSP.A], out[NO.SP + PSP.A + 1] = acc[0], acc[1]
        return
    if st[NS.LOCKED] < 0.5:
        st[NS.HOLD], st[NS.HOLD + 1], st[NS.LOCKED] = p[0], p[1], 1.0
    st[NS.V_MANUAL] = st[NS.V_MANUAL + 1] = 0.0
    _set_sp(out, st[NS.HOLD], st[NS.HOLD + 1], pz, math.nan, math.nan, vz, yaw)


@njit(cache=True)
def navigate(G: np.ndarray, lim: np.ndarray, st: np.ndarray, axes: np.ndarray, inp: np.ndarray, dt: float,
             out: np.ndarray) -> int:
    """One step of the flight modes: st's mode (changed by the ground as `st[NS.MODE]` with `st[NS.ENTERED]` = 0)
    -> the position setpoint in out; returns the mode after the step (a take-off ends in Hold, a return in Land).
    out's `position` is 0 in STABILIZED and when disarmed (the attitude loop's own target is flown)."""
    out[NO.DISARM] = 0.0
    out[NO.POSITION] = 0.0
    out[NO.HOLD_INTEGRAL] = inp[NI.LANDED]
    for i in range(PSP.SIZE):
        out[NO.SP + i] = math.nan
    mode = int(st[NS.MODE])
    if mode == NAV_STAB or inp[NI.ARMED] < 0.5:
        st[NS.ENTERED] = 0.0
        return mode
    if st[NS.ENTERED] < 0.5:
        _enter(G, st, axes, inp)
    if mode == NAV_ALTCTL or mode == NAV_POSCTL:
        _manual(G, st, inp, dt, out)
    elif mode == NAV_OFFBOARD:
        _set_sp(out, inp[NI.OB_P], inp[NI.OB_P + 1], inp[NI.OB_P + 2], inp[NI.OB_V], inp[NI.OB_V + 1],
                inp[NI.OB_V + 2], inp[NI.OB_YAW] if math.isfinite(inp[NI.OB_YAW]) else inp[NI.YAW])
        for i in range(3):
            out[NO.SP + PSP.A + i] = inp[NI.OB_A + i]
    elif mode == NAV_TAKEOFF or mode == NAV_LOITER:
        _auto(G, lim, st, axes, inp, dt, out)
        if mode == NAV_TAKEOFF and st[NS.DONE] > 0.5:
            st[NS.MODE] = NAV_LOITER           # take-off done: Hold there (PX4's AUTO.TAKEOFF -> AUTO.LOITER)
            st[NS.HAS_TARGET] = 1.0            # ... at the take-off point itself, not where it has drifted
            st[NS.ENTERED] = 0.0
    elif mode == NAV_RTL:
        _rtl(G, lim, st, axes, inp, dt, out)
    elif mode == NAV_LAND:
        _land(G, st, inp, dt, out)
    return int(st[NS.MODE])


def set_mode(st: np.ndarray, mode: int) -> None:
    """Switch st to `mode` at the next step (its entry runs there, where the estimate is)."""
    st[NS.MODE] = mode
    st[NS.ENTERED] = 0.0


def set_target(st: np.ndarray, p: np.ndarray, yaw: float) -> None:
    """A guided target (DO_REPOSITION, a take-off altitude): flown to by the next Hold / take-off entry."""
    st[NS.TARGET:NS.TARGET + 3] = p
    st[NS.TARGET_YAW] = yaw
    st[NS.HAS_TARGET] = 1.0
