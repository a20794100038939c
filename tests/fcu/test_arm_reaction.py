"""The arm's reaction (`fcu.arm_reaction`) against momentum conservation: with no external force the centre of
mass stays put, so the body origin accelerates by minus the second derivative of the arm's mass offset, which
forward kinematics alone gives."""

from __future__ import annotations

import math

import numpy as np

from fcu.arm_reaction import arm_reaction
from plant import dynamics
from plant.frames import R_from_quat
from plant.model import Model
from plant.state import X, initial_state

DT_US = 1000


def test_the_arms_reaction_is_what_keeps_the_centre_of_mass_still() -> None:
    # GIVEN the vehicle in free space (g = 0, rotors off), the arm swung by sinusoidal joint torques (tens of degrees)
    model = Model.build(g=0.0, q_stop=math.inf)                # free joints: no stop within the swing
    n = model.n_links
    x = initial_state(model, altitude=50.0)
    x[X.OMEGA + X.OMEGA_N * n:X.OMEGA + X.OMEGA_N * n + 4] = 0.0
    iq, iqd, itau = X.Q, X.Q_DOT + X.Q_DOT_N * n, X.TAU + X.TAU_N * n
    xs = [x.copy()]
    for k in range(1000):
        t = k * DT_US * 1e-6
        tau_c = np.array([0.03 * math.sin(3.0 * t), -0.02 * math.cos(2.0 * t)])
        x = dynamics.step(model, x, np.zeros(4), tau_c, k * DT_US, dt_us=DT_US, ground=False).x
        xs.append(x.copy())
    xs = np.array(xs)
    # the arm's mass offset from the body origin, by forward kinematics (thin rods: mass at mid-link), in world
    pts = dynamics.arm_points_rows(model, xs[:, iq:iq + n])
    mids = 0.5 * (pts[:, :-1] + pts[:, 1:])
    c_B = np.einsum("i,kij->kj", model.link_mass, mids) / model.m_total
    c_W = np.array([R_from_quat(xk[X.QUAT:X.QUAT + 4]) @ c for xk, c in zip(xs, c_B, strict=True)])
    dt = DT_US * 1e-6
    c_dd = (c_W[2:] - 2.0 * c_W[1:-1] + c_W[:-2]) / dt ** 2
    I_pay = np.zeros((6, 6))
    mdl = (model.inertia6, model.link_R0, model.link_p, model.m_total)
    out = np.empty(3)
    worst, scale = 0.0, 0.0
    for k in range(1, len(xs) - 1):
        xk = xs[k]
        arm = (xk[iq:iq + n].copy(), xk[iqd:iqd + n].copy(), xk[itau:itau + n].copy())
        arm_reaction(mdl, I_pay, xk[X.W_B:X.W_B + 3].copy(), arm, np.zeros(6), out)
        d_W = R_from_quat(xk[X.QUAT:X.QUAT + 4]) @ out
        # THEN the body origin's predicted acceleration is minus the mass offset's (the centre of mass stays still)
        worst = max(worst, float(np.abs(d_W + c_dd[k - 1]).max()))
        scale = max(scale, float(np.abs(c_dd[k - 1]).max()))
    assert scale > 0.02                                       # the arm does push the body
    assert worst < 1e-3 * scale + 1e-6, (worst, scale)


def test_a_still_arm_under_a_pure_force_adds_nothing() -> None:
    # GIVEN the arm straight down and still, the rotors' collective force along the body z and no moment: the
    # whole vehicle translates as one body (the force acts in line with the centre of mass)
    model = Model.build()
    mdl = (model.inertia6, model.link_R0, model.link_p, model.m_total)
    out = np.empty(3)
    arm = (np.zeros(2), np.zeros(2), np.zeros(2))
    arm_reaction(mdl, np.zeros((6, 6)), np.zeros(3), arm, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 44.5]), out)
    np.testing.assert_allclose(out, 0.0, atol=1e-12)
