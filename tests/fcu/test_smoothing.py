"""Jerk-limited setpoints (`fcu.smoothing`) against hand-derived profiles and their own limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcu import smoothing as sm
from fcu.smoothing import AX

DT = 0.0025


def _axis() -> np.ndarray:
    return np.zeros(AX.SIZE)


@pytest.mark.parametrize("v_sp, j, a", [(5.0, 4.0, 3.0), (1.0, 4.0, 3.0), (-2.0, 10.0, 2.0)])
def test_a_velocity_change_from_rest_takes_the_hand_derived_time(v_sp: float, j: float, a: float) -> None:
    # GIVEN an axis at rest asked for v_sp with jerk j and acceleration a
    ax = _axis()
    total = sm.plan_axis(ax, v_sp, j, a, 100.0)
    # THEN the fastest profile lasts |v|/a + a/j when the acceleration saturates (|v| > a^2/j), else 2 sqrt(|v|/j)
    v = abs(v_sp)
    want = v / a + a / j if v > a * a / j else 2.0 * math.sqrt(v / j)
    assert total == pytest.approx(want, rel=1e-9)
    # AND flying it ends exactly at v_sp with zero acceleration, never over the limits
    peak_a = 0.0
    for _ in range(int(total / DT) + 2):
        sm.advance_axis(ax, DT, j)
        peak_a = max(peak_a, abs(ax[AX.A]))
    assert ax[AX.V] == pytest.approx(v_sp, abs=1e-9)
    assert ax[AX.A] == pytest.approx(0.0, abs=1e-9)
    assert peak_a <= a + 1e-9


def test_max_speed_from_distance_is_a_stop_that_fits() -> None:
    # from that speed, the planned stop (jerk 4, acceleration 3) covers at most the distance
    for dist in (0.1, 1.0, 10.0, 50.0):
        v = sm.max_speed_from_distance(4.0, 3.0, dist, 0.0)
        ax = _axis()
        ax[AX.V] = v
        total = sm.plan_axis(ax, 0.0, 4.0, 3.0, 100.0)
        sm.advance_axis(ax, total, 4.0)
        assert ax[AX.V] == pytest.approx(0.0, abs=1e-9)
        assert ax[AX.X] <= dist + 1e-9, (dist, v, ax[AX.X])


def _goto(start, target, lim=None, seconds=60.0):
    lim = sm.limits() if lim is None else lim
    axes = sm.start_at(np.asarray(start, float))
    tgt = np.asarray(target, float)
    hist, reached_at = [], None
    for k in range(int(seconds / DT)):
        done = sm.smooth_to(axes, tgt, lim, DT)
        hist.append(axes[:, [AX.J, AX.A, AX.V, AX.X]].copy())
        if done and reached_at is None:
            reached_at = k * DT
    return np.array(hist), reached_at


def test_a_50_m_goto_is_smooth_straight_and_does_not_overshoot() -> None:
    # GIVEN a go-to 40 m north, 30 m west and 5 m up, with PX4's auto limits
    lim = sm.limits()
    h, reached = _goto((0.0, 0.0, 10.0), (40.0, 30.0, 15.0), lim)
    j, a, v, x = h[..., 0], h[..., 1], h[..., 2], h[..., 3]
    # THEN it arrives and stays
    assert reached is not None and reached < 30.0
    np.testing.assert_allclose(x[-1], [40.0, 30.0, 15.0], atol=1e-12)
    # AND the horizontal speed, acceleration and jerk stay within the cruise speed, MPC_ACC_HOR and MPC_JERK_AUTO
    # (the horizontal vector's norm may exceed a per-axis limit only by the synchronisation, never the per-axis one)
    assert np.abs(v[:, :2]).max() <= 5.0 + 1e-9 and np.abs(v[:, 2]).max() <= 3.0 + 1e-9
    assert np.abs(a).max() <= 4.0 + 1e-9
    assert np.abs(j).max() <= 4.0 + 1e-9
    # AND the position is the integral of the velocity (the profile is consistent), within the Euler sum's error
    xi = x[0] + np.cumsum(v, axis=0) * DT
    assert np.abs(xi - x).max() < 0.05
    # AND it never passes the target along the track, and stays near the straight line
    u = np.array([40.0, 30.0, 5.0]) / np.linalg.norm([40.0, 30.0, 5.0])
    rel = x - np.array([0.0, 0.0, 10.0])
    along = rel @ u
    assert along.max() <= np.linalg.norm([40.0, 30.0, 5.0]) + 1e-6
    cross = np.linalg.norm(rel - np.outer(along, u), axis=1)
    assert cross.max() < 1.0


def test_a_descent_uses_the_down_limits() -> None:
    h, reached = _goto((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), sm.limits(v_down=0.7, acc_down=1.0))
    assert reached is not None
    assert h[:, 2, 2].min() >= -0.7 - 1e-9
    assert np.abs(h[:, 2, 1]).max() <= 1.0 + 1e-9
