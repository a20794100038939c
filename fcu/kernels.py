"""Compiled control core: cascaded sliding-mode attitude control, adaptive NN, arm PID, thrust (thesis Ch. 3).

`control_kernel` computes one control step from the thesis' blocks, each its own compiled function: the attitude
command (with the safety envelope's tilt limit), the outer loop, beta*part, the inner loop, the NN and its
supervisor, the thrust, the mixer, the arm PID and the failure detector. Plain arrays only (numba, on-disk cache);
the vectors' layouts are `fcu.layouts` (GI, S, M, T, D) and the typed interface is `fcu.controller`. Symbols
(thesis frames: world z up, body z up):

| symbol | meaning | unit | equation |
|---|---|---|---|
| varphi, varphi_c | Euler angles (phi, theta, psi), their command | rad | 3.9 |
| e1, sigma1 | Euler error (yaw wrapped), outer sliding variable e1 + Lambda1 int e1 | rad | 3.9, 3.13 |
| Omega_c | body-rate command Q^-1 [varphi_c_dot - Lambda1 e1 - Kp1 sigma1 - Ks1 sat(sigma1)] | rad/s | 3.16 |
| Omega_c_dot | its analytic derivative d/dt(Q^-1) r + Q^-1 r_dot | rad/s^2 | (3.16) differentiated |
| e2, sigma2 | body-rate error, inner sliding variable e2 + Lambda2 int e2 | rad/s | 3.17, 3.21 |
| u | I0 [Omega_c_dot - Lambda2 e2 - Kp2 sigma2 - Ks2 sat(sigma2)] - beta*part | N m | 3.24 |
| beta*part | upper three elements of beta*_0 of the nominal AB model (no payload) | N m | 2.30, 3.2 |
| X, A, W, V | NN input [1, Omega, Omega_c], hidden [1, A(V^T X)], weights (4x3), (7x3) | - | 3.38-3.40 |
| u_NN | u - W^T A(V^T X) | N m | 3.43 |
| u_arm | -Kp q~ - Kd q~_dot - Ki int q~ + zeta0 | N m | 3.32 |
| sat | (2/pi) atan(sigma/eps), replaces sign() | - | Sec. 4.1 |
| V3m, rho | 1/2 (sigma1'sigma1 + sigma2'sigma2), the measurable part of V3; d ln V3m / dt | -, 1/s | 3.46, 3.55 |
| gap | ||varphi_raw - varphi_c||: the part of a step the command filter has yet to deliver | rad | - |

Departures and approximations, each on purpose: sign() -> atan (Sec. 4.1, against chattering); I*_0 part ~ I0
(Assumption 1) and no gyroscopic compensation (Assumption 2), as the thesis; the leakage term of Eq. (3.44) is
subtracted on both weights (the transcript's "+kappa gamma W" is a sign slip: added, it diverges); "- -Kp1" in
Eq. (3.16) is a misprint for "- Kp1". Beyond the thesis: a supervisor (`supervise`) switches the NN off, latched,
when its Lyapunov guarantee visibly fails, and a non-finite NN does the same; (NN_SAT_FREEZE) the weights are not
updated on a step whose rotor commands the mixer clipped; and the safety envelope (SAF_*) limits the target's tilt
and cuts the motors of a vehicle that has lost control. With CTL_MODE 1 the robust law (`fcu.robust`) replaces the
thesis' attitude law between the shared blocks; CTL_MODE 0 is the thesis' law bit for bit, whatever the RB_* values.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fcu.layouts import GI, D, M, S, T
from plant.frames import Q_inverse, Q_matrix, euler_from_quat, wrap_pi
from plant.hil.contract import core_vector, encode_controls
from plant.kernels import ab_kernel, mixer_inverse

# --- why the adaptive term was switched off (latched in S.FALLBACK_REASON, reported in D.FALLBACK_REASON) -------
FB_NONE, FB_NONFINITE, FB_GROWTH, FB_BOUND, FB_ATTITUDE = 0, 1, 2, 3, 4

# --- why the envelope cut the motors (latched in S.CUT, reported in D.CUT) ---------------------------------------
CUT_NONE, CUT_TILT, CUT_CRASH = 0, 1, 2


@njit(cache=True)
def sat(x: float, eps: float) -> float:
    """(2/pi) atan(x/eps): the smooth sign() of Sec. 4.1."""
    return (2.0 / math.pi) * math.atan(x / eps)


@njit(cache=True)
def sat_dot(x: float, eps: float) -> float:
    """d sat / dx."""
    r = x / eps
    return (2.0 / math.pi) / (eps * (1.0 + r * r))


@njit(cache=True)
def sigmoid(x: float) -> float:
    """A(x) = 1 / (1 + e^-x), Eq. (3.38)."""
    return 1.0 / (1.0 + math.exp(-x))


@njit(cache=True)
def _finite(a: np.ndarray) -> bool:
    for v in a.ravel():
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A @ x for small matrices (plain loops: no BLAS call)."""
    m, k = A.shape
    y = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(k):
            acc += A[i, j] * x[j]
        y[i] = acc
    return y


