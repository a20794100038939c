"""Ground contact and joint stops (plant.contact): lies still at rest, never passes a stop or the ground, never adds
energy, and leaves a step that meets neither untouched.

Expectations are independent of the contact code: Pinocchio's energy of the states, the forward kinematics of
`plant.dynamics.arm_points`, hand-derived resting heights.
"""

from __future__ import annotations

import math

import numpy as np
import pinref
import pytest

from plant import contact, contact_solve, dynamics
from plant.frames import R_from_quat, quat_from_euler
from plant.model import Model
from plant.state import Layout, initial_state

DT_US = 2500
ZERO4 = np.zeros(4)


def _heights(model: Model, x: np.ndarray) -> np.ndarray:
    """World heights of the feet, hubs and link tips from `dynamics.arm_points` (an independent kinematics)."""
    lay = Layout(model.n_links)
    R = R_from_quat(x[lay.quat])
    w, h, d = model.gear_w, model.gear_h, model.d
    body = [[sx * w, sy * w, -h] for sx in (1, -1) for sy in (1, -1)] + [[d, 0, 0], [-d, 0, 0], [0, d, 0],
                                                                         [0, -d, 0]]
    pts = np.vstack([np.array(body), dynamics.arm_points(model, x[lay.q])[1:]])
    return x[lay.p_W][2] + pts @ R[2, :]


def _fly(model, x, seconds, tau=None, t0_us=0):
    lay = Layout(model.n_links)
    tc = np.zeros(model.n_links) if tau is None else np.asarray(tau, dtype=float)
    xs, contacts = [x], []
    for k in range(int(round(seconds / (DT_US * 1e-6)))):
        r = dynamics.step(model, x, ZERO4, tc, t0_us + k * DT_US)
        x = r.x
        xs.append(x)
        contacts.append(r.contact)
        assert np.all(np.isfinite(x))
    del lay
    return np.array(xs), np.array(contacts)


def test_point_heights_are_the_arm_kinematics(model: Model, rng) -> None:
    # GIVEN random attitudes, heights and joint angles THEN plant.contact's points are dynamics.arm_points'
    lay = Layout(model.n_links)
    for _ in range(50):
        x = initial_state(model)
        x[lay.quat] = quat_from_euler(*rng.uniform(-math.pi, math.pi, 3))
        x[lay.p_W] = [0.0, 0.0, rng.uniform(0.0, 3.0)]
        x[lay.q] = rng.uniform(-2.6, 2.6, model.n_links)
        h = contact.point_heights(model, x[lay.quat], x[lay.p_W][2], x[lay.q])
        assert np.allclose(h, _heights(model, x), atol=1e-12)


def test_at_rest_on_the_ground_with_motors_off_the_vehicle_lies_still(model: Model) -> None:
    # GIVEN the vehicle on its gear, rotors stopped, arm hanging WHEN 2 s pass
    x0 = initial_state(model, on_ground=True)
    xs, contacts = _fly(model, x0, 2.0)
    # THEN it is in contact on every step (no touchdown / lift-off chatter) and does not move
    assert contacts.all()
    assert np.max(np.abs(xs - x0)) < 1e-9
    assert xs[-1][Layout(2).p_W][2] == pytest.approx(model.gear_h, abs=1e-12)


