"""The contact solver: the impulses and the projection that resolve a step's contacts and joint stops (`resolve`).

The problem, its rows and why the kinetic energy never rises are `plant.contact`'s docstring; this module holds the
projected Gauss-Seidel on the velocities, the exact active-set solve when every contact holds, and the position
projection, on the geometry and the inverse inertia `plant.contact` computes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.contact import (
    CP_HEAD,
    CP_ITERS,
    CP_MU,
    CP_NB,
    CP_REACH,
    MARGIN_M,
    MARGIN_Q,
    _jac_row,
    _solve_spd,
    arm_frames,
    contact_points,
    inverse_inertia,
    kinetic,
    potential,
)
from plant.frames import R_from_quat
from plant.state import X


@njit(cache=True)
def _active_set(A, b, n_hit, act, out) -> bool:
    """out = the solution of A out = b on the active rows (inactive rows 0), dropping the row whose impulse pulls
    (out < 0) most until none does: rows 3c..3c+2 of the first n_hit contacts go together (normal, friction x, y),
    every other row alone (its own sign). Returns False if no active set was found (every row dropped)."""
    rows = A.shape[0]
    for _ in range(rows + 1):
        idx = np.empty(rows, np.int64)
        k = 0
        for r in range(rows):
            if act[r]:
                idx[k] = r
                k += 1
        if k == 0:
            for r in range(rows):
                out[r] = 0.0
            return True
        As = np.empty((k, k))
        bs = np.empty(k)
        for a in range(k):
            bs[a] = b[idx[a]]
            for c in range(k):
                As[a, c] = A[idx[a], idx[c]]
        xs = np.empty(k)
        _solve_spd(As, bs, xs, 1e-10)
        for r in range(rows):
            out[r] = 0.0
        for a in range(k):
            out[idx[a]] = xs[a]
        worst, wr = 0.0, -1
        for r in range(rows):
            if act[r] and (r >= 3 * n_hit or r % 3 == 0) and out[r] < worst:
                worst, wr = out[r], r
        if wr < 0:
            return True
        act[wr] = False
        if wr < 3 * n_hit:
            act[wr + 1] = False
            act[wr + 2] = False
    return False


@njit(cache=True)
def resolve(I6, R0, p, I_pay, g, ground, cp, x) -> int:  # noqa: C901
    """The contacts and joint stops of state x after a step, in place: inelastic impulses with Coulomb friction on
    the velocities, then the penetrations projected out (module docstring); g (m/s^2) weighs the potential energy
    the projection may add, which the velocities give back.

    Returns 1 if a point is on the ground (at or below z = 0 before the projection), else 0. A state with every
    point above the ground and every joint inside its stops is left untouched (not a single operation on it).
    """
    n = (x.shape[0] - X.SIZE) // X.SIZE_N
    iq, iqd = X.Q, X.Q_DOT + X.Q_DOT_N * n
    inside = True
    for i in range(n):
        qi = x[iq + i]
        if not (cp[CP_HEAD + 3 * i] + MARGIN_Q < qi < cp[CP_HEAD + 3 * i + 1] - MARGIN_Q):
            inside = False
    reach = cp[CP_REACH]
    arm = 0.0
    for i in range(n):
        arm += cp[CP_HEAD + 3 * i + 2]
    mp = I_pay[3, 3]
    if mp > 0.0:
        arm += math.sqrt(I_pay[2, 4] ** 2 + I_pay[0, 5] ** 2 + I_pay[1, 3] ** 2) / mp
    if inside and (not ground or x[X.P_W + 2] > max(reach, arm) + MARGIN_M):
        return 0                                        # nothing can touch: the bounding sphere is clear
    npt = int(cp[CP_NB]) + n + 1
    pts = np.empty((npt, 3))
    link = np.empty(npt, np.int64)
    k = contact_points(R0, p, cp, I_pay, x[iq:iq + n], pts, link)
    R = R_from_quat(x[X.QUAT:X.QUAT + 4])
    pz = x[X.P_W + 2]
    n_hit = 0
    hit = np.empty(k, np.int64)
    depth = np.empty(k)
    if ground:
        for j in range(k):
            h = pz + R[2, 0] * pts[j, 0] + R[2, 1] * pts[j, 1] + R[2, 2] * pts[j, 2]
            if h <= MARGIN_M:
                hit[n_hit] = j
                depth[n_hit] = -h
                n_hit += 1
    n_stop = 0
    stop_i = np.empty(n, np.int64)
    stop_s = np.empty(n)
    for i in range(n):
        lo, hi = cp[CP_HEAD + 3 * i], cp[CP_HEAD + 3 * i + 1]
        if x[iq + i] >= hi - MARGIN_Q:
            stop_i[n_stop], stop_s[n_stop] = i, -1.0
            n_stop += 1
        elif x[iq + i] <= lo + MARGIN_Q:
            stop_i[n_stop], stop_s[n_stop] = i, 1.0
            n_stop += 1
    if n_hit == 0 and n_stop == 0:
        return 0

    m = 6 + n
    rows = 3 * n_hit + n_stop
    J = np.zeros((rows, m))
    pen = np.zeros(rows)
    Rl = np.empty((n, 3, 3))
    ol = np.empty((n, 3))
    arm_frames(R0, p, cp, x[iq:iq + n], Rl, ol)
    d = np.empty(3)
    for c in range(n_hit):
        j = hit[c]
        for a in range(3):                              # world z (the normal), world x, world y in body coords
            ax = 2 if a == 0 else a - 1
            d[0], d[1], d[2] = R[ax, 0], R[ax, 1], R[ax, 2]
            _jac_row(pts[j], link[j], Rl, ol, d, J[3 * c + a])
        pen[3 * c] = depth[c]                           # < 0: within the margin, above the ground
    for si in range(n_stop):
        r = 3 * n_hit + si
        J[r, 6 + stop_i[si]] = stop_s[si]
        lo, hi = cp[CP_HEAD + 3 * stop_i[si]], cp[CP_HEAD + 3 * stop_i[si] + 1]
        pen[r] = (x[iq + stop_i[si]] - hi) if stop_s[si] < 0.0 else (lo - x[iq + stop_i[si]])

    W = np.empty((m, m))
    inverse_inertia(I6, R0, p, I_pay, x[iq:iq + n], W)
    WJ = np.zeros((rows, m))                            # W j_r for every row
    A = np.empty(rows)                                  # j_r W j_r
    for r in range(rows):
        s = 0.0
        for a in range(m):
            v = 0.0
            for b in range(m):
                v += W[a, b] * J[r, b]
            WJ[r, a] = v
            s += J[r, a] * v
        A[r] = s

    # velocities nu = [w_B; v_B; q_dot]
    nu = np.empty(m)
    for r in range(3):
        nu[r] = x[X.W_B + r]
        nu[3 + r] = R[0, r] * x[X.V_W] + R[1, r] * x[X.V_W + 1] + R[2, r] * x[X.V_W + 2]
    for i in range(n):
        nu[6 + i] = x[iqd + i]
    nu0 = nu.copy()
    mu = cp[CP_MU]
    lam = np.zeros(rows)
    iters = int(cp[CP_ITERS])
    # First the contact that holds: every point stopped, every joint at its stop (the least-energy velocity with
    # J nu = 0, an exact projection). Taken if its impulses push, not pull, and stay inside the friction cones.
    AA = np.empty((rows, rows))
    for r in range(rows):
        for c2 in range(rows):
            v = 0.0
            for a in range(m):
                v += J[r, a] * WJ[c2, a]
            AA[r, c2] = v
    u0 = np.empty(rows)
    for r in range(rows):
        v = 0.0
        for a in range(m):
            v += J[r, a] * nu[a]
        u0[r] = -v
    act = np.ones(rows, np.bool_)
    holds = _active_set(AA, u0, n_hit, act, lam)
    if holds:
        for r in range(3 * n_hit):                      # inside every friction cone?
            if r % 3 == 0 and act[r]:
                t1, t2 = lam[r + 1], lam[r + 2]
                if t1 * t1 + t2 * t2 > (mu * lam[r]) ** 2:
                    holds = False
        for r in range(rows):                           # and no dropped row left approaching?
            if not act[r] and (r >= 3 * n_hit or r % 3 == 0):
                v = -u0[r]
                for c2 in range(rows):
                    v += AA[r, c2] * lam[c2]
                if v < -1e-12:
                    holds = False
    if holds:
        for r in range(rows):
            for a in range(m):
                nu[a] += WJ[r, a] * lam[r]
        iters = 0
    else:
        for r in range(rows):
            lam[r] = 0.0
    for _ in range(iters):
        for r in range(rows):
            if A[r] <= 0.0:
                continue
            u = 0.0
            for a in range(m):
                u += J[r, a] * nu[a]
            if r < 3 * n_hit:
                c, a = r // 3, r % 3
                if a == 0:                              # normal: lambda_n >= |lambda_t| / mu
                    t1, t2 = lam[3 * c + 1], lam[3 * c + 2]
                    lo = math.sqrt(t1 * t1 + t2 * t2) / mu if mu > 0.0 else 0.0
                    new = max(lam[r] - u / A[r], lo)
                else:                                   # friction: inside the disc of radius mu lambda_n
                    other = lam[3 * c + (3 - a)]
                    rad2 = (mu * lam[3 * c]) ** 2 - other * other
                    bound = math.sqrt(rad2) if rad2 > 0.0 else 0.0
                    new = min(max(lam[r] - u / A[r], -bound), bound)
            else:
                new = max(lam[r] - u / A[r], 0.0)
            dl = new - lam[r]
            if dl != 0.0:
                lam[r] = new
                for a in range(m):
                    nu[a] += WJ[r, a] * dl

    # positions: the least mass-weighted displacement that lifts the points and returns the joints to their stops
    dq = np.zeros(m)
    lp = np.zeros(rows)
    nr = n_hit + n_stop                                 # the normal and stop rows: the same, exactly first
    An = np.empty((nr, nr))
    pn = np.empty(nr)
    ln = np.empty(nr)
    for a1 in range(nr):
        r1 = 3 * a1 if a1 < n_hit else 3 * n_hit + a1 - n_hit
        pn[a1] = pen[r1]
        for a2 in range(nr):
            r2 = 3 * a2 if a2 < n_hit else 3 * n_hit + a2 - n_hit
            An[a1, a2] = AA[r1, r2]
    actn = np.ones(nr, np.bool_)
    lifted = _active_set(An, pn, 0, actn, ln)
    for a1 in range(nr):                                # a dropped row must end lifted all the same
        if lifted and not actn[a1]:
            v = -pn[a1]
            for a2 in range(nr):
                v += An[a1, a2] * ln[a2]
            if v < -1e-12:
                lifted = False
    if lifted:
        for a1 in range(nr):
            r1 = 3 * a1 if a1 < n_hit else 3 * n_hit + a1 - n_hit
            lp[r1] = ln[a1]
            for a in range(m):
                dq[a] += WJ[r1, a] * ln[a1]
        iters = 0
    for _ in range(iters):
        for r in range(rows):
            if A[r] <= 0.0 or (r < 3 * n_hit and r % 3 != 0):
                continue
            g = 0.0
            for a in range(m):
                g += J[r, a] * dq[a]
            new = max(lp[r] + (pen[r] - g) / A[r], 0.0)
            dl = new - lp[r]
            if dl != 0.0:
                lp[r] = new
                for a in range(m):
                    dq[a] += WJ[r, a] * dl

    e_ref = kinetic(W, nu0) + potential(I6, R0, p, I_pay, cp, g, x)     # the energy the free step ended with
    for r in range(3):
        x[X.P_W + r] += R[r, 0] * dq[3] + R[r, 1] * dq[4] + R[r, 2] * dq[5]
    for i in range(n):
        x[iq + i] += dq[6 + i]
    w, qx, qy, qz = x[X.QUAT], x[X.QUAT + 1], x[X.QUAT + 2], x[X.QUAT + 3]
    hx, hy, hz = 0.5 * dq[0], 0.5 * dq[1], 0.5 * dq[2]  # q (x) [1, dtheta/2], dtheta in body coordinates
    nw = w - qx * hx - qy * hy - qz * hz
    nx = qx + w * hx + qy * hz - qz * hy
    ny = qy + w * hy + qz * hx - qx * hz
    nz = qz + w * hz + qx * hy - qy * hx
    nq = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    x[X.QUAT], x[X.QUAT + 1], x[X.QUAT + 2], x[X.QUAT + 3] = nw / nq, nx / nq, ny / nq, nz / nq
    for i in range(n):                                  # the stop exactly (a projection, not a spring)
        lo, hi = cp[CP_HEAD + 3 * i], cp[CP_HEAD + 3 * i + 1]
        if x[iq + i] > hi:
            x[iq + i] = hi
        elif x[iq + i] < lo:
            x[iq + i] = lo
    # Lifting a point that the free step carried into the ground on a curved path (a body rolling on a hub, a link
    # sweeping along the ground) raises the potential energy by O(dt^2) that no velocity lost: take it out of the
    # kinetic energy (all velocities scaled alike, so no contact starts to approach), so that nothing is ever added.
    inverse_inertia(I6, R0, p, I_pay, x[iq:iq + n], W)
    e_pot = potential(I6, R0, p, I_pay, cp, g, x)
    e_kin = kinetic(W, nu)
    if e_kin + e_pot > e_ref and e_kin > 0.0:
        sc = math.sqrt(max(e_ref - e_pot, 0.0) / e_kin)
        for a in range(m):
            nu[a] *= sc
    R = R_from_quat(x[X.QUAT:X.QUAT + 4])
    for r in range(3):
        x[X.W_B + r] = nu[r]
        x[X.V_W + r] = R[r, 0] * nu[3] + R[r, 1] * nu[4] + R[r, 2] * nu[5]
    for i in range(n):
        x[iqd + i] = nu[6 + i]
    return 1 if n_hit > 0 else 0
