"""Ground contact and joint stops: inelastic impulses and a position projection after each RK4 step (spec: Ground).

What the real vehicle has, beyond the thesis' free-flying model: a flat ground at world z = 0 that the landing gear
(four feet at body [+-w, +-w, -gear_h]), the rotor hubs (body [+-d, 0, 0], [0, +-d, 0]), the tip of every link
(the elbow, the end effector) and a held payload's centre of mass meet; and a mechanical stop at each joint
(q_lo <= q_i <= q_hi, outside the fcu's command limit). Nothing here acts while every point is above the ground and
every joint inside its stops: such a step is the thesis' plant's, to the bit.

After the RK4 step (`plant.kernels.rk4_kernel`), every violated constraint becomes a row of a time-stepping contact
problem on the generalized velocity nu = [w_B; v_B; q_dot] (body rate, body-frame velocity of the body origin, joint
rates), with W = M^-1 the inverse of the generalized inertia (taken column by column from the AB recursion with
zero velocities and zero gravity, `plant.ab.ab_kernel`):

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

from plant.ab import ab_kernel
from plant.contact_layout import CP_HEAD, CP_ITERS, CP_MU, CP_N, CP_NB, CP_REACH, ITERS, pack  # noqa: F401
from plant.frames import R_from_quat
from plant.state import X

if TYPE_CHECKING:
    from plant.model import Model

MARGIN_M = 1e-4           # m: a point this close above the ground is a contact (it can only be pushed, not pulled)
MARGIN_Q = 1e-4           # rad: a joint this close to its stop is at the stop (the same)
SUBSTEPS = 8              # RK4 sub-steps of a step that starts near the ground or a stop (`near`)
NEAR_M = 0.5              # m: "near the ground": the bounding sphere of every point within this of it
NEAR_Q = 0.1              # rad: "near a stop"
MAX_ROWS = 64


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
