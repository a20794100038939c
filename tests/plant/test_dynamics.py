"""Hand-derived physics checks of the plant core: hover, actuators, frames, payload, mixer, ground, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant import dynamics
from plant.frames import euler_from_quat, quat_from_euler
from plant.model import Model, default_model
from plant.payload import Payload, PayloadSchedule, delta1
from plant.state import Layout, initial_state

DT = dynamics.DT_US * 1e-6


def _fly(model, x, omega_c, tau_c, seconds, t0_us=0, **kw):
    xs = [x]
    for k in range(int(round(seconds / DT))):
        x = dynamics.step(model, x, omega_c, tau_c, t0_us + k * dynamics.DT_US, **kw).x
        xs.append(x)
    return xs


def test_hover_holds_position_and_attitude(model: Model) -> None:
    # GIVEN thrust m_total g from four rotors at hover speed, level, arm at rest hanging down
    lay = Layout(model.n_links)
    x0 = initial_state(model)
    assert 4 * model.b * model.omega_hover ** 2 == pytest.approx(model.m_total * model.g, rel=1e-12)
    # WHEN it flies for 10 s with the hover command held
    xs = _fly(model, x0, np.full(4, model.omega_hover), np.zeros(2), 10.0)
    # THEN it stays put
    assert np.linalg.norm(xs[-1][lay.p_W] - x0[lay.p_W]) < 1e-3
    assert np.max(np.abs(euler_from_quat(xs[-1][lay.quat]))) < 1e-6


def test_rotor_time_constant(model: Model) -> None:
    # GIVEN the rotor law w_dot = -(k_i/I_r)(w - w_c): time constant I_r/k_i = 40.887 ms (hand value)
    lay = Layout(model.n_links)
    x = initial_state(model)
    w0, w1 = model.omega_hover, model.omega_hover + 100.0
    # WHEN the command steps by 100 rad/s, THEN the response is first order with tau = 40.9 ms +- 1 %
    xs = _fly(model, x, np.full(4, w1), np.zeros(2), 0.1, ground=False)
    t = np.arange(len(xs)) * DT
    w = np.array([xx[lay.omega][0] for xx in xs])
    k = np.searchsorted(w, w0 + (1 - math.exp(-1)) * (w1 - w0))
    # linear interpolation of the 63.2 % crossing
    frac = (w0 + (1 - math.exp(-1)) * (w1 - w0) - w[k - 1]) / (w[k] - w[k - 1])
    tau = t[k - 1] + frac * DT
    assert tau == pytest.approx(0.0409, rel=0.01)
    assert tau == pytest.approx(40.887e-6 / 0.001, rel=1e-3)


def test_arm_actuator_is_critically_damped_at_150_rad_s(model: Model) -> None:
    # GIVEN a joint torque command step of 0.5 N m
    lay = Layout(model.n_links)
    xs = _fly(model, initial_state(model), np.full(4, model.omega_hover), np.array([0.5, -0.3]), 0.1, ground=False)
    t = np.arange(len(xs)) * DT
    tau = np.array([xx[lay.tau] for xx in xs])
    # THEN it follows 1 - (1 + wn t) e^(-wn t) with wn = 150 rad/s, with no overshoot
    wn = 150.0
    expect = 1.0 - (1.0 + wn * t) * np.exp(-wn * t)
    # (tolerance: RK4's own error at wn dt = 0.375 is ~3e-4; wn = 140 or 160 would miss by ~3e-2)
    assert np.max(np.abs(tau[:, 0] / 0.5 - expect)) < 1e-3
    assert np.max(np.abs(tau[:, 1] / -0.3 - expect)) < 1e-3
    assert tau[:, 0].max() <= 0.5 * (1 + 1e-9) and tau[:, 1].min() >= -0.3 * (1 + 1e-9)


def test_arm_frame_at_q1_plus_90_points_left(model: Model) -> None:
    # GIVEN q1 = +90 deg, q2 = 0: THEN the arm points along +y_b (the body's left)
    pts = dynamics.arm_points(model, np.array([math.pi / 2, 0.0]))
    np.testing.assert_allclose(pts[-1], [0.0, 1.0, 0.0], atol=1e-12)
    # and at q = 0 it hangs straight down
    np.testing.assert_allclose(dynamics.arm_points(model, np.zeros(2))[-1], [0.0, 0.0, -1.0], atol=1e-12)


def test_positive_roll_accelerates_toward_minus_y_world(model: Model) -> None:
    # GIVEN a positive roll of 10 deg and hover thrust
    lay = Layout(model.n_links)
    x = initial_state(model)
    x[lay.quat] = quat_from_euler(math.radians(10), 0.0, 0.0)
    xdot = dynamics.derivative(model, x, np.full(4, model.omega_hover), np.zeros(2))
    # THEN the vehicle accelerates toward -y of the NWU world (east)
    assert xdot[lay.v_W][1] == pytest.approx(-model.g * math.sin(math.radians(10)), rel=1e-9)


@pytest.mark.parametrize("m_p", [0.0, 0.3])
def test_static_holding_torque_matches_hand_derivation(model: Model, m_p: float) -> None:
    # GIVEN the arm horizontal to the left (q1 = 90 deg, q2 = 0), level, at rest, optional point payload
    m1, m2 = model.link_mass
    L1, L2 = model.link_length
    g = model.g
    tau1 = g * (m1 * L1 / 2 + m2 * (L1 + L2 / 2) + m_p * (L1 + L2))     # hand-derived
    tau2 = g * (m2 * L2 / 2 + m_p * L2)
    # the base carries the total weight and the arm's moment about x_b
    f0 = np.array([tau1, 0.0, 0.0, 0.0, 0.0, (model.m_total + m_p) * g])
    r = dynamics.ab_forward(model, np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([math.pi / 2, 0.0]),
                            np.zeros(2), np.array([tau1, tau2]), f0, Payload(m_p) if m_p else None)
    # THEN nothing accelerates
    assert np.max(np.abs(np.concatenate([r.w_dot, r.a_lin, r.q_ddot]))) < 1e-12


def _velocity_change_over_event(model: Model, dt_us: int, t_event: float, grab: bool) -> float:
    """Largest velocity change over the step that starts at a grasp (or release) at t_event."""
    lay = Layout(model.n_links)
    sched = PayloadSchedule(Payload(0.3), ((0.5, 1.0),))
    vel = np.r_[lay.v_W, lay.w_B, lay.q_dot]
    x = initial_state(model)
    k_event = int(round(t_event / (dt_us * 1e-6)))
    for k in range(k_event + 1):
        t_us = k * dt_us
        pay = sched.payload if sched.held(t_us * 1e-6) else None
        xn = dynamics.step(model, x, np.full(4, model.omega_hover), np.array([0.3, 0.1]), t_us, dt_us,
                           delta=delta1, payload=pay).x
        if k == k_event:
            assert sched.held(t_us * 1e-6) == grab
            return float(np.max(np.abs(xn[vel] - x[vel])))
        x = xn
    raise AssertionError("unreachable")


@pytest.mark.parametrize(("t_event", "grab"), [(0.5, True), (1.0, False)])
def test_velocities_are_continuous_across_grasp_and_release(model: Model, t_event: float, grab: bool) -> None:
    # GIVEN a 0.3 kg payload grasped at 0.5 s and released at 1.0 s while the arm swings
    # WHEN the step across the event is halved
    dv = {dt_us: _velocity_change_over_event(model, dt_us, t_event, grab) for dt_us in (2500, 1250)}
    # THEN the velocity change over it halves too: the accelerations jump, the velocities do not
    # (an impulsive grasp would change the velocities by the same amount whatever the step)
    assert 1.6 < dv[2500] / dv[1250] < 2.4, dv


def test_mixer_and_inverse_round_trip(model: Model, rng: np.random.Generator) -> None:
    for _ in range(100):
        w = rng.uniform(300, 1500, 4)
        wr = dynamics.mixer(model, w)
        w_back, clipped = dynamics.mixer_inverse(model, wr)
        assert clipped == 0
        np.testing.assert_allclose(w_back, w, rtol=1e-12)
    # hand values of Eqs. 2.41-2.44 for one rotor spinning at 1000 rad/s (rotor 4)
    mt = dynamics.mixer(model, np.array([0.0, 0.0, 0.0, 1000.0]))
    np.testing.assert_allclose(mt, [model.d * model.b * 1e6, 0.0, -model.K_d * 1e6, model.b * 1e6])
    # a yaw moment beyond what the rotors can give is clipped and counted
    _, clipped = dynamics.mixer_inverse(model, np.array([0.0, 0.0, 0.5, model.m_total * model.g]))
    assert clipped == 2


def test_gyroscopic_torque_hand_value(model: Model) -> None:
    ga = dynamics.gyro_torque(model, np.array([0.1, 0.2, 0.3]), np.array([1000.0, 900.0, 1000.0, 900.0]))
    s = model.I_r * 200.0                        # sum (-1)^(i+1) w_i = 200 rad/s
    np.testing.assert_allclose(ga, [0.2 * s, -0.1 * s, 0.0])


def test_ground_stops_the_fall_and_thrust_lifts_off(model: Model) -> None:
    # GIVEN a vehicle on the ground with rotors stopped: it rests at gear height
    lay = Layout(model.n_links)
    x = initial_state(model, on_ground=True)
    r = dynamics.step(model, x, np.zeros(4), np.zeros(2), 0)
    assert r.contact and abs(r.x[lay.p_W][2] - model.gear_h) < 1e-12 and np.all(np.abs(r.x[lay.v_W]) < 1e-12)
    # WHEN the rotors spin up past hover THEN it lifts off
    x = r.x
    for k in range(400):
        x = dynamics.step(model, x, np.full(4, 1.1 * model.omega_hover), np.zeros(2), k * 2500).x
    assert x[lay.p_W][2] > model.gear_h + 0.01


# --- bad input --------------------------------------------------------------------------------------------------

def test_bad_shapes_and_values_raise_value_error_naming_the_argument(model: Model) -> None:
    x = initial_state(model)
    ok = dict(quat=np.array([1.0, 0, 0, 0]), w_B=np.zeros(3), q=np.zeros(2), q_dot=np.zeros(2), tau=np.zeros(2),
              f0=np.zeros(6))
    for name, bad in [("w_B", np.zeros(4)), ("q", [np.nan, 0.0]), ("tau", np.zeros(3)), ("f0", [np.inf] * 6),
                      ("quat", [1.0, 1.0, 0, 0]), ("q_dot", "fast")]:
        with pytest.raises(ValueError, match=name):
            dynamics.ab_forward(model, **{**ok, name: bad})
    with pytest.raises(ValueError, match="omega_c"):
        dynamics.step(model, x, np.array([1.0, np.nan, 0, 0]), np.zeros(2), 0)
    with pytest.raises(ValueError, match="x"):
        dynamics.step(model, x[:-1], np.zeros(4), np.zeros(2), 0)
    with pytest.raises(ValueError, match="t_us"):
        dynamics.step(model, x, np.zeros(4), np.zeros(2), 0.5)
    with pytest.raises(ValueError, match="delta"):
        dynamics.step(model, x, np.zeros(4), np.zeros(2), 0, delta=lambda t: np.array([np.nan, 0, 0]))


def test_a_diverging_step_raises_instead_of_returning_nan(model: Model) -> None:
    # GIVEN a state spinning so fast that one 2.5 ms RK4 step overflows
    lay = Layout(model.n_links)
    x = initial_state(model)
    x[lay.q_dot] = [1e200, -1e200]
    # THEN the step says so, never returns a non-finite state
    with pytest.raises(dynamics.Diverged, match="non-finite"):
        dynamics.step(model, x, np.zeros(4), np.zeros(2), 0)


def test_arm_points_rows_is_arm_points_on_every_row(model: Model, rng) -> None:
    # GIVEN random joint angles WHEN forward kinematics runs on all rows at once (the recorder's batch)
    Q = rng.uniform(-3, 3, (50, model.n_links))
    P = dynamics.arm_points_rows(model, Q)
    # THEN each row is what the one-configuration function gives
    for k in range(Q.shape[0]):
        np.testing.assert_allclose(P[k], dynamics.arm_points(model, Q[k]), atol=1e-12)
    with pytest.raises(ValueError, match="Q"):
        dynamics.arm_points_rows(model, np.zeros((3, model.n_links + 1)))


def test_plant_fast_path_is_step_bit_for_bit():
    # GIVEN random states and commands, with Delta1 and a payload
    model = default_model()
    rng = np.random.default_rng(11)
    lay = Layout(model.n_links)
    plant = dynamics.Plant(model, delta1, ground=True)
    I_pay = Payload(0.3).spatial_inertia(model)
    for _ in range(20):
        x = initial_state(model)
        x[lay.w_B] = rng.normal(0, 0.5, 3)
        x[lay.q] = rng.uniform(-1, 1, 2)
        x[lay.q_dot] = rng.normal(0, 1, 2)
        wc = rng.uniform(-100, 1700, 4)
        tc = rng.uniform(-6, 6, 2)
        t_us = int(rng.integers(0, 10**7)) * 2
        # WHEN both step
        a = dynamics.step(model, x, wc, tc, t_us, delta=delta1, payload=I_pay)
        b = plant.step(x, wc, tc, t_us, I_pay)
        # THEN they agree to the bit, saturation counts included
        assert np.array_equal(a.x, b.x) and (a.sat_rotor, a.sat_joint, a.contact) == (b.sat_rotor, b.sat_joint,
                                                                                      b.contact)
