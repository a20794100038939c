"""Ground contact and joint stops: inelastic impulses and a position projection after each RK4 step (spec: Ground).

What the real vehicle has, beyond the thesis' free-flying model: a flat ground at world z = 0 that the landing gear
(four feet at body [+-w, +-w, -gear_h]), the rotor hubs (body [+-d, 0, 0], [0, +-d, 0]), the tip of every link
(the elbow, the end effector) and a held payload's centre of mass meet; and a mechanical stop at each joint
(q_lo <= q_i <= q_hi, outside the fcu's command limit). Nothing here acts while every point is above the ground and
every joint inside its stops: such a step is the thesis' plant's, to the bit.

After the RK4 step (`plant.kernels.rk4_kernel`), every violated constraint becomes a row of a time-stepping contact
problem on the generalized velocity nu = [w_B; v_B; q_dot] (body rate, body-frame velocity of the body origin, joint
rates), with W = M^-1 the inverse of the generalized inertia (taken column by column from the AB recursion with
zero velocities and zero gravity, `plant.kernels.ab_kernel`):

| row | Jacobian j (nu -> a velocity) | bound on its impulse |
|---|---|---|
| contact normal | world-up velocity of the point | lambda_n >= |lambda_t| / mu |
| contact friction x, y | world-horizontal velocity of the point | |lambda_t| <= mu lambda_n (a disc) |
| joint stop | -q_dot_i at q_hi, +q_dot_i at q_lo | lambda >= 0 |

The impulses are found by projected Gauss-Seidel in which every update is the exact minimum of the kinetic energy
T(nu + W J^T lambda) along one row over an interval that holds the current value, so T never rises (an inelastic
impact: no bounce, Coulomb friction, no energy added). Then the penetrations are removed by the same projection on
positions (the mass-weighted least displacement W J^T mu, mu >= 0, that lifts every violating point to the ground
and every joint back to its stop). A vehicle at rest on its feet with the motors off returns to the same state each
step: it lies still.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from plant.frames import R_from_quat
from plant.kernels import ab_kernel
from plant.state import X

if TYPE_CHECKING:
    from plant.model import Model

#: The packed contact options (`pack`), one float64 array the kernels take: friction coefficient, iterations, the
#: joint stops, the link lengths and the body's contact points.
CP_MU = 0
CP_ITERS = 1
CP_N = 2                  # joints
CP_NB = 3                 # body points
CP_REACH = 4              # m: the farthest body point from the body origin
CP_HEAD = 5
#: then per joint: q_lo, q_hi (rad), L (m); then per body point: x, y, z (m, body frame)
ITERS = 60                # Gauss-Seidel sweeps (a handful of contacts converge long before)
MARGIN_M = 1e-4           # m: a point this close above the ground is a contact (it can only be pushed, not pulled)
MARGIN_Q = 1e-4           # rad: a joint this close to its stop is at the stop (the same)
SUBSTEPS = 8              # RK4 sub-steps of a step that starts near the ground or a stop (`near`)
NEAR_M = 0.5              # m: "near the ground": the bounding sphere of every point within this of it
NEAR_Q = 0.1              # rad: "near a stop"
MAX_ROWS = 64


def pack(q_stop: np.ndarray, link_length: np.ndarray, gear_h: float, gear_w: float, d: float,
         mu: float) -> np.ndarray:
    """The contact options as the kernels take them: stops +-q_stop (rad, per joint), link lengths (m), the feet
    at body [+-gear_w, +-gear_w, -gear_h], the rotor hubs at distance d (m), friction coefficient mu."""
    n = int(np.size(link_length))
    feet = [(sx * gear_w, sy * gear_w, -gear_h) for sx in (1.0, -1.0) for sy in (1.0, -1.0)]
    hubs = [(d, 0.0, 0.0), (-d, 0.0, 0.0), (0.0, d, 0.0), (0.0, -d, 0.0)]
    pts = feet + hubs
    reach = max(float(np.linalg.norm(pt)) for pt in pts)
    out = [float(mu), float(ITERS), float(n), float(len(pts)), reach]
    for i in range(n):
        out += [-float(q_stop[i]), float(q_stop[i]), float(link_length[i])]
    for pt in pts:
        out += [float(v) for v in pt]
    a = np.array(out)
    a.setflags(write=False)
    return a


@njit(cache=True)
def arm_frames(R0, p, cp, q, Rl, ol):
    """Rotation body <- link i (Rl[i], the columns are link i's axes in body coordinates) and origin (ol[i], m,
    body) of every link, Eqs. (2.14)-(2.15): iR(i-1) = C(q_i) R0_i, o_i = o_(i-1) + R_(i-1) p_i."""
    n = q.shape[0]
    Rp = np.eye(3)
    o = np.zeros(3)
    for i in range(n):
        c, s = math.cos(q[i]), math.sin(q[i])
        Ri = np.empty((3, 3))                           # iR(i-1)
        for col in range(3):
            Ri[0, col] = c * R0[i, 0, col] + s * R0[i, 1, col]
            Ri[1, col] = -s * R0[i, 0, col] + c * R0[i, 1, col]
            Ri[2, col] = R0[i, 2, col]
        for r in range(3):
            o[r] = o[r] + Rp[r, 0] * p[i, 0] + Rp[r, 1] * p[i, 1] + Rp[r, 2] * p[i, 2]
        Rn = np.empty((3, 3))
        for r in range(3):
            for col in range(3):
                Rn[r, col] = Rp[r, 0] * Ri[col, 0] + Rp[r, 1] * Ri[col, 1] + Rp[r, 2] * Ri[col, 2]
        for r in range(3):
            ol[i, r] = o[r]
            for col in range(3):
                Rl[i, r, col] = Rn[r, col]
        Rp = Rn


@njit(cache=True)
def contact_points(R0, p, cp, I_pay, q, pts, link):
    """Every contact point in body coordinates (pts[k], m) and the link it is on (link[k]: 0 the body, i link i):
    the body's points, the tip of each link, a held payload's centre of mass. Returns how many."""
    n = q.shape[0]
    nb = int(cp[CP_NB])
    ob = CP_HEAD + 3 * n
    Rl = np.empty((n, 3, 3))
    ol = np.empty((n, 3))
    arm_frames(R0, p, cp, q, Rl, ol)
    k = 0
    for j in range(nb):
        for r in range(3):
            pts[k, r] = cp[ob + 3 * j + r]
        link[k] = 0
        k += 1
    for i in range(n):
        L = cp[CP_HEAD + 3 * i + 2]
        for r in range(3):
            pts[k, r] = ol[i, r] + Rl[i, r, 0] * L
        link[k] = i + 1
        k += 1
    mp = I_pay[3, 3]
    if mp > 0.0:                                        # h = m c in the last link's frame (Eq. 2.4)
        c0, c1, c2 = I_pay[2, 4] / mp, I_pay[0, 5] / mp, I_pay[1, 3] / mp
        for r in range(3):
            pts[k, r] = ol[n - 1, r] + Rl[n - 1, r, 0] * c0 + Rl[n - 1, r, 1] * c1 + Rl[n - 1, r, 2] * c2
        link[k] = n
        k += 1
    return k


@njit(cache=True)
def lowest_point(R0, p, cp, I_pay, x) -> float:
    """World height (m) of the lowest contact point of state x (ground at 0)."""
    n = (x.shape[0] - X.SIZE) // X.SIZE_N
    pts = np.empty((int(cp[CP_NB]) + n + 1, 3))
    link = np.empty(pts.shape[0], np.int64)
    k = contact_points(R0, p, cp, I_pay, x[X.Q:X.Q + n], pts, link)
    R = R_from_quat(x[X.QUAT:X.QUAT + 4])
    low = math.inf
    for j in range(k):
        h = x[X.P_W + 2] + R[2, 0] * pts[j, 0] + R[2, 1] * pts[j, 1] + R[2, 2] * pts[j, 2]
        low = min(low, h)
    return low


@njit(cache=True)
def near(I_pay, ground, cp, x) -> bool:
    """Whether state x starts a step near a contact: a joint within NEAR_Q of its stop, or (with ground) the body
    origin within the farthest point's reach + NEAR_M of the ground. No allocation: every free-flight step asks."""
    n = (x.shape[0] - X.SIZE) // X.SIZE_N
    arm = 0.0
    for i in range(n):
        qi = x[X.Q + i]
        if not (cp[CP_HEAD + 3 * i] + NEAR_Q < qi < cp[CP_HEAD + 3 * i + 1] - NEAR_Q):
            return True
        arm += cp[CP_HEAD + 3 * i + 2]
    if not ground:
        return False
    mp = I_pay[3, 3]
    if mp > 0.0:
        arm += math.sqrt(I_pay[2, 4] ** 2 + I_pay[0, 5] ** 2 + I_pay[1, 3] ** 2) / mp
    return x[X.P_W + 2] <= max(cp[CP_REACH], arm) + NEAR_M