@njit(cache=True)
def _mtv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A.T @ x for small matrices."""
    m, k = A.shape
    y = np.zeros(k)
    for j in range(k):
        acc = 0.0
        for i in range(m):
            acc += A[i, j] * x[i]
        y[j] = acc
    return y


@njit(cache=True)
def body_z(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """World coordinates of the body z axis for 3-2-1 Euler angles (third column of R_WB = 0RI^T, Eq. 2.13)."""
    cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), \
        math.sin(psi)
    out[0] = cf * st * cp + sf * sp
    out[1] = cf * st * sp - sf * cp
    out[2] = cf * ct


@njit(cache=True)
def limit_tilt(eul: np.ndarray, tilt_max: float, out: np.ndarray) -> bool:
    """An attitude target (3-2-1 Euler, rad) with its tilt limited to tilt_max (rad); True if it was limited.

    Tilt: the angle between the target's body z axis and the world z axis, acos(cos phi cos theta). Beyond
    tilt_max, the body z axis is turned towards the vertical in its own vertical plane to tilt_max and the
    attitude rebuilt from it and the target's yaw (PX4's limitTilt and bodyzToAttitude). Within the limit, out
    is eul unchanged (bit for bit).
    """
    for i in range(3):
        out[i] = eul[i]
    if math.cos(eul[0]) * math.cos(eul[1]) >= math.cos(tilt_max):
        return False
    psi = eul[2]
    z = np.empty(3)
    body_z(eul[0], eul[1], psi, z)
    h = math.sqrt(z[0] * z[0] + z[1] * z[1])
    cp, sp = math.cos(psi), math.sin(psi)
    d0, d1 = (z[0] / h, z[1] / h) if h > 1e-12 else (cp, sp)     # upside down: tilt towards the nose
    sa, ca = math.sin(tilt_max), math.cos(tilt_max)
    zc = np.array([sa * d0, sa * d1, ca])
    bx = np.array([cp * zc[2], sp * zc[2], -sp * zc[1] - cp * zc[0]])   # [-sin psi, cos psi, 0] x zc
    nb = math.sqrt(bx[0] * bx[0] + bx[1] * bx[1] + bx[2] * bx[2])
    if nb < 1e-12:                                       # zc horizontal along the yaw's y axis (tilt_max 90 deg)
        bx[0], bx[1], bx[2], nb = cp, sp, 0.0, 1.0
    for i in range(3):
        bx[i] /= nb
    by2 = zc[0] * bx[1] - zc[1] * bx[0]                  # (zc x bx)[2]
    out[0] = math.atan2(by2, zc[2])
    out[1] = -math.asin(max(-1.0, min(1.0, bx[2])))
    out[2] = math.atan2(bx[1], bx[0])
    return True


# --- the blocks of one control step -------------------------------------------------------------------------------

@njit(cache=True)
def attitude_command(G, s, s_out, tgt, eul, raw, pc, pcd, pcdd, dfil) -> tuple[bool, bool]:
    """The attitude command the loops track: pc, pcd, pcdd (rad, rad/s, rad/s^2), and dfil = raw - filtered (rad).

    raw gets the target, its tilt limited by the safety envelope (identical within the limit). A filtered target
    goes through the first-order filter (which starts at the measured attitude eul), an unfiltered one is used as
    given with its analytic derivatives. Returns (filtered, tilt limited).
    """
    for i in range(3):
        raw[i] = tgt[T.EULER + i]
    clamped = False
    if G[GI.SAF_EN] >= 0.5:
        clamped = limit_tilt(raw, G[GI.SAF_TILT_MAX], raw)
    tau_f = G[GI.SMC_TAU_F]
    filtered = tgt[T.FILTERED] >= 0.5
    if filtered and s[S.FILTER_INIT] < 0.5:
        for i in range(3):
            s_out[S.EULER_FILTERED + i] = eul[i]          # the filter starts at the measured attitude
    for i in range(3):
        if filtered:
            pf = s_out[S.EULER_FILTERED + i]
            d = raw[i] - pf
            if i == 2:
                d = wrap_pi(d)
            dfil[i] = d
            pc[i] = pf
            pcd[i] = d / tau_f                            # varphi_c_dot of the filter
            pcdd[i] = -pcd[i] / tau_f                     # between jumps of the raw command
        else:
            dfil[i] = 0.0
            pc[i] = raw[i]
            pcd[i] = 0.0 if clamped else tgt[T.EULER_DOT + i]     # a limited target is not the analytic path
            pcdd[i] = 0.0 if clamped else tgt[T.EULER_DDOT + i]
    return filtered, clamped


@njit(cache=True)
def outer_loop(G, g_lam, g_kp, g_ks, eps, r_max, s, eul, w, pc, pcd, pcdd, e1, sigma1) -> tuple[np.ndarray, np.ndarray]:
    """Body-rate command Omega_c and its analytic derivative (rad/s, rad/s^2). Eqs. (3.9)-(3.16).

    Gains G[g_lam + i] (Lambda1), G[g_kp + i] (Kp1), G[g_ks + i] (Ks1), i over the Euler axes (GI members: the
    thesis' SMC_* or the robust law's RB_*), eps the atan's width. r_max (rad/s) bounds the yaw Euler-rate
    command r_psi (r_psi_dot = 0 while bounded; the thesis' law passes inf: no bound). Writes e1 (yaw wrapped) and
    sigma1. Omega_c_dot = d/dt(Q^-1) r + Q^-1 r_dot with e1_dot = Q Omega - varphi_c_dot.
    """
    r = np.empty(3)
    for i in range(3):
        e1[i] = eul[i] - pc[i]                                                      # Eq. (3.9)
    e1[2] = wrap_pi(e1[2])
    for i in range(3):
        lam, kp, ks = G[g_lam + i], G[g_kp + i], G[g_ks + i]
        sigma1[i] = e1[i] + lam * s[S.INT_E1 + i]                                   # Eq. (3.13)
        r[i] = pcd[i] - lam * e1[i] - kp * sigma1[i] - ks * sat(sigma1[i], eps)
    yaw_bounded = abs(r[2]) > r_max
    if yaw_bounded:
        r[2] = r_max if r[2] > 0.0 else -r_max
    sf, cf = math.sin(eul[0]), math.cos(eul[0])
    st, ct = math.sin(eul[1]), math.cos(eul[1])
    Qi = Q_inverse(eul[0], eul[1])
    Oc = _mv(Qi, r)                                                                   # Eq. (3.16)
    eul_dot = _mv(Q_matrix(eul[0], eul[1]), w)                                         # Eq. (2.38)
    rd = np.empty(3)
    for i in range(3):
        lam, kp, ks = G[g_lam + i], G[g_kp + i], G[g_ks + i]
        e1d = eul_dot[i] - pcd[i]
        s1d = e1d + lam * e1[i]                                                     # Eq. (3.14)
        rd[i] = pcdd[i] - lam * e1d - kp * s1d - ks * sat_dot(sigma1[i], eps) * s1d
    if yaw_bounded:
        rd[2] = 0.0
    fd, td = eul_dot[0], eul_dot[1]
    dQi = np.array([[0.0, 0.0, -ct * td],
                    [0.0, -sf * fd, cf * ct * fd - sf * st * td],
                    [0.0, -cf * fd, -sf * ct * fd - cf * st * td]])
    return Oc, _mv(dQi, r) + _mv(Qi, rd)


@njit(cache=True)
def nominal_ab(I6, R0, p, w, q, qd, tau) -> tuple[np.ndarray, np.ndarray]:
    """I*_0 (6x6) and beta*_0 (6) of the nominal AB model (no payload) at the measured state. Eqs. (2.29)-(2.30).

    Neither depends on gravity or the base wrench, so both are zero here.
    """
    a0 = np.empty(6)
    qdd = np.empty(q.shape[0])
    Is = np.empty((6, 6))
    bs = np.empty(6)
    ab_kernel(I6, R0, p, np.zeros((6, 6)), w, np.zeros(3), q, qd, tau, np.zeros(6), a0, qdd, Is, bs)
    return Is, bs


@njit(cache=True)
def beta_part(I6, R0, p, w, q, qd, tau) -> np.ndarray:
    """beta*part: the upper three elements of beta*_0 of the nominal AB model (no payload), N m. Eqs. (2.30), (3.2)."""
    return nominal_ab(I6, R0, p, w, q, qd, tau)[1][:3]


@njit(cache=True)
def inner_surface(G, g_lam, g_kp, g_ks, eps, s, w, Oc, Ocd, e2, sigma2) -> np.ndarray:
    """The body angular acceleration the inner loop asks for, v = Omega_c_dot - Lambda2 e2 - Kp2 sigma2 -
    Ks2 sat(sigma2) (rad/s^2). Eqs. (3.17)-(3.24). Gains G[g_lam + i], G[g_kp + i], G[g_ks + i] over the body axes
    (GI members), eps the atan's width. Writes e2 and sigma2."""
    v = np.empty(3)
    for i in range(3):
        e2[i] = w[i] - Oc[i]                                                        # Eq. (3.17)
        lam, kp, ks = G[g_lam + i], G[g_kp + i], G[g_ks + i]
        sigma2[i] = e2[i] + lam * s[S.INT_E2 + i]                                   # Eq. (3.21)
        v[i] = Ocd[i] - lam * e2[i] - kp * sigma2[i] - ks * sat(sigma2[i], eps)
    return v


@njit(cache=True)
def inner_loop(G, s, w, Oc, Ocd, I0, bs, e2, sigma2) -> tuple[np.ndarray, bool]:
    """The baseline moment u (N m, body), and whether it was non-finite (then zero). Eqs. (3.17)-(3.24).

    Writes e2 and sigma2.
    """
    v = inner_surface(G, GI.SMC_LAM2_X, GI.SMC_KP2_X, GI.SMC_KS2_X, G[GI.SMC_EPS], s, w, Oc, Ocd, e2, sigma2)
    u = _mv(I0, v)                                                                    # Eq. (3.24)
    for i in range(3):
        u[i] -= bs[i]
    if not _finite(u):
        for i in range(3):
            u[i] = 0.0                                    # never command a non-finite moment
        return u, True
    return u, False


@njit(cache=True)
def supervise(G, dt, x, e1, sigma1, sigma2, diag, gap=0.0) -> int:
    """The supervisor of the adaptive term: the reason to switch it off this step (FB_*), or FB_NONE.

    Runs while the NN flies (enabled, not fallen back). V3m = 1/2 (sigma1' sigma1 + sigma2' sigma2) is the
    measurable part of the Lyapunov function V3 of Eq. (3.46); Theorem 3.45 (Eq. 3.55) promises V3_dot <= -2 mu V3
    + c1, so V3m decays to the residual set D of Eq. (3.56). Its growth rate rho = d ln V3m / dt is estimated by a
    dirty derivative, rho = (ln V3m - L) / tau with L = ln V3m low-passed over tau (exact discretisation).
    gap = ||varphi_raw - varphi_c|| (rad) is the part of a ground step the command filter has yet to deliver (0
    for unfiltered commands): the command's own motion, which Eq. (3.55) leaves out.

    The rule (thresholds NN_SUP_*):
    - FB_GROWTH: V3m > V_min + v_step gap and rho > rate: the guarantee of Eq. (3.55) has failed, so its
      assumptions (Assumption 1 I* ~ I0, Assumption 4) do not hold. The floor rises with the pending step: a
      filtered step makes Omega_c jump and the rotors saturate while the loops catch up, nothing the NN did.
    - FB_BOUND: max(||W||/W_M, ||V||/V_M) >= w_frac and rho > 0: the weights have run out of the ball of
      Assumption 4 while the error still grows.
    - FB_ATTITUDE: ||e1|| > e_max + gap: a backstop well below 30 deg; it hands the vehicle back to the baseline
      outside the validated envelope.
    x is the step's new state (its sup_* entries are advanced here); the caller latches the switch-off: the
    baseline flies from this step on, its integrals continue, the weights stay frozen where they were.
    """
    tau = G[GI.NN_SUP_TAU]
    V3m = 0.5 * (np.sum(sigma1 * sigma1) + np.sum(sigma2 * sigma2))
    lv = math.log(max(V3m, 1e-12))
    if x[S.SUP_INIT] < 0.5:                               # first supervised step: no growth seen yet
        x[S.SUP_L] = lv
        x[S.SUP_INIT] = 1.0
    L = x[S.SUP_L]
    rho = (lv - L) / tau
    x[S.SUP_L] = L + (1.0 - math.exp(-dt / tau)) * (lv - L)
    diag[D.SUP_V3M] = V3m
    diag[D.SUP_RATE] = rho
    if G[GI.NN_SUP_EN] < 0.5:
        return FB_NONE
    if V3m > G[GI.NN_SUP_V_MIN] + G[GI.NN_SUP_V_STEP] * gap and rho > G[GI.NN_SUP_RATE]:
        return FB_GROWTH
    wf = max(math.sqrt(np.sum(x[S.W:S.W + 12] ** 2)) / G[GI.NN_WMAX],
             math.sqrt(np.sum(x[S.V:S.V + 21] ** 2)) / G[GI.NN_VMAX])
    if wf >= G[GI.NN_SUP_WFRAC] and rho > 0.0:
        return FB_BOUND
    if math.sqrt(np.sum(e1 * e1)) > G[GI.NN_SUP_E_MAX] + gap:
        return FB_ATTITUDE
    return FB_NONE


@njit(cache=True)
def _reset_weights(V0, s_out) -> None:
    """W = 0, V = V(0): the NN's initial weights (docs/spec/control.md)."""
    for k in range(12):
        s_out[S.W + k] = 0.0
    for a in range(7):
        for b in range(3):
            s_out[S.V + 3 * a + b] = V0[a, b]


@njit(cache=True)
def nn_switch(G, V0, s, s_out) -> bool:
    """NN_ENABLE: a switch-on starts from the initial weights and clears the supervisor's latch; True if enabled."""
    if G[GI.NN_ENABLE] >= 0.5:
        if s[S.NN_ON] < 0.5:
            _reset_weights(V0, s_out)
            s_out[S.FALLBACK] = 0.0
            s_out[S.FALLBACK_REASON] = FB_NONE
            s_out[S.SUP_INIT] = 0.0
        s_out[S.NN_ON] = 1.0
        return True
    s_out[S.NN_ON] = 0.0
    s_out[S.FALLBACK] = 0.0
    s_out[S.FALLBACK_REASON] = FB_NONE
    s_out[S.SUP_INIT] = 0.0
    return False


@njit(cache=True)
def nn_step(G, V0, I0inv, dt, s_out, w, Oc, sigma2) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, bool]:
    """The NN's estimate of Delta, y = W^T A(V^T X), and the weights after the adaptive law. Eqs. (3.38)-(3.44).

    Returns (y, W_new, V_new, projections, finite). The leakage is subtracted on both weights, the new weights are
    projected into the ball of Assumption 4; when anything is non-finite the caller falls back to the baseline.
    """
    W = s_out[S.W:S.W + 12].reshape((4, 3)).copy()
    V = s_out[S.V:S.V + 21].reshape((7, 3)).copy()
    X = np.array([1.0, w[0], w[1], w[2], Oc[0], Oc[1], Oc[2]])                      # Eq. (3.40)
    h = _mtv(V, X)
    A = np.empty(3)
    Ah = np.empty(4)
    Ah[0] = 1.0
    for j in range(3):
        A[j] = sigmoid(h[j])                                                        # Eq. (3.38)
        Ah[j + 1] = A[j]
    y = _mtv(W, Ah)                                                                    # Eq. (3.39)
    Ap = np.zeros((4, 3))                             # A' : first row zero, lower block diag(A (1 - A))
    for j in range(3):
        Ap[j + 1, j] = A[j] * (1.0 - A[j])
    s2I = _mv(I0inv, sigma2)                          # I0^-1 sigma2 (I0 symmetric)
    gw, gv, kappa = G[GI.NN_GAMMA_W], G[GI.NN_GAMMA_V], G[GI.NN_KAPPA]
    c = Ah - _mv(Ap, h)
    Wn = W + dt * gw * (np.outer(c, s2I) - kappa * W)                               # Eq. (3.44)
    Vn = V + dt * gv * (np.outer(X, _mtv(Ap, _mv(W, s2I))) - kappa * V)             # Eq. (3.44)
    proj = 0
    nw = math.sqrt(np.sum(Wn * Wn))
    nv = math.sqrt(np.sum(Vn * Vn))
    if nw > G[GI.NN_WMAX]:                             # projection into the ball of Assumption 4
        Wn *= G[GI.NN_WMAX] / nw
        proj += 1
    if nv > G[GI.NN_VMAX]:
        Vn *= G[GI.NN_VMAX] / nv
        proj += 1
    return y, Wn, Vn, proj, _finite(y) and _finite(Wn) and _finite(Vn)


