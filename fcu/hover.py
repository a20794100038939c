"""The hover thrust, estimated in flight: the fraction of full thrust that holds the vehicle (PX4's hover-thrust EKF).

A payload changes the mass the rotors carry, so the position loop cannot take the hover thrust from the nominal
model. One state, the hover thrust h, as PX4's `ZeroOrderHoverThrustEkf` (`src/modules/mc_hover_thrust_estimator`):
the vertical acceleration predicted from the vertical thrust T_z is a_z = g T_z / h - g, a Kalman update per step
with an innovation gate, and a measurement noise learnt from the residual. One departure: the variance grows by
q^2 dt per step (a random walk whatever the rate) where PX4's grows by q^2 dt^2, which at this loop's 400 Hz would
leave a grasped payload's new hover thrust half found after 15 s. Symbols:

| symbol | meaning | unit |
|---|---|---|
| h, P | hover thrust, its variance | -, - |
| T_z | vertical component of the thrust setpoint (fraction of full) | - |
| a_z | measured vertical acceleration (world, up) | m/s^2 |
| H | d a_z / d h = -g T_z / h^2 | m/s^2 |
| R | the acceleration's noise variance (learnt, in [1, 400]) | (m/s^2)^2 |
| q | process noise of h, a random walk (HTE_HT_NOISE) | 1/sqrt(s) |
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.layout import VectorLayout, field

#: The estimator's state: h, its variance, the learnt noise variance R and the residual's low-pass.
HOVER = VectorLayout("HoverThrust", (field("h"), field("var"), field("acc_var"), field("res_lpf"),
                                     field("test_ratio")))
HV = HOVER.enum("HV")

#: Its parameters: process noise (HTE_HT_NOISE 0.0036), gate (HTE_ACC_GATE 3), the noise-learning time constant
#: (2 s), the bounds of h (MPC_THR_MIN 0.12 .. 0.9, as PX4's), gravity.
HOVER_GAINS = VectorLayout("HoverThrustGains", (field("noise"), field("gate"), field("tau"), field("h_min"),
                                                field("h_max"), field("g")))
HG = HOVER_GAINS.enum("HG")


def gains(noise: float = 0.0036, gate: float = 3.0, tau: float = 2.0, h_min: float = 0.12, h_max: float = 0.9,
          g: float = 9.81) -> np.ndarray:
    """The gain vector, PX4's defaults."""
    return HOVER_GAINS.pack(2, noise=noise, gate=gate, tau=tau, h_min=h_min, h_max=h_max, g=g)


def start(h0: float, err0: float = 0.1) -> np.ndarray:
    """The state at h0 with standard deviation err0 (HTE_HT_ERR_INIT 0.1), R = 5 (m/s^2)^2 as PX4's."""
    return HOVER.pack(2, h=h0, var=err0 * err0, acc_var=5.0, res_lpf=0.0, test_ratio=0.0)


@njit(cache=True)
def hover_update(G: np.ndarray, x: np.ndarray, thrust_z: float, acc_z: float, dt: float) -> bool:
    """One predict + update of the hover thrust from the step's vertical thrust and measured vertical acceleration
    (in place); returns whether the measurement passed the gate. A non-finite input changes nothing."""
    if not (math.isfinite(thrust_z) and math.isfinite(acc_z) and dt > 0.0) or thrust_z <= 0.0:
        return False
    g = G[HG.G]
    x[HV.VAR] += G[HG.NOISE] * G[HG.NOISE] * dt              # a random walk of q^2 per second (PX4: q^2 dt^2 a step)
    h = x[HV.H]
    H = -g * thrust_z / (h * h)
    innov = acc_z - (g * thrust_z / h - g)
    S = H * x[HV.VAR] * H + x[HV.ACC_VAR]
    ratio = innov * innov / (G[HG.GATE] * G[HG.GATE] * S)
    x[HV.TEST_RATIO] = ratio
    alpha = dt / (G[HG.TAU] + dt)                             # learn R from the residual (PX4's measurement noise)
    if ratio > 1.0:
        x[HV.ACC_VAR] = min(400.0, max(1.0, (1.0 - alpha) * x[HV.ACC_VAR] + alpha * innov * innov))
        return False
    K = x[HV.VAR] * H / S
    x[HV.H] = min(G[HG.H_MAX], max(G[HG.H_MIN], h + K * innov))
    x[HV.VAR] = max((1.0 - K * H) * x[HV.VAR], 1e-10)
    res = acc_z - (g * thrust_z / x[HV.H] - g)
    nb = res - x[HV.RES_LPF]
    x[HV.RES_LPF] = (1.0 - alpha) * x[HV.RES_LPF] + alpha * res
    x[HV.ACC_VAR] = min(400.0, max(1.0, (1.0 - alpha) * x[HV.ACC_VAR] + alpha * (nb * nb + H * x[HV.VAR] * H)))
    return True