def test_a_fall_with_the_arm_swinging_stays_above_the_ground_and_never_gains_energy(model: Model) -> None:
    # GIVEN the vehicle 3 m up, tilted 20 deg, the arm swinging at 3 and -4 rad/s, motors off
    lay = Layout(model.n_links)
    x = initial_state(model, altitude=3.0)
    x[lay.omega] = 0.0
    x[lay.quat] = quat_from_euler(math.radians(20), math.radians(-10), 0.3)
    x[lay.q] = [0.5, -0.3]
    x[lay.q_dot] = [3.0, -4.0]
    pm, pd = pinref.build(model)
    xs, contacts = _fly(model, x, 4.0)
    E = np.array([pinref.energy(model, xk, pm, pd) for xk in xs])
    # THEN no point ends a step more than 2 mm below the ground (the projection is linearised: an impact's rotation
    # leaves a residual the next step takes out), no joint beyond its stops
    assert min(_heights(model, xk).min() for xk in xs) >= -2e-3
    assert np.max(np.abs(xs[:, lay.q])) <= model.q_stop + 1e-12
    # AND the energy never rises (by more than RK4's drift) over any second: the contacts only dissipate
    rise = max(E[k:k + 401].max() - E[k] for k in range(len(E) - 1))
    assert rise <= 1e-6, f"energy rose {rise:.3e} J"
    assert E[-1] < E[0] - 1.0                   # the impact took energy out
    # AND it comes to rest, touching the ground on every one of the last 400 steps
    assert contacts[-400:].all() and np.max(np.abs(xs[-1][lay.q_dot])) < 1e-6


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_joint_driven_into_its_stop_stays_there(model: Model, sign: float) -> None:
    # GIVEN free flight (ground off), joint 1 at 140 deg moving at 3 rad/s towards its stop, the motor at full torque
    lay = Layout(model.n_links)
    x = initial_state(model, altitude=50.0)
    x[lay.omega] = 0.0
    x[lay.q] = [sign * math.radians(140.0), 0.0]
    x[lay.q_dot] = [sign * 3.0, 0.0]
    for k in range(800):
        r = dynamics.step(model, x, ZERO4, np.array([sign * model.tau_max, 0.0]), k * DT_US, ground=False)
        x = r.x
        # THEN the joint never passes the stop (q_stop = 150 deg) and rests on it
        assert abs(x[lay.q][0]) <= model.q_stop + 1e-12
    assert x[lay.q][0] == pytest.approx(sign * model.q_stop, abs=1e-9) and abs(x[lay.q_dot][0]) < 1e-6


def test_a_joint_stop_is_inelastic(model: Model) -> None:
    # GIVEN free fall without gravity or torque, joint 2 swinging into its stop at 4 rad/s
    m0 = Model.build(g=0.0)
    lay = Layout(m0.n_links)
    x = initial_state(m0, altitude=50.0)
    x[lay.omega] = 0.0
    x[lay.q] = [0.0, math.radians(145.0)]
    x[lay.q_dot] = [0.0, 4.0]
    pm, pd = pinref.build(m0)
    import pinocchio as pin
    pm.gravity = pin.Motion.Zero()
    E = [pinref.energy(m0, x, pm, pd)]
    hit = None
    for k in range(400):
        x = dynamics.step(m0, x, ZERO4, np.zeros(2), k * DT_US, ground=False).x
        E.append(pinref.energy(m0, x, pm, pd))
        assert x[lay.q][1] <= m0.q_stop + 1e-12
        if hit is None and x[lay.q][1] >= m0.q_stop - contact.MARGIN_Q:     # at the stop (within its margin)
            hit = x[lay.q_dot][1]
    # THEN it stops on the stop without bouncing back (restitution 0: the joint rate after the impact is ~0, not
    # negative), the impact took energy out and none ever came in (the whole vehicle turns on, at one rate)
    assert hit is not None and abs(hit) < 0.01 * 4.0          # restitution below 1 %
    assert max(np.diff(E)) <= 1e-9 and E[-1] < E[0] - 0.01


def test_a_step_that_meets_neither_ground_nor_stop_is_untouched(model: Model, rng) -> None:
    # GIVEN random states high above the ground with the joints inside their stops
    lay = Layout(model.n_links)
    for _ in range(50):
        x = initial_state(model, altitude=float(rng.uniform(2.5, 20.0)))
        x[lay.quat] = quat_from_euler(*rng.uniform(-math.pi, math.pi, 3))
        x[lay.q] = rng.uniform(-2.5, 2.5, 2)
        x[lay.v_W] = rng.uniform(-5, 5, 3)
        before = x.copy()
        # THEN the contact pass reports nothing and changes not a bit
        assert contact_solve.resolve(model.inertia6, model.link_R0, model.link_p, np.zeros((6, 6)), model.g, True,
                               model.contact, x) == 0
        assert x.tobytes() == before.tobytes()
