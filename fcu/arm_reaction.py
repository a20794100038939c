"""The arm's push on the vehicle, from the nominal model: what the position loop feeds forward while the arm moves.

A moving arm shifts the centre of mass and pushes on the body; PX4's position loop sees that as a disturbance and
corrects it after the fact. The fcu's nominal articulated-body model (`plant.ab.ab_kernel`, Eqs. 2.19-2.37)
at the measured joints and torques predicts the body origin's acceleration under a given body wrench; the point
mass the position loop assumes predicts F / m_total. Their difference is the arm's reaction (body frame), which
the position loop subtracts from its acceleration setpoint so that the vehicle, not the system's centre of mass,
stays where it is. Gravity acts alike on every link, so it is left out of both (it adds no relative motion).

| symbol | meaning | unit |
|---|---|---|
| f0 | the body wrench [M; F] the rotors are asked for (body) | N m, N |
| a0 | the body origin's acceleration the AB model gives under f0, arm moving | m/s^2 |
| d | a0 - F / m_total: the arm's reaction on the body origin (body) | m/s^2 |
"""

from __future__ import annotations

import numpy as np
from numba import njit

from plant.ab import ab_kernel


@njit(cache=True)
def arm_reaction(model, I_pay, w_B, arm, f0, out) -> None:
    """The arm's reaction d (body, m/s^2) into out: the body origin's acceleration of the nominal AB model under
    the body wrench f0 ([M; F], N m / N, body) minus the point mass's F / m_total.

    model: (I6, R0, p, m_total) of the nominal model (`plant.model.Model`'s packing; m_total with the payload),
    I_pay: the held payload's spatial inertia (6x6, zeros: none), w_B: body rates (rad/s), arm: (q, qd, tau) the
    measured joint angles, rates and delivered torques.
    """
    I6, R0, p, m_total = model
    q, qd, tau = arm
    n = q.shape[0]
    a0 = np.empty(6)
    qdd = np.empty(n)
    Is = np.empty((6, 6))
    bs = np.empty(6)
    ab_kernel(I6, R0, p, I_pay, w_B, np.zeros(3), q, qd, tau, f0, a0, qdd, Is, bs)
    for i in range(3):
        out[i] = a0[3 + i] - f0[3 + i] / m_total
