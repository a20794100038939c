"""The hover-thrust estimator (`fcu.hover`) and the land detector (`fcu.landing`)."""

from __future__ import annotations

import numpy as np
import pytest

from fcu import hover, landing
from fcu.hover import HV

G0 = 9.81
DT = 0.0025


def _fly_hover(h_true, seconds: float, x: np.ndarray, seed: int = 0, sigma: float = 1.0) -> np.ndarray:
    """Feed the estimator a_z = g T / h_true - g + noise for random vertical thrusts T; returns h over time."""
    rng = np.random.default_rng(seed)
    G = hover.gains()
    out = []
    for k in range(int(seconds / DT)):
        ht = h_true(k * DT) if callable(h_true) else h_true
        T = rng.uniform(0.8, 1.2) * ht
        hover.hover_update(G, x, T, G0 * T / ht - G0 + rng.normal(0.0, sigma), DT)
        out.append(x[HV.H])
    return np.array(out)


def test_the_hover_thrust_converges_to_the_one_that_generated_the_data() -> None:
    # GIVEN a vehicle whose true hover thrust is 0.6, the estimator starting at the nominal 0.5
    h = _fly_hover(0.6, 20.0, hover.start(0.5))
    # THEN it finds 0.6 (1 m/s^2 accelerometer noise)
    assert abs(h[-1] - 0.6) < 0.006
    assert abs(h[int(5 / DT)] - 0.6) < 0.02


def test_a_grasped_payload_moves_the_estimate() -> None:
    # GIVEN the hover thrust stepping from 0.5 to 0.58 at t = 10 s (a payload grasped)
    h = _fly_hover(lambda t: 0.5 if t < 10.0 else 0.58, 25.0, hover.start(0.5), seed=1)
    assert abs(h[int(9.9 / DT)] - 0.5) < 0.005
    assert abs(h[-1] - 0.58) < 0.006


def test_an_outlier_is_gated_and_a_nan_changes_nothing() -> None:
    G = hover.gains()
    x = hover.start(0.5)
    _fly_hover(0.5, 5.0, x)
    before = x.copy()
    assert not hover.hover_update(G, x, 0.5, 200.0, DT)          # 200 m/s^2: a crash or a glitch, not the hover
    assert x[HV.H] == before[HV.H]
    y = x.copy()
    assert not hover.hover_update(G, x, float("nan"), 0.0, DT)
    np.testing.assert_array_equal(x, y)


def _land(seq, seconds: float, armed: bool = True, state=None):
    G = landing.gains()
    x = landing.start(landed=False) if state is None else state
    states = []
    for k in range(int(seconds / DT)):
        thrust, vz, vxy = seq(k * DT)
        states.append(landing.land_update(G, x, armed, thrust, 0.5, np.array([vxy, 0.0, vz]), np.zeros(3), DT))
    return np.array(states), x


def test_touchdown_is_detected_after_the_trigger_time() -> None:
    # GIVEN a vehicle in the air that touches down at t = 2 s: thrust drops to MPC_THR_MIN, motion stops
    def seq(t):
        return (0.5, -0.5, 0.0) if t < 2.0 else (0.12, 0.0, 0.0)
    st, _ = _land(seq, 5.0)
    # THEN it is in the air until then, and on the ground LNDMC_TRIG_TIME (1 s) after the touchdown
    first = np.argmax(st == landing.ON_GROUND) * DT
    assert (st[: int(2.0 / DT)] == landing.IN_AIR).all()
    assert first == pytest.approx(3.0, abs=2 * DT)
    assert (st[int(3.1 / DT):] == landing.ON_GROUND).all()


def test_hover_and_descent_are_not_landings() -> None:
    st, _ = _land(lambda t: (0.5, 0.0, 0.0), 5.0)                     # hovering: thrust at the hover thrust
    assert (st == landing.IN_AIR).all()
    st, _ = _land(lambda t: (0.15, -0.7, 0.0), 5.0)                   # descending at 0.7 m/s, thrust low
    assert (st == landing.IN_AIR).all()
    st, _ = _land(lambda t: (0.15, 0.0, 2.0), 5.0)                    # sliding sideways at 2 m/s
    assert (st == landing.IN_AIR).all()


def test_disarmed_is_landed_and_a_take_off_leaves_the_ground_at_once() -> None:
    st, x = _land(lambda t: (0.0, 0.0, 0.0), 0.5, armed=False)
    assert (st == landing.ON_GROUND).all()
    # armed on the ground, spinning up: still landed; climbing with hover thrust: in the air on that step
    st, x = _land(lambda t: (0.1, 0.0, 0.0), 1.0, state=x)
    assert (st == landing.ON_GROUND).all()
    st, _ = _land(lambda t: (0.6, 0.8, 0.0), 0.1, state=x)
    assert (st == landing.IN_AIR).all()
