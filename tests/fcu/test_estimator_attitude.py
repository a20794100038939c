"""The attitude estimator (`fcu.estimator_attitude`) against the truth of a simulated rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcu import estimator_attitude as est
from fcu.estimator_attitude import AE
from plant.frames import R_from_quat, quat_from_euler

DT = 0.0025
G = 9.81
MAG_W = np.array([0.21, 0.05, -0.4])


def _angle(q_est: np.ndarray, q_true: np.ndarray) -> float:
    """The angle of the rotation between two attitudes (rad)."""
    d = abs(float(np.dot(q_est, q_true)))
    return 2.0 * math.acos(min(1.0, d))


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _fly(seconds: float, rates, bias=(0.0, 0.0, 0.0), q0=(0.0, 0.0, 0.0), gyro_sd=0.0, acc_sd=0.0, mag_sd=0.0,
         mag_disturb=None, seed: int = 0, x=None):
    """A vehicle turning at body rates(t) (exact quaternion integration), hovering (specific force = up), sensed
    with a gyro bias and white noise; returns the estimate's error (rad) and bias over time, and the filter."""
    rng = np.random.default_rng(seed)
    G_ = est.gains()
    x = est.start() if x is None else x
    q = quat_from_euler(*q0)
    errs, biases = [], []
    for k in range(int(seconds / DT)):
        w = np.asarray(rates(k * DT), float)
        R = R_from_quat(q)
        f = R.T @ np.array([0.0, 0.0, G]) + rng.normal(0.0, acc_sd, 3)
        m = R.T @ MAG_W + rng.normal(0.0, mag_sd, 3)
        if mag_disturb is not None:
            m = m + mag_disturb(k * DT)
        gyro = w + np.asarray(bias) + rng.normal(0.0, gyro_sd, 3)
        assert est.attitude_update(G_, x, gyro, f, m, np.zeros(3), DT)
        th = np.linalg.norm(w) * DT                        # exact: q <- q (x) exp(w dt / 2)
        if th > 0:
            ax = w / np.linalg.norm(w)
            q = _quat_mul(q, np.r_[math.cos(th / 2), math.sin(th / 2) * ax])
        errs.append(_angle(x[AE.Q:AE.Q + 4], q))
        biases.append(x[AE.BIAS:AE.BIAS + 3].copy())
    return np.array(errs), np.array(biases), x


def test_it_starts_at_the_attitude_the_accelerometer_and_magnetometer_give() -> None:
    # GIVEN a vehicle at rest, rolled 20, pitched -10, yawed 70 degrees; THEN the first sample sets that attitude
    errs, _, _ = _fly(0.0025, lambda t: (0, 0, 0), q0=(math.radians(20), math.radians(-10), math.radians(70)))
    assert errs[0] < 1e-9


def test_static_with_noise_and_bias_the_error_stays_small_and_the_bias_is_found() -> None:
    # GIVEN a gyro bias of (0.02, -0.01, 0.015) rad/s and IMU noise (gyro 0.004 rad/s, accel 0.05 m/s^2 per sample)
    bias = np.array([0.02, -0.01, 0.015])
    errs, b, _ = _fly(60.0, lambda t: (0, 0, 0), bias=bias, gyro_sd=0.004, acc_sd=0.05, mag_sd=0.005,
                      q0=(0.1, -0.05, 1.0))
    # THEN the still start measures the bias (within 20 % after 30 s, 5 % at the end) and the attitude error stays
    # under 0.5 deg after the first seconds
    assert np.linalg.norm(b[int(30 / DT)] - bias) <= 0.2 * np.linalg.norm(bias)
    assert np.linalg.norm(b[-1] - bias) <= 0.05 * np.linalg.norm(bias)
    assert np.degrees(errs[int(5 / DT):]).max() < 0.5


def test_without_a_still_start_the_integral_learns_the_bias() -> None:
    # GIVEN the same bias and a vehicle that never stands still (it rocks gently from the first sample)
    bias = np.array([0.02, -0.01, 0.015])
    errs, b, x = _fly(120.0, lambda t: (0.1 * math.sin(2 * t), 0.1 * math.cos(2 * t), 0.0), bias=bias)
    # THEN no calibration happens, and PX4's integral alone brings the bias within 20 % in two minutes
    assert x[AE.CAL_DONE] == 0.0
    assert np.linalg.norm(b[-1] - bias) <= 0.2 * np.linalg.norm(bias)


def test_while_turning_the_error_stays_within_two_degrees() -> None:
    # GIVEN 2 s still on the ground, then rocking in roll and pitch (1 rad/s peaks) and turning in yaw, with a gyro
    # bias of PX4-SITL's turn-on size (0.5 deg/s)
    def rates(t):
        return (0.0, 0.0, 0.0) if t < 2.0 else (1.0 * math.sin(1.3 * t), 0.8 * math.cos(0.9 * t), 0.3)
    errs, _, _ = _fly(32.0, rates, bias=(0.0087, -0.0087, 0.0087), gyro_sd=0.004, acc_sd=0.05, mag_sd=0.005)
    # THEN (the specific force is the hover's, no motion acceleration) the error stays small
    assert np.degrees(errs).max() < 2.0
    assert np.degrees(np.sqrt(np.mean(errs[int(5 / DT):] ** 2))) < 0.5


def test_a_magnetic_disturbance_turns_the_heading_but_never_tips_it() -> None:
    # GIVEN a level vehicle at rest, converged; then a strong field (a motor's, half the earth's) added for 10 s
    _, _, x = _fly(20.0, lambda t: (0, 0, 0))
    q_true = quat_from_euler(0.0, 0.0, 0.0)
    disturb = np.array([0.0, 0.3, 0.1])
    errs, _, x = _fly(10.0, lambda t: (0, 0, 0), mag_disturb=lambda t: disturb, x=x)
    # THEN the heading moves but roll and pitch stay level: the estimated up is still up
    up = R_from_quat(x[AE.Q:AE.Q + 4])[:, 2]
    assert math.degrees(math.acos(min(1.0, up[2]))) < 0.05
    assert np.degrees(errs[-1]) > 1.0                      # the yaw did follow the disturbance
    assert _angle(x[AE.Q:AE.Q + 4], q_true) == pytest.approx(errs[-1])


def test_a_non_finite_sample_is_skipped_and_the_bias_limit_is_reported() -> None:
    G_ = est.gains()
    x = est.start()
    est.attitude_update(G_, x, np.zeros(3), np.array([0.0, 0.0, G]), np.full(3, np.nan), np.zeros(3), DT)
    y = x.copy()
    assert not est.attitude_update(G_, x, np.array([np.nan, 0, 0]), np.array([0.0, 0.0, G]), np.full(3, np.nan),
                                   np.zeros(3), DT)
    np.testing.assert_array_equal(x, y)
    # a stuck gyro (it reads 0 while the vehicle rolls at 0.1 rad/s, which the accelerometer sees) drives the bias
    # estimate to ATT_BIAS_MAX, and the filter says so
    for k in range(int(20 / DT)):
        a = 0.1 * k * DT
        f = np.array([0.0, math.sin(a), math.cos(a)]) * G
        est.attitude_update(G_, x, np.zeros(3), f, np.full(3, np.nan), np.zeros(3), DT)
    assert x[AE.BIAS_AT_LIMIT] == 1.0