@njit(cache=True)
def thrust(G, s, s_out, tgt, meas, cc, rotor, m_total, grav, dt) -> float:
    """Collective thrust (N): the target's fraction of 4 b omega_max^2, the altitude hold, or the thesis' trim
    T = m g / cc with cc = max(cos phi cos theta, ALT_COS_MIN) (docs/spec/control.md)."""
    thr = tgt[T.THRUST]
    if math.isfinite(thr):
        s_out[S.ALT_INIT] = 0.0
        return thr * 4.0 * rotor[0] * rotor[5] * rotor[5]
    if G[GI.ALT_HOLD] < 0.5:
        s_out[S.ALT_INIT] = 0.0
        return m_total * grav / cc
    if s[S.ALT_INIT] < 0.5:                           # engage: hold the altitude where we are
        s_out[S.Z_REF] = meas[M.P_W + 2]
        s_out[S.INT_VZ] = 0.0
        s_out[S.ALT_INIT] = 1.0
    vz_max, acc_max, ki = G[GI.ALT_VZ_MAX], G[GI.ALT_ACC_MAX], G[GI.ALT_VEL_KI]
    vsp = min(vz_max, max(-vz_max, G[GI.ALT_KP] * (s_out[S.Z_REF] - meas[M.P_W + 2])))
    ev = vsp - meas[M.V_W + 2]
    acc = min(acc_max, max(-acc_max, G[GI.ALT_VEL_KP] * ev + ki * s_out[S.INT_VZ]))
    iv = s_out[S.INT_VZ] + ev * dt
    if ki > 0.0:
        lim = acc_max / ki
        iv = min(lim, max(-lim, iv))
    s_out[S.INT_VZ] = iv
    return m_total * (grav + acc) / cc


