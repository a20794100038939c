"""The articulated-body recursion of the floating base and its arm: forward dynamics in three passes (Ch. 2).

`ab_kernel` is thesis Eqs. (2.19)-(2.37) for N revolute links on a free-flying body, compiled (numba); the
derivative (`plant.kernels.deriv_kernel`), the contact solver (`plant.contact`) and the control laws' nominal model
call it. Spatial vectors are rotational-first: motion [w; v], force [N; F] (Eqs. 2.2-2.3). The thesis' symbols, with
Featherstone's (Rigid Body Dynamics Algorithms, Table 7.1, `FDab`) beside them:

| thesis | Featherstone | meaning | equation |
|---|---|---|---|
| X_i = iX(i-1) | Xup{i} | motion transform [[R, 0], [R p~^T, R]] | 2.6 |
| phi_i | S{i} | the joint's motion subspace (rotation about its z) | 2.21 |
| zeta_i | c{i} | Coriolis/centripetal acceleration of link i | 2.23 |
| beta_i | pA{i} (initial) | velocity-product bias force -[w x I w; w x (w x h)] | 2.20, 2.24 |
| n_i, m*_i, N_i | U{i}, d{i}, IA - U d^-1 U^T | I*_i phi, phi^T I*_i phi, I*_i - n m*^-1 n^T | 2.25-2.27 |
| tau*_i | u{i} | phi^T beta*_i + tau_i | 2.28 |
| I*_i, beta*_i | IA{i}, pA{i} | articulated inertia and bias force | 2.29-2.30 |
| a'_i | a{i} with a_grav | biased acceleration a_i - [0; ag] | 2.7, 2.31-2.36 |
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
