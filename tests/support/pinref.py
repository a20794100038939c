"""Pinocchio model of the same vehicle: the independent reference for the AB recursion (tests and bench only)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from plant.model import P_ARM, Model


def build(model: Model, payload_I6: np.ndarray | None = None) -> tuple[pin.Model, pin.Data]:
    """A free-flyer base plus revolute-z links placed as in Eqs. (2.14)-(2.15); spatial inertias converted."""
    pm = pin.Model()
    pm.gravity = pin.Motion(np.array([0.0, 0.0, -model.g]), np.zeros(3))
    jid = pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    pm.appendBodyToJoint(jid, pin.Inertia(model.m_b, np.zeros(3), np.array(model.I_b)), pin.SE3.Identity())
    parent = jid
    n = model.n_links
    for i in range(n):
        # Placement of frame i in frame i-1: v_parent = R v_child with R = (iR(i-1) at q=0)^T.
        rot = P_ARM.T if i == 0 else np.eye(3)
        place = pin.SE3(rot, np.array(model.link_p[i]))
        jid = pm.addJoint(parent, pin.JointModelRZ(), place, f"joint{i + 1}")
        m = float(model.link_mass[i])
        L = float(model.link_length[i])
        c = np.array([L / 2, 0.0, 0.0])
        I_c = m * L * L / 12.0 * np.diag([0.0, 1.0, 1.0])     # thin rod about its centre
        inertia = pin.Inertia(m, c, I_c)
        if i == n - 1 and payload_I6 is not None and payload_I6[3, 3] > 0:
            mp = payload_I6[3, 3]
            h = np.array([payload_I6[2, 4], payload_I6[0, 5], payload_I6[1, 3]])
            cp = h / mp
            Ip_o = payload_I6[:3, :3]
            Ip_c = Ip_o - mp * (np.dot(cp, cp) * np.eye(3) - np.outer(cp, cp))
            inertia = inertia + pin.Inertia(mp, cp, Ip_c)
        pm.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    return pm, pm.createData()


def config(quat_wxyz: np.ndarray, q: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """Pinocchio configuration [p, qx, qy, qz, qw, q...]."""
    p = np.zeros(3) if p is None else p
    w, x, y, z = quat_wxyz
    return np.concatenate([p, [x, y, z, w], q])


def energy(model: Model, x: np.ndarray, pm: pin.Model | None = None, pd: pin.Data | None = None) -> float:
    """Pinocchio's mechanical energy of plant state x (J): kinetic + gravitational, ground at z = 0 (no payload)."""
    from plant.frames import R_from_quat
    from plant.state import Layout

    if pm is None or pd is None:
        pm, pd = build(model)
    lay = Layout(model.n_links)
    R = R_from_quat(x[lay.quat])
    qpin = config(x[lay.quat], x[lay.q], x[lay.p_W])
    v = np.concatenate([R.T @ x[lay.v_W], x[lay.w_B], x[lay.q_dot]])
    return float(pin.computeKineticEnergy(pm, pd, qpin, v) + pin.computePotentialEnergy(pm, pd, qpin))