@njit(cache=True)
def arm_pid(G, s, s_out, tgt, q, qd, tau_max, dt, out) -> tuple[int, bool]:
    """Joint torque commands (N m) into out[4:], clipped to +-tau_max: Eq. (3.32), u_arm = -Kp q~ - Kd q~_dot -
    Ki int q~ + zeta0 with the target clipped to +-ARM_QMAX. Returns (joints clipped, a non-finite torque seen)."""
    n = q.shape[0]
    qmax = G[GI.ARM_QMAX]
    sat_j = 0
    nonfinite = False
    for i in range(n):
        qc = min(qmax, max(-qmax, tgt[T.Q + i]))
        qe = q[i] - qc
        qed = qd[i] - tgt[T.Q_DOT + T.Q_DOT_N * n + i]
        ta = (-G[GI.ARM_KP_1 + i] * qe - G[GI.ARM_KD_1 + i] * qed - G[GI.ARM_KI_1 + i] * s[S.INT_Q + i]
              + G[GI.ARM_Z0_1 + i])
        if not math.isfinite(ta):
            ta = 0.0
            nonfinite = True
        if ta > tau_max:
            ta = tau_max
            sat_j += 1
        elif ta < -tau_max:
            ta = -tau_max
            sat_j += 1
        out[4 + i] = ta
        s_out[S.INT_Q + i] = s[S.INT_Q + i] + qe * dt
    return sat_j, nonfinite