@njit(cache=True)
def _jac_row(pt, lk, Rl, ol, d, out):
    """out = the row of nu -> d . (velocity of body point pt on link lk), all in body coordinates:
    v = v_B + w x pt + sum over joints i <= lk of q_dot_i z_i x (pt - o_i)."""
    out[0] = pt[1] * d[2] - pt[2] * d[1]             # d . (w x pt) = w . (pt x d)
    out[1] = pt[2] * d[0] - pt[0] * d[2]
    out[2] = pt[0] * d[1] - pt[1] * d[0]
    out[3], out[4], out[5] = d[0], d[1], d[2]
    for i in range(out.shape[0] - 6):
        out[6 + i] = 0.0
    for i in range(lk):
        z0, z1, z2 = Rl[i, 0, 2], Rl[i, 1, 2], Rl[i, 2, 2]
        r0, r1, r2 = pt[0] - ol[i, 0], pt[1] - ol[i, 1], pt[2] - ol[i, 2]
        c0, c1, c2 = z1 * r2 - z2 * r1, z2 * r0 - z0 * r2, z0 * r1 - z1 * r0
        out[6 + i] = d[0] * c0 + d[1] * c1 + d[2] * c2


@njit(cache=True)
def inverse_inertia(I6, R0, p, I_pay, q, W):
    """W = M^-1 for nu = [w_B; v_B; q_dot] at joint angles q: column j is the AB recursion's accelerations for a
    unit generalized force j with zero velocities, zero gravity and no other force (Eqs. 2.19-2.37)."""
    n = q.shape[0]
    m = 6 + n
    z3, zn = np.zeros(3), np.zeros(n)
    f0 = np.zeros(6)
    tau = np.zeros(n)
    a0 = np.empty(6)
    qdd = np.empty(n)
    Is = np.empty((6, 6))
    bs = np.empty(6)
    for j in range(m):
        for r in range(6):
            f0[r] = 0.0
        for r in range(n):
            tau[r] = 0.0
        if j < 6:
            f0[j] = 1.0
        else:
            tau[j - 6] = 1.0
        ab_kernel(I6, R0, p, I_pay, z3, z3, q, zn, tau, f0, a0, qdd, Is, bs)
        for r in range(6):
            W[r, j] = a0[r]
        for r in range(n):
            W[6 + r, j] = qdd[r]


