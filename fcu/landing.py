"""Landed or in the air: the multicopter land detector (PX4's land_detector), three stages with hysteresis.

PX4's `MulticopterLandDetector`: ground contact (low thrust and no vertical motion), then maybe landed (also
minimal thrust, no horizontal motion, no rotation), then landed, each held for a third of LNDMC_TRIG_TIME before
the next is believed; any stage failing puts the vehicle back in the air at once. A disarmed vehicle is landed.
The result is MAV_LANDED_STATE's ON_GROUND / IN_AIR, which EXTENDED_SYS_STATE carries and auto-disarm waits for.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.layout import VectorLayout, field

#: Parameters: LNDMC_Z_VEL_MAX 0.5 m/s, LNDMC_XY_VEL_MAX 1.5 m/s, LNDMC_ROT_MAX 20 deg/s, LNDMC_TRIG_TIME 1 s, the
#: low-thrust fraction of the way from MPC_THR_MIN to the hover thrust (0.3), MPC_THR_MIN.
LAND_GAINS = VectorLayout("LandGains", (field("vz_max"), field("vxy_max"), field("rot_max"), field("trig_time"),
                                        field("low_thrust"), field("thr_min")))
LG = LAND_GAINS.enum("LG")

#: State: the time each stage has held (s) and the verdict (1 landed).
LAND = VectorLayout("Land", (field("t_contact"), field("t_maybe"), field("t_landed"), field("landed", (), "flag")))
LD = LAND.enum("LD")

#: MAV_LANDED_STATE
ON_GROUND, IN_AIR = 1, 2


def gains(vz_max: float = 0.5, vxy_max: float = 1.5, rot_max_deg: float = 20.0, trig_time: float = 1.0,
          low_thrust: float = 0.3, thr_min: float = 0.12) -> np.ndarray:
    """The parameter vector, PX4's defaults."""
    return LAND_GAINS.pack(2, vz_max=vz_max, vxy_max=vxy_max, rot_max=math.radians(rot_max_deg),
                           trig_time=trig_time, low_thrust=low_thrust, thr_min=thr_min)


def start(landed: bool = True) -> np.ndarray:
    """The detector's state: landed (as at power-on) or in the air (a start in flight)."""
    t = 1e9 if landed else 0.0
    return LAND.pack(2, t_contact=t, t_maybe=t, t_landed=t, landed=1.0 if landed else 0.0)


@njit(cache=True)
def land_update(G: np.ndarray, x: np.ndarray, armed: bool, thrust: float, hover: float, v_W: np.ndarray,
                w_B: np.ndarray, dt: float) -> int:
    """One step of the detector (in place) from the collective thrust setpoint (fraction), the hover thrust, the
    velocity (world, m/s) and body rates (rad/s); returns MAV_LANDED_STATE ON_GROUND or IN_AIR."""
    if not armed:
        x[LD.T_CONTACT] = x[LD.T_MAYBE] = x[LD.T_LANDED] = 1e9
        x[LD.LANDED] = 1.0
        return ON_GROUND
    low = G[LG.THR_MIN] + (hover - G[LG.THR_MIN]) * G[LG.LOW_THRUST]
    vxy = math.hypot(v_W[0], v_W[1])
    rot = math.sqrt(w_B[0] * w_B[0] + w_B[1] * w_B[1] + w_B[2] * w_B[2])
    contact = abs(v_W[2]) < G[LG.VZ_MAX] and thrust < hover
    maybe = contact and thrust <= low and vxy < G[LG.VXY_MAX] and rot < G[LG.ROT_MAX]
    stage = G[LG.TRIG_TIME] / 3.0
    x[LD.T_CONTACT] = x[LD.T_CONTACT] + dt if contact else 0.0
    x[LD.T_MAYBE] = x[LD.T_MAYBE] + dt if (maybe and x[LD.T_CONTACT] >= stage) else 0.0
    x[LD.T_LANDED] = x[LD.T_LANDED] + dt if x[LD.T_MAYBE] >= stage else 0.0
    x[LD.LANDED] = 1.0 if x[LD.T_LANDED] >= stage else 0.0
    return ON_GROUND if x[LD.LANDED] >= 0.5 else IN_AIR