@njit(cache=True)
def envelope(G, dt, s, s_out, qt, v_W, pc, armed, diag) -> int:
    """The failure detector of the safety envelope: the reason to cut the motors this step (CUT_*), or CUT_NONE.

    tilt = acos(R_WB[2, 2]) of the measured attitude qt; tilt error = the angle between the commanded body z axis
    (of pc, the command the loops track) and the measured one. Rules (parameters SAF_*):
    - CUT_TILT (PX4's failure detector FD_FAIL_R/P, FD_FAIL_R_TTRI): tilt > fail_tilt for fail_t;
    - CUT_CRASH (ArduCopter's crash check): tilt error > crash_err for crash_t while slower than crash_vmax.
    Runs only while armed and the envelope is on; an arming clears the latch and the timers; writes the tilt and
    the tilt error (rad) to diag.
    """
    if armed and s[S.ARMED] < 0.5:                       # armed on this step: a fresh start
        s_out[S.CUT] = CUT_NONE
        s_out[S.T_FAIL] = 0.0
        s_out[S.T_CRASH] = 0.0
    s_out[S.ARMED] = 1.0 if armed else 0.0
    w, x, y, z = qt[0], qt[1], qt[2], qt[3]
    zb0, zb1, zb2 = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
    tilt = math.acos(max(-1.0, min(1.0, zb2)))
    zc = np.empty(3)
    body_z(pc[0], pc[1], pc[2], zc)
    err = math.acos(max(-1.0, min(1.0, zc[0] * zb0 + zc[1] * zb1 + zc[2] * zb2)))
    diag[D.TILT] = tilt
    diag[D.TILT_ERROR] = err
    if G[GI.SAF_EN] < 0.5 or not armed or s_out[S.CUT] != CUT_NONE:
        s_out[S.T_FAIL] = 0.0
        s_out[S.T_CRASH] = 0.0
        return CUT_NONE
    s_out[S.T_FAIL] = s_out[S.T_FAIL] + dt if tilt > G[GI.SAF_FAIL_TILT] else 0.0
    speed = math.sqrt(v_W[0] * v_W[0] + v_W[1] * v_W[1] + v_W[2] * v_W[2])
    crashing = err > G[GI.SAF_CRASH_ERR] and speed < G[GI.SAF_CRASH_VMAX]
    s_out[S.T_CRASH] = s_out[S.T_CRASH] + dt if crashing else 0.0
    slack = 1e-3 * dt                                    # a float32 time parameter is not a whole number of steps
    if s_out[S.T_FAIL] >= G[GI.SAF_FAIL_T] - slack:
        return CUT_TILT
    if s_out[S.T_CRASH] >= G[GI.SAF_CRASH_T] - slack:
        return CUT_CRASH
    return CUT_NONE


