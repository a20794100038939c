"""The position cascade (`fcu.position`) against hand-derived values and a point-mass closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcu import position as pos
from fcu.position import PE, PO, PS, PSP
from plant.frames import R_from_quat, quat_from_euler

NAN = math.nan
G0 = 9.81
TOL = 1e-12


def _sp(p=(NAN,) * 3, v=(NAN,) * 3, a=(NAN,) * 3, yaw=0.0) -> np.ndarray:
    return pos.POS_SETPOINT.pack(p=p, v=v, a=a, yaw=yaw)


def _est(p=(0.0,) * 3, v=(0.0,) * 3, a=(0.0,) * 3, hover=0.5) -> np.ndarray:
    return pos.POS_ESTIMATE.pack(p=p, v=v, a=a, hover=hover)


def _step(sp, est, G=None, s=None, dt=0.0025):
    G = pos.gains() if G is None else G
    s = np.zeros(pos.PS.SIZE) if s is None else s
    s_out = np.full(pos.PS.SIZE, NAN)
    out = np.full(pos.PO.SIZE, NAN)
    ok = pos.position_step(G, sp, est, s, s_out, dt, out)
    return ok, out, s_out


def test_at_the_setpoint_it_asks_for_the_hover_thrust_level() -> None:
    # GIVEN the vehicle at rest exactly at its position setpoint, heading 30 degrees
    ok, out, s_out = _step(_sp(p=(1.0, 2.0, 10.0), yaw=math.radians(30)), _est(p=(1.0, 2.0, 10.0), hover=0.42))
    # THEN it is level at that heading with the hover thrust, and the integral does not move
    assert ok and out[PO.VALID] == 1.0
    np.testing.assert_allclose(out[PO.EULER:PO.EULER + 3], [0.0, 0.0, math.radians(30)], atol=TOL)
    assert out[PO.COLLECTIVE] == pytest.approx(0.42, abs=TOL)
    np.testing.assert_allclose(s_out[PS.V_INT:PS.V_INT + 3], 0.0, atol=TOL)


def test_a_position_error_becomes_velocity_acceleration_and_tilt_by_hand() -> None:
    # GIVEN 1 m short of the setpoint to the north (world x), at rest, hover thrust h
    h = 0.5
    ok, out, _ = _step(_sp(p=(1.0, 0.0, 0.0)), _est(hover=h))
    # THEN v_sp = 0.95 m/s, a_sp = 1.8 * 0.95, the body z tilts north by atan(a/g) and the collective is h / cos
    a = 1.8 * 0.95
    assert out[PO.V_SP] == pytest.approx(0.95, abs=TOL)
    assert out[PO.A_SP] == pytest.approx(a, abs=TOL)
    tilt = math.atan2(a, G0)
    np.testing.assert_allclose(out[PO.EULER:PO.EULER + 3], [0.0, tilt, 0.0], atol=1e-12)
    assert out[PO.COLLECTIVE] == pytest.approx(h / math.cos(tilt), rel=1e-12)


def test_the_velocity_limits_are_PX4s() -> None:
    # far away in every direction: horizontal speed capped at MPC_XY_VEL_MAX, vertical at MPC_Z_VEL_MAX_UP / _DN
    _, out, _ = _step(_sp(p=(300.0, 400.0, 100.0)), _est())
    assert math.hypot(out[PO.V_SP], out[PO.V_SP + 1]) == pytest.approx(12.0, rel=1e-12)
    assert out[PO.V_SP] / out[PO.V_SP + 1] == pytest.approx(300.0 / 400.0, rel=1e-12)   # the direction kept
    assert out[PO.V_SP + 2] == pytest.approx(3.0, abs=TOL)
    _, out, _ = _step(_sp(p=(0.0, 0.0, -100.0)), _est())
    assert out[PO.V_SP + 2] == pytest.approx(-1.5, abs=TOL)


def test_the_position_term_has_priority_over_the_feed_forward() -> None:
    # GIVEN a position term of 10 m/s east (y) and a feed-forward of 10 m/s north, with a 12 m/s cap
    G = pos.gains(xy_p=1.0)
    _, out, _ = _step(_sp(p=(0.0, 10.0, 0.0), v=(10.0, 0.0, 0.0)), _est(), G)
    # THEN the sum is cut back along the feed-forward: vy stays 10 and vx = sqrt(12^2 - 10^2)
    assert out[PO.V_SP + 1] == pytest.approx(10.0, rel=1e-12)
    assert out[PO.V_SP] == pytest.approx(math.sqrt(144.0 - 100.0), rel=1e-12)


def test_the_tilt_is_limited_and_keeps_its_azimuth() -> None:
    # an acceleration of 100 m/s^2 to the north-west asks for 84 degrees of tilt; MPC_TILTMAX_AIR is 45
    _, out, _ = _step(_sp(a=(100.0, 100.0, 0.0)), _est())
    thr = out[PO.THRUST:PO.THRUST + 3]
    tilt = math.acos(thr[2] / np.linalg.norm(thr))
    assert tilt == pytest.approx(math.radians(45.0), abs=1e-9)
    assert thr[0] == pytest.approx(thr[1], rel=1e-9)


def test_vertical_thrust_has_priority_and_the_total_stays_within_the_maximum() -> None:
    # GIVEN a heavy vehicle (hover 0.8) asked to climb hard and to accelerate sideways
    G = pos.gains()
    _, out, _ = _step(_sp(a=(6.0, 0.0, 8.0)), _est(hover=0.8), G)
    thr = out[PO.THRUST:PO.THRUST + 3]
    # THEN the thrust vector never exceeds full thrust, and the vertical part leaves exactly the margin
    assert np.linalg.norm(thr) <= 1.0 + 1e-12
    assert thr[2] == pytest.approx(math.sqrt(1.0 - 0.3 ** 2), rel=1e-12)
    assert math.hypot(thr[0], thr[1]) == pytest.approx(0.3, rel=1e-9)


def test_the_vertical_integral_stops_while_thrust_saturates() -> None:
    # GIVEN a vehicle too heavy to climb at full thrust, 10 m below its setpoint
    s = np.zeros(PS.SIZE)
    for _ in range(400):
        ok, out, s = _step(_sp(p=(0.0, 0.0, 10.0)), _est(hover=1.2), s=s)
        assert ok
    # THEN the thrust sits at the maximum and the integral never wound up
    assert out[PO.THRUST + 2] == pytest.approx(1.0, abs=1e-12)
    assert s[PS.V_INT + 2] == 0.0


def test_thrust_to_euler_inverts_the_plants_rotation() -> None:
    # the body z axis of random attitudes (plant.frames, R_WB = Rz Ry Rx) gives back their roll and pitch
    rng = np.random.default_rng(5)
    out = np.empty(3)
    for _ in range(200):
        phi, theta, psi = rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3), rng.uniform(-math.pi, math.pi)
        bz = R_from_quat(quat_from_euler(phi, theta, psi))[:, 2]
        n = pos.thrust_to_euler(0.7 * bz, psi, out)
        assert n == pytest.approx(0.7, rel=1e-12)
        np.testing.assert_allclose(out, [phi, theta, psi], atol=1e-9)


@pytest.mark.parametrize("bad", ["nan_estimate", "axis_unset", "xy_mixed", "no_hover"])
def test_an_incomplete_setpoint_or_estimate_is_refused_and_changes_nothing(bad: str) -> None:
    sp, est = _sp(p=(0.0, 0.0, 5.0)), _est()
    if bad == "nan_estimate":
        est[PE.V + 1] = NAN
    elif bad == "axis_unset":
        sp[PSP.P + 2] = NAN
    elif bad == "xy_mixed":
        sp[PSP.P] = NAN
        sp[PSP.V] = 1.0
        sp[PSP.P + 1] = NAN
        sp[PSP.P + 1] = 3.0
    else:
        est[PE.HOVER] = 0.0
    s = np.array([0.1, -0.2, 0.3])
    ok, out, s_out = _step(sp, est, s=s)
    assert not ok and out[PO.VALID] == 0.0
    np.testing.assert_array_equal(s_out, s)


def _fly(seconds: float, sp_p, wind_acc=(0.0, 0.0, 0.0), lag: float = 0.05, dt: float = 0.0025):
    """A point mass whose thrust vector follows the command through a first-order lag (the attitude loop): a =
    g (T / h) - g e_z + wind. Returns the position history."""
    G = pos.gains()
    h = 0.5
    p, v, a = np.zeros(3), np.zeros(3), np.zeros(3)
    thr = np.array([0.0, 0.0, h])
    s = np.zeros(PS.SIZE)
    hist = []
    for _ in range(int(seconds / dt)):
        ok, out, s = _step(_sp(p=sp_p), _est(p=p, v=v, a=a, hover=h), G, s, dt)
        assert ok
        thr += (out[PO.THRUST:PO.THRUST + 3] - thr) * (dt / lag)
        a = G0 * thr / h - np.array([0.0, 0.0, G0]) + np.asarray(wind_acc)
        v = v + a * dt
        p = p + v * dt
        hist.append(p.copy())
    return np.array(hist)


def test_closed_loop_a_point_mass_reaches_a_10_m_step_and_stays() -> None:
    # GIVEN a point mass with a lagging thrust vector, asked to move 10 m north and 5 m up (tilt- and speed-limited)
    h = _fly(30.0, (10.0, 0.0, 5.0))
    # THEN it gets there and stays (the cascade of P and PID on a double integrator is stable)
    np.testing.assert_allclose(h[-1], [10.0, 0.0, 5.0], atol=0.02)
    assert np.abs(h[-400:] - h[-1]).max() < 0.01


def test_closed_loop_a_small_step_follows_the_hand_derived_transfer_function() -> None:
    # GIVEN a 0.2 m step north: small enough that tilt ~ a / g and nothing saturates, so the loop is linear:
    #   s^2 p (1 + tau s) = (Kv + Ki / s)(Kp (r - p) - s p) - Kd s^2 p, i.e.
    #   p / r = (Kv Kp s + Ki Kp) / (tau s^4 + (1 + Kd) s^3 + Kv s^2 + (Kv Kp + Ki) s + Ki Kp)
    from scipy import signal
    tau, kp, kv, ki, kd = 0.05, 0.95, 1.8, 0.4, 0.2
    dt, seconds = 0.0025, 20.0
    h = _fly(seconds, (0.2, 0.0, 0.0), lag=tau, dt=dt)
    sys = signal.lti([kv * kp, ki * kp], [tau, 1.0 + kd, kv, kv * kp + ki, ki * kp])
    t = dt * np.arange(1, h.shape[0] + 1)
    _, y = signal.step(sys, T=t)
    # THEN the flown x(t) is the transfer function's step response (within the Euler steps' and the small-angle
    # terms' error, 1 % of the step)
    assert np.abs(h[:, 0] - 0.2 * y).max() < 0.002
    assert h[:, 0].max() > 0.2                          # and it does overshoot, as the zero at -Ki/Kv says


def test_closed_loop_the_velocity_integral_cancels_a_steady_wind() -> None:
    # GIVEN a steady push of 1 m/s^2 to the east (a constant wind force), holding the origin
    h = _fly(60.0, (0.0, 0.0, 0.0), wind_acc=(0.0, 1.0, 0.0))
    # THEN a P-only velocity loop would sit 1 / (0.95 * 1.8) = 0.58 m downwind; the integral brings it back
    assert abs(h[int(10 / 0.0025), 1]) > 0.05          # pushed off at first
    assert abs(h[-1, 1]) < 0.01