@njit(cache=True)
def _solve_spd(A, b, out, rel_eps) -> None:
    """out = (A + eps 1)^-1 b for a symmetric positive semi-definite A (Cholesky; eps = rel_eps times A's mean
    diagonal: 1e-10 makes redundant rows, four feet on 6 + n degrees of freedom, solvable without changing what it
    dissipates; 0 for a definite A)."""
    r = A.shape[0]
    tr = 0.0
    for i in range(r):
        tr += A[i, i]
    eps = rel_eps * tr / r
    L = np.zeros((r, r))
    for j in range(r):
        s = A[j, j] + eps
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, r):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    y = np.empty(r)
    for i in range(r):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(r - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, r):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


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


@njit(cache=True)
def kinetic(W, nu) -> float:
    """Kinetic energy 1/2 nu^T M nu (J) with W = M^-1 (`inverse_inertia`)."""
    y = np.empty(nu.shape[0])
    _solve_spd(W, nu, y, 0.0)
    s = 0.0
    for a in range(nu.shape[0]):
        s += nu[a] * y[a]
    return 0.5 * s


@njit(cache=True)
def potential(I6, R0, p, I_pay, cp, g, x) -> float:
    """Gravitational potential energy (J, ground at z = 0) of body, links and a held payload: g sum m_i z_i with
    m_i z_i = m_i p_z + e_z . R (m_i o_i + R_i h_i), h_i = m_i s_i from the spatial inertias (Eq. 2.4)."""
    n = (x.shape[0] - X.SIZE) // X.SIZE_N
    R = R_from_quat(x[X.QUAT:X.QUAT + 4])
    Rl = np.empty((n, 3, 3))
    ol = np.empty((n, 3))
    arm_frames(R0, p, cp, x[X.Q:X.Q + n], Rl, ol)
    pz = x[X.P_W + 2]
    mz = I6[0, 3, 3] * pz + I6[0, 2, 4] * R[2, 0] + I6[0, 0, 5] * R[2, 1] + I6[0, 1, 3] * R[2, 2]
    for i in range(n):
        mi = I6[i + 1, 3, 3]
        h0, h1, h2 = I6[i + 1, 2, 4], I6[i + 1, 0, 5], I6[i + 1, 1, 3]
        if i == n - 1:
            mi += I_pay[3, 3]
            h0, h1, h2 = h0 + I_pay[2, 4], h1 + I_pay[0, 5], h2 + I_pay[1, 3]
        for r in range(3):
            c = mi * ol[i, r] + Rl[i, r, 0] * h0 + Rl[i, r, 1] * h1 + Rl[i, r, 2] * h2
            mz += R[2, r] * c
        mz += mi * pz
    return g * mz


def point_names(n_links: int, payload: bool = False) -> list[str]:
    """What each of `contact_points`' points is, in its order (for a reason a user reads)."""
    names = [f"foot {i + 1}" for i in range(4)] + [f"rotor {i + 1} hub" for i in range(4)]
    names += [f"link {i + 1} tip" for i in range(n_links - 1)] + ["end effector"]
    return names + (["payload"] if payload else [])


def point_heights(model: Model, quat: np.ndarray, z: float, q: np.ndarray,
                  I_pay: np.ndarray | None = None) -> np.ndarray:
    """World heights (m, ground at 0) of every contact point (`point_names`' order) for attitude quat [w,x,y,z]
    (body -> world), body-origin height z (m) and joint angles q (rad)."""
    n = model.n_links
    Ip = np.zeros((6, 6)) if I_pay is None else np.asarray(I_pay, dtype=float)
    pts = np.empty((int(model.contact[CP_NB]) + n + 1, 3))
    link = np.empty(pts.shape[0], np.int64)
    k = contact_points(model.link_R0, model.link_p, model.contact, Ip, np.asarray(q, dtype=float), pts, link)
    R = R_from_quat(np.asarray(quat, dtype=float))
    return np.asarray(float(z) + pts[:k] @ R[2, :])