@njit(cache=True)
def advance(G, dt, s, s_out, e1, e2, raw, dfil, filtered) -> None:
    """The integrals of e1 and e2 and the command filter after the step's output: explicit Euler for the integrals,
    the filter discretised exactly (docs/spec/control.md); an unfiltered target is the filter's state as it is."""
    tau_f = G[GI.SMC_TAU_F]
    for i in range(3):
        s_out[S.INT_E1 + i] = s[S.INT_E1 + i] + e1[i] * dt
        s_out[S.INT_E2 + i] = s[S.INT_E2 + i] + e2[i] * dt
        if filtered:
            s_out[S.EULER_FILTERED + i] = s_out[S.EULER_FILTERED + i] + (1.0 - math.exp(-dt / tau_f)) * dfil[i]
        else:
            s_out[S.EULER_FILTERED + i] = raw[i]
    s_out[S.FILTER_INIT] = 1.0
    s_out[S.STEPS] = s[S.STEPS] + 1.0


@njit(cache=True)
def adaptive(G, V0, I0inv, dt, s, s_out, w, Oc, e1, sigma1, sigma2, dfil, filtered, nonfinite, diag):
    """The NN's part of one step: (enabled, its estimate y of Delta, the new weights, projections, trip reason).

    NN_ENABLE switches it (`nn_switch`); while it flies, the supervisor may switch it off, latched (`supervise`),
    and a non-finite estimate or weight does the same (weights back to their initial values). The caller
    subtracts y from the baseline moment (Eq. 3.43) when the NN is still on, and keeps the weights.
    """
    y, Wn, Vn = np.zeros(3), np.zeros((4, 3)), np.zeros((7, 3))
    proj, trip = 0, FB_NONE
    enable = nn_switch(G, V0, s, s_out)
    if not enable or s_out[S.FALLBACK] >= 0.5 or nonfinite:
        return enable, y, Wn, Vn, proj, trip
    gap = math.sqrt(dfil[0] * dfil[0] + dfil[1] * dfil[1] + dfil[2] * dfil[2]) if filtered else 0.0
    trip = supervise(G, dt, s_out, e1, sigma1, sigma2, diag, gap)
    if trip != FB_NONE:                                   # latched: the baseline flies from this step on
        s_out[S.FALLBACK] = 1.0
        s_out[S.FALLBACK_REASON] = trip
        return enable, y, Wn, Vn, proj, trip
    y, Wn, Vn, proj, finite = nn_step(G, V0, I0inv, dt, s_out, w, Oc, sigma2)
    if not finite:                                        # fall back to the baseline, and say so (diag)
        s_out[S.FALLBACK] = 1.0
        s_out[S.FALLBACK_REASON] = FB_NONFINITE
        _reset_weights(V0, s_out)
        return enable, np.zeros(3), Wn, Vn, proj, FB_NONFINITE
    return enable, y, Wn, Vn, proj, trip


