"""Compiled kernels: the articulated-body recursion, the state derivative and the RK4 step (thesis Ch. 2, Sec. 4.1).

These are the hot path, compiled with numba (on-disk cache). They take only plain arrays; the validated public
interface is `plant.dynamics`. Spatial vectors are rotational-first: motion [w; v], force [N; F] (Eqs. 2.2-2.3).

| symbol | meaning | equation |
|---|---|---|
| X_i = iX(i-1) | motion transform [[R, 0], [R p~^T, R]] | 2.6 |
| zeta_i | Coriolis/centripetal acceleration of link i | 2.23 |
| beta_i | velocity-product bias force -[w x I w; w x (w x h)] | 2.20, 2.24 |
| n_i, m*_i, N_i | I*_i phi, phi^T I*_i phi, I*_i - n m*^-1 n^T | 2.25-2.27 |
| tau*_i | phi^T beta*_i + tau_i | 2.28 |
| I*_i, beta*_i | articulated inertia and bias force | 2.29-2.30 |
| a'_i | biased acceleration a_i - [0; ag] | 2.7, 2.31-2.36 |

The state vector's layout is `plant.state.STATE` (read here through its IntEnum `X`).

Plant realism (`plant.realism`) enters the derivative in two places, each behind its flag in the packed options
`rp` (`plant.realism.config.pack`): the mixer with rotor efficiencies eta (faults) and the drag wrench on f0 from
the air-relative velocity (drag; the wind acts only through it). With a flag off the arithmetic is the thesis'
plant's, operation for operation (no added zeros), so a flight with realism off is the same to the bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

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
def _bias(I: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """beta = -[w x (I_o w); w x (w x h)] for a spatial inertia I about the link origin. Eqs. (2.20), (2.24)."""
    Iw0 = I[0, 0] * w[0] + I[0, 1] * w[1] + I[0, 2] * w[2]
    Iw1 = I[1, 0] * w[0] + I[1, 1] * w[1] + I[1, 2] * w[2]
    Iw2 = I[2, 0] * w[0] + I[2, 1] * w[1] + I[2, 2] * w[2]
    out[0] = -(w[1] * Iw2 - w[2] * Iw1)
    out[1] = -(w[2] * Iw0 - w[0] * Iw2)
    out[2] = -(w[0] * Iw1 - w[1] * Iw0)
    hx, hy, hz = I[2, 4], I[0, 5], I[1, 3]       # h~ is the upper-right block
    c0 = w[1] * hz - w[2] * hy
    c1 = w[2] * hx - w[0] * hz
    c2 = w[0] * hy - w[1] * hx
    out[3] = -(w[1] * c2 - w[2] * c1)
    out[4] = -(w[2] * c0 - w[0] * c2)
    out[5] = -(w[0] * c1 - w[1] * c0)


@njit(cache=True)
def _cholesky_solve6(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """Solve A x = b for a symmetric positive definite 6x6 A (the articulated inertia I*_0)."""
    L = np.zeros((6, 6))
    for j in range(6):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, 6):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    y = np.empty(6)
    for i in range(6):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def ab_kernel(I6, R0, p, I_pay, w0, g_B, q, qd, tau, f0, a0_out, qdd_out, Istar0_out, bstar0_out):  # noqa: C901
    """Articulated-body forward dynamics of the floating base + N revolute links. Thesis Eqs. (2.19)-(2.37).

    I6 (N+1,6,6) link spatial inertias about their origins, R0 (N,3,3) constant part of iR(i-1), p (N,3) origins,
    I_pay (6,6) payload spatial inertia added to the last link (zeros: none), w0 body rate (rad/s, body),
    g_B gravity in body coordinates 0RI Iag (m/s^2), q/qd/tau joint angles, rates, torques, f0 body wrench
    [N; F] (N m, N, body). Writes a0 = [w_dot; classical linear acceleration of the body origin] (body frame),
    the joint accelerations, I*_0 and beta*_0.
    """
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    X = np.zeros((n, 6, 6))
    zeta = np.zeros((n, 6))
    beta = np.empty((n + 1, 6))
    w = np.empty((n + 1, 3))
    nvec = np.empty((n, 6))
    mstar = np.empty(n)
    taustar = np.empty(n)

    # Step 1: forward kinematics, Eqs. (2.19)-(2.24).
    w[0, 0], w[0, 1], w[0, 2] = w0[0], w0[1], w0[2]
    _bias(I6[0], w[0], beta[0])                                   # Eq. (2.20)
    Ilast = np.empty((6, 6))
    for i in range(n):
        c, s = math.cos(q[i]), math.sin(q[i])
        Ri = R[i]
        for col in range(3):                                       # iR(i-1) = C(q_i) R0_i, Eqs. (2.14)-(2.15)
            Ri[0, col] = c * R0[i, 0, col] + s * R0[i, 1, col]
            Ri[1, col] = -s * R0[i, 0, col] + c * R0[i, 1, col]
            Ri[2, col] = R0[i, 2, col]
        wp = w[i]
        pi = p[i]
        Rw0 = Ri[0, 0] * wp[0] + Ri[0, 1] * wp[1] + Ri[0, 2] * wp[2]
        Rw1 = Ri[1, 0] * wp[0] + Ri[1, 1] * wp[1] + Ri[1, 2] * wp[2]
        Rw2 = Ri[2, 0] * wp[0] + Ri[2, 1] * wp[1] + Ri[2, 2] * wp[2]
        w[i + 1, 0], w[i + 1, 1], w[i + 1, 2] = Rw0, Rw1, Rw2 + qd[i]  # Eq. (2.21), rotational part
        # zeta_i (Eq. 2.23): [w_i x (qd_i z_i); iR(i-1) (w_(i-1) x (w_(i-1) x p_i))]
        zeta[i, 0] = Rw1 * qd[i]
        zeta[i, 1] = -Rw0 * qd[i]
        c0 = wp[1] * pi[2] - wp[2] * pi[1]
        c1 = wp[2] * pi[0] - wp[0] * pi[2]
        c2 = wp[0] * pi[1] - wp[1] * pi[0]
        d0 = wp[1] * c2 - wp[2] * c1
        d1 = wp[2] * c0 - wp[0] * c2
        d2 = wp[0] * c1 - wp[1] * c0
        for r in range(3):
            zeta[i, 3 + r] = Ri[r, 0] * d0 + Ri[r, 1] * d1 + Ri[r, 2] * d2
        # X_i = [[R, 0], [R p~^T, R]] (Eq. 2.6); R p~^T = -R p~
        Xi = X[i]
        for r in range(3):
            for col in range(3):
                Xi[r, col] = Ri[r, col]
                Xi[3 + r, 3 + col] = Ri[r, col]
            # row r of -R p~ : -(R[r,:] @ p~)
            Xi[3 + r, 0] = -(Ri[r, 1] * pi[2] - Ri[r, 2] * pi[1])
            Xi[3 + r, 1] = -(-Ri[r, 0] * pi[2] + Ri[r, 2] * pi[0])
            Xi[3 + r, 2] = -(Ri[r, 0] * pi[1] - Ri[r, 1] * pi[0])
        if i == n - 1:
            for r in range(6):
                for col in range(6):
                    Ilast[r, col] = I6[n, r, col] + I_pay[r, col]
            _bias(Ilast, w[i + 1], beta[i + 1])                    # Eq. (2.24), payload on the last link
        else:
            _bias(I6[i + 1], w[i + 1], beta[i + 1])

    # Step 2: backward recursion, Eqs. (2.25)-(2.30); tip force f_N = 0.
    Istar = Ilast.copy()
    bstar = beta[n].copy()
    N = np.empty((6, 6))
    NX = np.empty((6, 6))
    tmp = np.empty(6)
    for i in range(n - 1, -1, -1):
        for r in range(6):
            nvec[i, r] = Istar[r, 2]                               # Eq. (2.25), phi = e_3
        mstar[i] = Istar[2, 2]                                     # Eq. (2.26)
        taustar[i] = bstar[2] + tau[i]                             # Eq. (2.28)
        inv_m = 1.0 / mstar[i]
        for r in range(6):
            for col in range(6):
                N[r, col] = Istar[r, col] - nvec[i, r] * nvec[i, col] * inv_m   # Eq. (2.27)
        for r in range(6):
            s = bstar[r] - nvec[i, r] * taustar[i] * inv_m
            for k in range(6):
                s -= N[r, k] * zeta[i, k]
            tmp[r] = s
        Xi = X[i]
        for r in range(6):
            for col in range(6):
                s = 0.0
                for k in range(6):
                    s += N[r, k] * Xi[k, col]
                NX[r, col] = s
        Ipar = I6[i]
        for r in range(6):
            for col in range(6):
                s = Ipar[r, col]
                for k in range(6):
                    s += Xi[k, r] * NX[k, col]
                Istar[r, col] = s                                  # Eq. (2.29)
        bpar = beta[i]
        for r in range(6):
            s = bpar[r]
            for k in range(6):
                s += Xi[k, r] * tmp[k]
            bstar[r] = s                                           # Eq. (2.30)

    # Step 3: forward accelerations, Eqs. (2.31)-(2.36).
    for r in range(6):
        Istar0_out[r, :] = Istar[r, :]
        bstar0_out[r] = bstar[r]
        tmp[r] = f0[r] + bstar[r]
    ap = np.empty(6)
    _cholesky_solve6(Istar, tmp, ap)                               # Eq. (2.31)
    for r in range(3):
        a0_out[r] = ap[r]
        a0_out[3 + r] = ap[3 + r] + g_B[r]                         # Eq. (2.32)
    a = np.empty(6)
    for i in range(n):
        Xi = X[i]
        for r in range(6):
            s = zeta[i, r]
            for k in range(6):
                s += Xi[r, k] * ap[k]
            a[r] = s                                               # Eq. (2.34)
        s = taustar[i]
        for r in range(6):
            s -= nvec[i, r] * a[r]
        qdd = s / mstar[i]                                         # Eq. (2.35)
        qdd_out[i] = qdd
        for r in range(6):
            ap[r] = a[r]
        ap[2] += qdd                                               # Eq. (2.36)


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

    Renormalises the quaternion. Then the contacts (`plant.contact.resolve`, options cp: `plant.model.Model.contact`):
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
        return _contact.resolve(I6, R0, p, I_pay, g, ground, cp, xout)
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
        contact = _contact.resolve(I6, R0, p, I_pay, g, ground, cp, xout)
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
from plant import contact as _contact  # noqa: E402
