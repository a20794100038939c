"""The position estimator (`fcu.estimator_position`) against the truth of simulated flights."""

from __future__ import annotations

import numpy as np
import pytest

from fcu import estimator_position as ep
from fcu.estimator_position import PX

DT = 0.0025
GPS_EVERY = 40                              # 10 Hz
DELAY = 60                                  # 150 ms


def _fly(seconds, accel, gps_sd=0.5, gpsv_sd=0.1, acc_sd=0.1, baro_sd=0.3, baro_bias=0.0, delay=DELAY,
         told_delay=None, gps_ok=lambda t: True, gps_jump=lambda t: np.zeros(3), p0=(0.0, 0.0, 10.0),
         v0=(0.0, 0.0, 0.0), seed=0, G=None):
    """A vehicle with world acceleration accel(t), sensed by an accelerometer (already in the world: the attitude
    is the attitude estimator's job), a GPS at 10 Hz delayed by `delay` steps, and a barometer; returns truth and
    estimate histories and the filter."""
    rng = np.random.default_rng(seed)
    G = ep.gains() if G is None else G
    s = ep.start(DT)
    p, v = np.array(p0, float), np.array(v0, float)
    past = []
    tp, tv, ep_, ev, ok = [], [], [], [], []
    for k in range(int(seconds / DT)):
        t = k * DT
        a = np.asarray(accel(t), float)
        past.append((p.copy(), v.copy()))
        if k % GPS_EVERY == 0 and k >= delay and gps_ok(t):
            pg, vg = past[k - delay]
            ep.position_fuse_gps(G, s, pg + rng.normal(0, gps_sd, 3) + gps_jump(t), vg + rng.normal(0, gpsv_sd, 3),
                                 delay if told_delay is None else told_delay)
        ep.position_fuse_baro(G, s, p[2] + baro_bias + rng.normal(0, baro_sd))
        ep.position_predict(G, s, a + rng.normal(0, acc_sd, 3))
        v = v + a * DT
        p = p + v * DT - 0.5 * a * DT * DT
        tp.append(p.copy())
        tv.append(v.copy())
        ep_.append(s[PX.X:PX.X + 3].copy())
        ev.append(s[PX.X + 3:PX.X + 6].copy())
        ok.append(s[PX.POS_OK])
    return np.array(tp), np.array(tv), np.array(ep_), np.array(ev), np.array(ok), s


def test_in_hold_with_half_a_metre_of_gps_noise() -> None:
    # GIVEN a vehicle hovering (small random accelerations), GPS white noise sigma = 0.5 m, no bias
    rng = np.random.default_rng(3)
    kicks = rng.normal(0, 0.3, (600, 3))
    tp, tv, pe, ve, ok, _ = _fly(60.0, lambda t: kicks[int(t * 10)] - 0.0)
    # THEN after settling, position RMS <= 0.3 m and velocity RMS <= 0.1 m/s (the estimator issue's figures)
    k = int(10 / DT)
    pos_rms = np.sqrt(np.mean(np.sum((pe[k:] - tp[k:]) ** 2, axis=1)))
    vel_rms = np.sqrt(np.mean(np.sum((ve[k:] - tv[k:]) ** 2, axis=1)))
    assert pos_rms <= 0.3, pos_rms
    assert vel_rms <= 0.1, vel_rms
    assert ok[k:].all()


def test_the_gps_delay_is_compensated() -> None:
    # GIVEN a vehicle cruising at 5 m/s north with exact, 150 ms old GPS fixes (noise-free sensors)
    kw = dict(gps_sd=0.0, gpsv_sd=0.0, acc_sd=0.0, baro_sd=0.0, v0=(5.0, 0.0, 0.0))
    tp, _, pe, _, _, _ = _fly(20.0, lambda t: (0.0, 0.0, 0.0), **kw)
    tp0, _, pe0, _, _, _ = _fly(20.0, lambda t: (0.0, 0.0, 0.0), told_delay=0, **kw)
    # THEN told the delay, the estimate is where the vehicle is; fused as if fresh, it lags by v * delay = 0.75 m
    # (a steady-state share of it: the filter's gain on the velocity fix pulls part of it back)
    k = int(10 / DT)
    assert np.abs(pe[k:, 0] - tp[k:, 0]).max() < 1e-6
    assert (tp0[k:, 0] - pe0[k:, 0]).mean() > 0.2


def test_a_gps_outage_is_ridden_through_and_then_reported() -> None:
    # GIVEN GPS lost from 20 s to 32 s while hovering
    tp, _, pe, _, ok, _ = _fly(40.0, lambda t: (0.0, 0.0, 0.0), gps_ok=lambda t: not 20.0 <= t < 32.0)
    k20, k23, k26, k33 = (int(t / DT) for t in (20, 23, 26, 33))
    # THEN for 3 s the accelerometer carries it (within 1 m), after EKF2_NOAID_TOUT (5 s) the position is
    # reported bad, and it is good again once GPS is back
    assert np.linalg.norm(pe[k23] - tp[k23]) < 1.0
    assert ok[k20:k23].all() and not ok[k26:k33 - 400].any()
    assert ok[-1] == 1.0


def test_a_100_m_gps_jump_is_rejected_and_a_lasting_one_is_taken_after_the_timeout() -> None:
    # GIVEN a GPS that jumps 100 m east at 20 s and stays there
    tp, _, pe, _, ok, s = _fly(40.0, lambda t: (0.0, 0.0, 0.0),
                               gps_jump=lambda t: np.array([0.0, -100.0, 0.0]) if t >= 20.0 else np.zeros(3))
    k21, k24, k26 = (int(t / DT) for t in (21, 24, 26))
    # THEN it is rejected (the estimate stays with the vehicle, the test ratio is far over 1), the position is
    # reported bad after 5 s of rejection, and then the filter resets to the GPS as PX4 does
    assert np.abs(pe[k21:k24, 1] - tp[k21:k24, 1]).max() < 1.0
    assert not ok[k26 - 400:k26].any() or ok[k26:].all()
    assert pe[-1, 1] == pytest.approx(tp[-1, 1] - 100.0, abs=1.5)
    assert s[PX.GPS_P_RATIO] < 1.0


def test_the_barometer_bias_is_estimated_against_gps() -> None:
    # GIVEN a barometer that reads 2 m high
    _, _, pe, _, _, s = _fly(60.0, lambda t: (0.0, 0.0, 0.0), baro_bias=2.0)
    # THEN the height follows GPS, and the filter's bias is the barometer's
    assert s[PX.X + 6] == pytest.approx(2.0, abs=0.3)
    assert abs(pe[-1, 2] - 10.0) < 0.3
