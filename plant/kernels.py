"""Compiled kernels: the state derivative and the RK4 step with contacts (thesis Ch. 2, Sec. 4.1); the mixer.

These are the hot path, compiled with numba (on-disk cache). They take only plain arrays; the validated public
interface is `plant.dynamics`. The articulated-body recursion is `plant.ab`; the contacts and joint stops after a
step are `plant.contact` and `plant.contact_solve`. The state vector's layout is `plant.state.STATE` (read here
through its IntEnum `X`).

Plant realism (`plant.realism`) enters the derivative in two places, each behind its flag in the packed options
`rp` (`plant.realism.config.pack`): the mixer with rotor efficiencies eta (faults) and the drag wrench on f0 from
the air-relative velocity (drag; the wind acts only through it). With a flag off the arithmetic is the thesis'
plant's, operation for operation (no added zeros), so a flight with realism off is the same to the bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant import contact as _contact
from plant import contact_solve as _solve
from plant.ab import ab_kernel
from plant.frames import R_from_quat
from plant.realism import config as RC
from plant.realism.drag import air_velocity_B, drag_wrench
from plant.realism.faults import mixer_eta
from plant.state import X

_F_DRAG = RC.OFF_FLAGS + RC.F_DRAG          # the realism flags the derivative reads
_F_FAULTS = RC.OFF_FLAGS + RC.F_FAULTS


@njit(cache=True)
def mixer(rotor: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """Collective thrust and body moments from rotor speeds, out = [Mx, My, Mz, T]. Thesis Eqs. (2.41)-(2.44).

    rotor = [b, d, K_d, I_r, k_i, omega_max]; omega in rad/s; out in N m and N (body frame).
    """
    b, d, kd = rotor[0], rotor[1], rotor[2]
    s1, s2, s3, s4 = omega[0] * omega[0], omega[1] * omega[1], omega[2] * omega[2], omega[3] * omega[3]
    out[0] = d * b * (s4 - s2)                # Eq. (2.42)
    out[1] = d * b * (s3 - s1)                # Eq. (2.43)
    out[2] = kd * (s1 - s2 + s3 - s4)         # Eq. (2.44)
    out[3] = b * (s1 + s2 + s3 + s4)          # Eq. (2.41)


@njit(cache=True)
def mixer_inverse(rotor: np.ndarray, wrench: np.ndarray, out: np.ndarray) -> int:
    """Rotor speed commands for [Mx, My, Mz, T], clipped to omega^2 >= 0 and omega <= omega_max.

    The inverse of Eqs. (2.41)-(2.44). Returns the number of rotors that had to be clipped (a saturation).
    """
    b, d, kd, wmax = rotor[0], rotor[1], rotor[2], rotor[5]
    mx, my, mz, t = wrench[0], wrench[1], wrench[2], wrench[3]
    sq = np.empty(4)
    sq[0] = t / (4.0 * b) - my / (2.0 * d * b) + mz / (4.0 * kd)
    sq[1] = t / (4.0 * b) - mx / (2.0 * d * b) - mz / (4.0 * kd)
    sq[2] = t / (4.0 * b) + my / (2.0 * d * b) + mz / (4.0 * kd)
    sq[3] = t / (4.0 * b) + mx / (2.0 * d * b) - mz / (4.0 * kd)
    clipped = 0
    for i in range(4):
        s = sq[i]
        if not (s >= 0.0):      # also catches NaN
            s = 0.0
            clipped += 1
        w = math.sqrt(s)
        if w > wmax:
            w = wmax
            clipped += 1
        out[i] = w
    return clipped


@njit(cache=True)
def gyro_torque(rotor: np.ndarray, w_B: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """Gyroscopic torque Ga = sum_i I_r (Omega x e_z) (-1)^(i+1) omega_i, N m, body frame. Thesis Eq. (2.40).

    (The spin directions implied here and by Eq. 2.44 disagree; the effect is ~1e-3 N m. Implemented as written.)
    """
    s = rotor[3] * (omega[0] - omega[1] + omega[2] - omega[3])
    out[0] = w_B[1] * s          # (Omega x e_z) = [q, -p, 0]
    out[1] = -w_B[0] * s
    out[2] = 0.0


@njit(cache=True)
def deriv_kernel(I6, R0, p, I_pay, rotor, arm_act, g, x, omega_c, tau_c, delta, rp, wind_W, eta, xdot):
    """Time derivative of the full state with commands held. Eqs. (2.37)-(2.44), (4.1), (4.2).

    omega_c rotor speed commands (rad/s, already clipped), tau_c joint torque commands (N m, clipped),
    delta the additive moment uncertainty on the body (N m, body, Eq. 4.4). rp: the packed realism options
    (`plant.realism.config.pack`); wind_W: the air's velocity (m/s, world NWU) and eta: the rotors' efficiencies,
    both held over the step (read only when rp says drag, faults). Writes xdot.
    """
    n = (x.shape[0] - X.SIZE) // X.SIZE_N
    iq, iqd, iom = X.Q, X.Q_DOT + X.Q_DOT_N * n, X.OMEGA + X.OMEGA_N * n
    itau, itaud = X.TAU + X.TAU_N * n, X.TAU_DOT + X.TAU_DOT_N * n
    qt = x[X.QUAT:X.QUAT + 4]
    w_B = x[X.W_B:X.W_B + 3]
    om = x[iom:iom + 4]
    R = R_from_quat(qt)
    g_B = np.empty(3)
    for r in range(3):
        g_B[r] = -g * R[2, r]                                     # 0RI Iag, Eq. (2.19); 0RI = R_WB^T
    mt = np.empty(4)
    if rp[_F_FAULTS] != 0.0:
        mixer_eta(rotor, om, eta, mt)                              # Eqs. (2.41)-(2.44), rotor i's share x eta_i
    else:
        mixer(rotor, om, mt)
    ga = np.empty(3)
    gyro_torque(rotor, w_B, om, ga)
    f0 = np.empty(6)
    for r in range(3):
        f0[r] = mt[r] - ga[r] + delta[r]                           # Eq. (2.33) with Delta (Eq. 3.35)
    f0[3], f0[4], f0[5] = 0.0, 0.0, mt[3]
    if rp[_F_DRAG] != 0.0:                                         # drag [M; F] about the body origin, body frame
        v_air = np.empty(3)
        air_velocity_B(qt, x[X.V_W:X.V_W + 3], wind_W, v_air)
        dw = np.empty(6)
        drag_wrench(rp[RC.OFF_DRAG:RC.OFF_DRAG + RC.DRAG_SIZE], v_air, w_B, om, dw)
        for r in range(6):
            f0[r] += dw[r]
    a0 = np.empty(6)
    qdd = np.empty(n)
    Is = np.empty((6, 6))
    bs = np.empty(6)
    ab_kernel(I6, R0, p, I_pay, w_B, g_B, x[iq:iq + n], x[iqd:iqd + n], x[itau:itau + n], f0, a0, qdd, Is, bs)
    for r in range(3):
        xdot[X.P_W + r] = x[X.V_W + r]
        xdot[X.V_W + r] = R[r, 0] * a0[3] + R[r, 1] * a0[4] + R[r, 2] * a0[5]
        xdot[X.W_B + r] = a0[r]
    w, qx, qy, qz = qt[0], qt[1], qt[2], qt[3]
    p_, q_, r_ = w_B[0], w_B[1], w_B[2]
    xdot[X.QUAT + 0] = 0.5 * (-qx * p_ - qy * q_ - qz * r_)       # q_dot = 1/2 q (x) [0, w_B]
    xdot[X.QUAT + 1] = 0.5 * (w * p_ + qy * r_ - qz * q_)
    xdot[X.QUAT + 2] = 0.5 * (w * q_ + qz * p_ - qx * r_)
    xdot[X.QUAT + 3] = 0.5 * (w * r_ + qx * q_ - qy * p_)
    kr = rotor[4] / rotor[3]
    for i in range(4):
        xdot[iom + i] = -kr * (om[i] - omega_c[i])                 # Eq. (4.1): w_dot = -(k_i/I_r)(w - w_c)
    wn, zt = arm_act[0], arm_act[1]
    for i in range(n):
        xdot[iq + i] = x[iqd + i]
        xdot[iqd + i] = qdd[i]
        xdot[itau + i] = x[itaud + i]
        xdot[itaud + i] = wn * wn * (tau_c[i] - x[itau + i]) - 2.0 * zt * wn * x[itaud + i]   # Eq. (4.2)


@njit(cache=True)
def rk4_kernel(I6, R0, p, I_pay, rotor, arm_act, g, cp, ground, x, omega_c, tau_c, delta3, rp, wind_W, eta, dt,
               xout):
    """One fixed RK4 step of dt with commands held (zero-order hold); delta3 = Delta at t, t+dt/2, t+dt.

    rp, wind_W, eta: the realism options, the wind and the rotor efficiencies, held over the step (`deriv_kernel`).

    Renormalises the quaternion. Then the contacts (`plant.contact_solve.resolve`, options cp:
    `plant.model.Model.contact`):
    with `ground`, the landing gear, the rotor hubs, the links' tips and a held payload meet the ground at z = 0
    (inelastic impulses with friction, penetration projected out); at any height the joints meet their stops. A step
    that starts near neither (`plant.contact.near`) is the free-flight step, untouched; one that starts near them
    is taken as `plant.contact.SUBSTEPS` sub-steps, each with its contacts (Delta interpolated linearly between the
    three given), so that a link whipped by an impact is integrated finely enough to keep its energy. Returns 1 with
    a point on the ground, 0 without, -1 if the new state is not finite (the step diverged).
    """
    if not _contact.near(I_pay, ground, cp, x):
        if _rk4_free(I6, R0, p, I_pay, rotor, arm_act, g, x, omega_c, tau_c, delta3, rp, wind_W, eta, dt, xout) < 0:
            return -1                                              # diverged: the caller raises
        return _solve.resolve(I6, R0, p, I_pay, g, ground, cp, xout)
    ns = _contact.SUBSTEPS
    xa = x.copy()
    d3 = np.empty((3, 3))
    contact = 0
    for j in range(ns):
        for a in range(3):
            f = (j + 0.5 * a) / ns                                  # the sub-step's stage times, 0..1 of the step
            for r in range(3):
                if f <= 0.5:
                    d3[a, r] = delta3[0, r] + 2.0 * f * (delta3[1, r] - delta3[0, r])
                else:
                    d3[a, r] = delta3[1, r] + (2.0 * f - 1.0) * (delta3[2, r] - delta3[1, r])
        if _rk4_free(I6, R0, p, I_pay, rotor, arm_act, g, xa, omega_c, tau_c, d3, rp, wind_W, eta, dt / ns,
                     xout) < 0:
            return -1
        contact = _solve.resolve(I6, R0, p, I_pay, g, ground, cp, xout)
        for i in range(xa.shape[0]):
            xa[i] = xout[i]
    return contact


@njit(cache=True)
def _rk4_free(I6, R0, p, I_pay, rotor, arm_act, g, x, omega_c, tau_c, delta3, rp, wind_W, eta, dt, xout) -> int:
    """The free RK4 step of `rk4_kernel` (no contact), quaternion renormalised: 0, or -1 if not finite."""
    m = x.shape[0]
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    xt = np.empty(m)
    deriv_kernel(I6, R0, p, I_pay, rotor, arm_act, g, x, omega_c, tau_c, delta3[0], rp, wind_W, eta, k1)
    for i in range(m):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    deriv_kernel(I6, R0, p, I_pay, rotor, arm_act, g, xt, omega_c, tau_c, delta3[1], rp, wind_W, eta, k2)
    for i in range(m):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    deriv_kernel(I6, R0, p, I_pay, rotor, arm_act, g, xt, omega_c, tau_c, delta3[1], rp, wind_W, eta, k3)
    for i in range(m):
        xt[i] = x[i] + dt * k3[i]
    deriv_kernel(I6, R0, p, I_pay, rotor, arm_act, g, xt, omega_c, tau_c, delta3[2], rp, wind_W, eta, k4)
    for i in range(m):
        xout[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    nq = math.sqrt(xout[X.QUAT] ** 2 + xout[X.QUAT + 1] ** 2 + xout[X.QUAT + 2] ** 2 + xout[X.QUAT + 3] ** 2)
    for i in range(4):
        xout[X.QUAT + i] /= nq
    for i in range(m):
        if not math.isfinite(xout[i]):
            return -1
    return 0


@njit(cache=True)
def plant_step_kernel(I6, R0, p, I_pay, rotor, arm_act, g, cp, ground, x, omega_c, tau_c, delta3, rp, wind_W, eta,
                      dt, xout, info):
    """`rk4_kernel` with the commands clipped first: omega_c to [0, omega_max], tau_c to [-tau_max, tau_max].

    info (int64[3]) gets [contact (1/0, -1 diverged), rotor commands clipped, joint commands clipped]. A NaN
    command is passed on unclipped (and the step then diverges): callers check finiteness.
    """
    wmax, tmax = rotor[5], arm_act[2]
    wc = np.empty(4)
    sat_r = 0
    for i in range(4):
        w = omega_c[i]
        if w < 0.0:
            w = 0.0
            sat_r += 1
        elif w > wmax:
            w = wmax
            sat_r += 1
        wc[i] = w
    n = tau_c.shape[0]
    tc = np.empty(n)
    sat_j = 0
    for i in range(n):
        t = tau_c[i]
        if t > tmax:
            t = tmax
            sat_j += 1
        elif t < -tmax:
            t = -tmax
            sat_j += 1
        tc[i] = t
    info[0] = rk4_kernel(I6, R0, p, I_pay, rotor, arm_act, g, cp, ground, x, wc, tc, delta3, rp, wind_W, eta, dt,
                         xout)
    info[1] = sat_r
    info[2] = sat_j


@njit(cache=True)
def specific_force(x: np.ndarray, x_prev: np.ndarray, dt: float, g: float, out: np.ndarray) -> None:
    """Accelerometer reading of state x (m/s^2, body FLU): R_WB^T (a_W - g_W), a_W = (v_W - v_W,prev) / dt.

    x_prev: the state one step of dt earlier (only its velocity is read). g_W = [0, 0, -g] (world NWU).
    """
    R = R_from_quat(x[X.QUAT:X.QUAT + 4])
    a0 = (x[X.V_W] - x_prev[X.V_W]) / dt
    a1 = (x[X.V_W + 1] - x_prev[X.V_W + 1]) / dt
    a2 = (x[X.V_W + 2] - x_prev[X.V_W + 2]) / dt + g
    for r in range(3):
        out[r] = R[0, r] * a0 + R[1, r] * a1 + R[2, r] * a2


# Last: plant.contact builds on ab_kernel; rk4_kernel reads it as a module attribute, which numba resolves when it
# compiles.