# --- one step ---------------------------------------------------------------------------------------------------

@njit(cache=True)
def thesis_law(G, V0, I6, R0, p, rotor, I0, I0inv, m_total, grav, dt, s, s_out, tgt, meas, eul, w, q, qd, tau, pc,
               pcd, pcdd, dfil, filtered, e1, e2, out, diag) -> bool:
    """The thesis' law (CTL_MODE 0): rotor speed commands into out[:4] from the attitude command pc, pcd, pcdd.

    Outer loop, beta*part, inner loop, the adaptive NN with its supervisor (NN_ENABLE), thrust and the mixer
    inverse. Writes e1, e2 (for the integrals), its state (weights, supervisor, altitude hold) and its diagnostics;
    returns whether the moment was non-finite.
    """
    sigma1, sigma2 = np.empty(3), np.empty(3)
    Oc, Ocd = outer_loop(G, GI.SMC_LAM1_R, GI.SMC_KP1_R, GI.SMC_KS1_R, G[GI.SMC_EPS], math.inf, s, eul, w, pc, pcd,
                         pcdd, e1, sigma1)
    bs = beta_part(I6, R0, p, w, q, qd, tau)
    u, nonfinite = inner_loop(G, s, w, Oc, Ocd, I0, bs, e2, sigma2)

    # The adaptive NN with its supervisor, Eqs. (3.38)-(3.46).
    enable, y, Wn, Vn, proj, trip = adaptive(G, V0, I0inv, dt, s, s_out, w, Oc, e1, sigma1, sigma2, dfil, filtered,
                                             nonfinite, diag)
    adapt = enable and s_out[S.FALLBACK] < 0.5 and not nonfinite
    u_out = u.copy()
    if adapt:
        for i in range(3):
            u_out[i] = u[i] - y[i]                                                  # Eq. (3.43)

    # Thrust and the control mixer: inverse of Eqs. (2.41)-(2.44), clipped to omega^2 >= 0, omega <= omega_max.
    cc = max(math.cos(eul[0]) * math.cos(eul[1]), G[GI.ALT_COS_MIN])
    T_c = thrust(G, s, s_out, tgt, meas, cc, rotor, m_total, grav, dt)
    om = np.empty(4)
    sat_r = mixer_inverse(rotor, np.array([u_out[0], u_out[1], u_out[2], T_c]), om)
    for i in range(4):
        out[i] = om[i]
    # The weights of Eq. (3.44) are kept only if the mixer delivered the moment asked for (NN_SAT_FREEZE): while
    # rotors are clipped, sigma2 grows from the actuator limit, not from an error of the model.
    if adapt and (sat_r == 0 or G[GI.NN_SAT_FREEZE] < 0.5):
        for a in range(4):
            for b in range(3):
                s_out[S.W + 3 * a + b] = Wn[a, b]
        for a in range(7):
            for b in range(3):
                s_out[S.V + 3 * a + b] = Vn[a, b]

    for i in range(3):
        diag[D.SIGMA1 + i] = sigma1[i]
        diag[D.SIGMA2 + i] = sigma2[i]
        diag[D.OMEGA_C + i] = Oc[i]
        diag[D.E1 + i] = e1[i]
        diag[D.U_BASELINE + i] = u[i]
        diag[D.NN_DELTA + i] = y[i]
        diag[D.E2 + i] = e2[i]
        diag[D.OMEGA_C_DOT + i] = Ocd[i]
    diag[D.THRUST] = T_c
    diag[D.W_NORM] = math.sqrt(np.sum(s_out[S.W:S.W + 12] ** 2))
    diag[D.V_NORM] = math.sqrt(np.sum(s_out[S.V:S.V + 21] ** 2))
    diag[D.SAT_ROTOR] = sat_r
    diag[D.PROJECTIONS] = proj
    diag[D.FALLBACK] = s_out[S.FALLBACK]
    diag[D.NN_ACTIVE] = 1.0 if (enable and s_out[S.FALLBACK] < 0.5) else 0.0
    diag[D.FALLBACK_REASON] = s_out[S.FALLBACK_REASON]
    diag[D.FALLBACK_TRIP] = trip
    return nonfinite


@njit(cache=True)
def safety_cut(G, dt, s, s_out, qt, v_W, pc, armed, out, diag) -> int:
    """The safety envelope's failure detector (`envelope`) and the cut: motors and joints stop once it trips
    (latched in S.CUT until re-armed), out zeroed. Returns the reason it tripped on this step (CUT_*)."""
    cut = envelope(G, dt, s, s_out, qt, v_W, pc, armed, diag)
    if cut != CUT_NONE:
        s_out[S.CUT] = cut
    if s_out[S.CUT] != CUT_NONE:
        for i in range(out.shape[0]):
            out[i] = 0.0
    return cut


@njit(cache=True)
def control_kernel(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, meas, tgt, armed,
                   s_out, out, diag):
    """One control step. Reads state s, measurement meas and target tgt; writes s_out, out, diag.

    G gains (`fcu.params.pack_gains`), V0 (7,3) initial hidden weights, I6/R0/p the nominal AB model (plant.model
    packing, without payload), rotor = [b, d, K_d, I_r, k_i, omega_max], tau_max (N m), I0/I0inv body inertia and
    its inverse (kg m^2), m_total (kg), grav (m/s^2), dt (s), armed (the failure detector runs only while armed).
    out = [omega_c (4, rad/s), tau_c (n, N m)]: zeros once the safety envelope has cut the motors (latched until
    the next arming). Integrals, filter and weights are advanced by explicit Euler after the output (spec).

    The attitude law is CTL_MODE's: 0 the thesis' (`thesis_law`: baseline, or the NN with NN_ENABLE), 1 the robust
    law (`fcu.robust.robust_law`; NN_ENABLE plays no part in it). Both track the attitude command with the
    envelope's tilt limit (`attitude_command`), fly the arm PID and end in the failure detector and its cut.
    """
    n = (meas.shape[0] - M.SIZE) // M.SIZE_N
    for i in range(s.shape[0]):
        s_out[i] = s[i]
    for i in range(diag.shape[0]):
        diag[i] = 0.0
    qt = meas[M.QUAT:M.QUAT + 4]
    w = meas[M.W_B:M.W_B + 3]
    q = meas[M.Q:M.Q + n]
    qd = meas[M.Q_DOT + M.Q_DOT_N * n:M.Q_DOT + M.Q_DOT_N * n + n]
    tau = meas[M.TAU + M.TAU_N * n:M.TAU + M.TAU_N * n + n]
    eul = euler_from_quat(qt)

    raw, pc, pcd, pcdd, dfil = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    filtered, clamped = attitude_command(G, s, s_out, tgt, eul, raw, pc, pcd, pcdd, dfil)
    e1, e2, hold = np.empty(3), np.empty(3), np.zeros(3)
    robust = G[GI.CTL_MODE] >= 0.5
    if robust:
        nonfinite = _robust.robust_law(G, I6, R0, p, rotor, I0, m_total, grav, dt, s, s_out, tgt, meas, eul, w, q,
                                       qd, tau, pc, pcd, pcdd, dfil, filtered, e1, e2, hold, out, diag)
    else:
        nonfinite = thesis_law(G, V0, I6, R0, p, rotor, I0, I0inv, m_total, grav, dt, s, s_out, tgt, meas, eul, w,
                               q, qd, tau, pc, pcd, pcdd, dfil, filtered, e1, e2, out, diag)
    sat_j, arm_nonfinite = arm_pid(G, s, s_out, tgt, q, qd, tau_max, dt, out)
    cut = safety_cut(G, dt, s, s_out, qt, meas[M.V_W:M.V_W + 3], pc, armed, out, diag)

    # Integrals and filter, explicit Euler after the output (spec: discretisation).
    advance(G, dt, s, s_out, e1, e2, raw, dfil, filtered)
    if robust:
        _robust.after_step(s, s_out, hold, armed)
    else:
        s_out[S.RB_INIT] = 0.0        # the thesis' law flew: the robust law, switched on again, restarts afresh
    for i in range(3):
        diag[D.EULER_C + i] = pc[i]
        diag[D.EULER_TARGET + i] = raw[i]
    diag[D.SAT_JOINT] = sat_j
    diag[D.NONFINITE] = 1.0 if (nonfinite or arm_nonfinite) else 0.0
    diag[D.TILT_LIMITED] = 1.0 if clamped else 0.0
    diag[D.CUT] = s_out[S.CUT]
    diag[D.CUT_TRIPPED] = cut


@njit(cache=True)
def wire_kernel(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, quat32, rates32, lat, lon, alt,
                vel16, arm32, tgt, armed, gripper, s_out, out, diag, core, controls):
    """The fcu's whole step from the wire's numbers to the wire's answer: one call on the lockstep's critical path.

    1. core = the measurement in the thesis' frames (`plant.hil.contract.core_vector`);
    2. `control_kernel` on it (writes s_out, out, diag);
    3. controls (float32[16]) = `plant.hil.contract.encode_controls` of out (zeros unless armed), the gripper.
    """
    core_vector(quat32, rates32, lat, lon, alt, vel16, arm32, core)
    control_kernel(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, core, tgt, armed, s_out, out,
                   diag)
    encode_controls(out[:4], out[4:], gripper, armed, controls)


# Last: fcu.robust builds on this module's blocks (sat, outer_loop, thrust, ...); control_kernel reads it as a module
# attribute, which numba resolves when it compiles.
from fcu import robust as _robust  # noqa: E402
