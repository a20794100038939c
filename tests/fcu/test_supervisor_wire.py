"""The NN on the `gcs demo` profile as the fcu received it over the wire: no wind-up, and the supervisor still right.

`gcs demo --controller adaptive` (real time) had the NN switched off, "sigma growing", in 2 of 3 runs at 29.5-30.0
s, while the in-process "demo" scenario (tests/fcu/test_supervisor_ground.py) did not trip. `WIRE_STEPS` is one such
run (instance 22) read from its .tlog: the control step on which each ground message took effect (the commands land
a few steps after their nominal times and arrive as separate messages: SET_ATTITUDE_TARGET, DO_SET_ACTUATOR,
DO_GRIPPER three steps later). Replayed in-process it matched the run's 12,002 HIL_ACTUATOR_CONTROLS frames bit for
bit (NN_ENABLE then came at step 13, here at 0: no difference to the trip) and trips on the same step.

With the thesis' adaptive law (NN_SAT_FREEZE 0) the trip is the NN's own divergence after the 24 s step (yaw 30 ->
0, roll 5 -> 0 deg with the arm out and the payload held; most of its steps saturate the mixer): flown on with the
supervisor off, the weights run to the bound of Assumption 4 and a roll-rate oscillation grows until control is
lost, whatever the timing of the commands. The baseline on the same schedule settles. So the supervisor is right to
trip - and the cause is adaptation on saturated steps (||W|| jumps from 0.01 to 2.3 during the step): with the
weights held on those steps (NN_SAT_FREEZE 1, the default) the NN flies the schedule and well past it.
"""

from __future__ import annotations

import numpy as np
import pytest

from fcu import controller as ctl
from fcu import kernels as K
from fcu import scenarios as fscen
from gcs import demo, sim
from plant import scenarios as pscen

DT_S = ctl.DT
#: (control step, roll pitch yaw deg or None, joints deg or None, gripper or None): one message each.
WIRE_STEPS = ((403, (0.0, 0.0, 0.0), None, None), (1204, (10.0, 0.0, 0.0), None, None),
              (2802, (0.0, 10.0, 0.0), None, None), (4403, (0.0, 0.0, 30.0), None, None),
              (6004, (0.0, 0.0, 30.0), None, None), (6004, None, (30.0, 0.0), None),
              (7203, None, (30.0, 0.0), None), (7206, None, None, True),
              (8002, (5.0, 0.0, 30.0), None, None), (8002, None, (-30.0, 20.0), None),
              (9603, (0.0, 0.0, 0.0), None, None), (9603, None, (0.0, 0.0), None), (9606, None, None, False))
RUN_S = 36.0                   # the profile's end (30 s) and on, its last targets held
FREEZE_RUN_S = 45.0            # with the weights held on saturated steps: well past where the thesis' law diverged
W_SMALL = 3.0                  # ||W|| with NN_SAT_FREEZE: far inside the bound
TRIP_WINDOW_S = (29.0, 30.5)   # the wire runs tripped at 29.5 and 30.0 s
E1_AT_TRIP_DEG = 10.0          # well inside the 15 deg backstop when the growth rule trips
SETTLED_SIGMA2 = 0.5           # |sigma2| (rad/s) over the last 2 s: the baseline has recovered
DIVERGED_SIGMA2 = 5.0
W_M = 10.0                     # the Assumption-4 bound (docs/spec/control.md)
LAST_S = 2.0


def _wire_scenario() -> fscen.FlightScenario:
    steps = tuple((k * DT_S - 1e-7, att, joints, grip) for k, att, joints, grip in WIRE_STEPS)   # on step k
    return fscen.ground_steps("demo-wire", steps)


@pytest.fixture(scope="module")
def runs():
    fs = _wire_scenario()
    ps = pscen.get("demo")
    thesis = {"NN_SAT_FREEZE": 0.0}
    return {"sup": sim.run(fs, "adaptive", RUN_S, params=thesis, plant_scenario=ps),
            "nosup": sim.run(fs, "adaptive", RUN_S, params={**thesis, "NN_SUP_EN": 0.0}, plant_scenario=ps),
            "baseline": sim.run(fs, "baseline", RUN_S, plant_scenario=ps),
            "freeze": sim.run(fs, "adaptive", FREEZE_RUN_S, plant_scenario=ps)}


def _last(r: sim.RunResult) -> float:
    return float(np.abs(r.sigma2[-int(LAST_S / DT_S):]).max())


def test_wire_schedule_lands_off_grid_and_split():
    # GIVEN the recorded schedule and the demo profile it was sent from
    fs = _wire_scenario()
    # THEN every command took effect after its nominal time, none on the nominal step, the gripper on its own step
    for t_s, *_ in demo.PROFILE[:-1]:
        k0 = round(t_s / DT_S)
        ks = [k for k, *_ in WIRE_STEPS if abs(k - k0) < 40]
        assert ks and min(ks) > k0
    assert {k for k, _, _, g in WIRE_STEPS if g is not None}.isdisjoint({k for k, a, _, _ in WIRE_STEPS if a})
    # AND after the profile it holds the demo's final targets
    t = fs.target(round(RUN_S * 1e6))
    assert np.allclose(t.euler, 0.0) and np.allclose(t.q, 0.0) and not t.gripper


def test_wire_schedule_trips_the_supervisor_where_the_wire_run_did(runs):
    # GIVEN the wire schedule replayed in-process, NN on with the thesis' law, the supervisor at its defaults
    r = runs["sup"]
    k = r.fallback_step
    # THEN it switches the NN off for growth, in the window the wire runs did, with the attitude still in hand
    assert k is not None and r.fallback_reason[k] == K.FB_GROWTH
    assert TRIP_WINDOW_S[0] <= k * DT_S <= TRIP_WINDOW_S[1]
    e1 = r.euler[k] - r.euler_cmd_filtered[k]
    e1[2] = np.pi - ((np.pi - e1[2]) % (2.0 * np.pi))
    assert np.degrees(np.linalg.norm(e1)) < E1_AT_TRIP_DEG
    # AND the baseline it hands over to recovers
    assert _last(r) < SETTLED_SIGMA2 and np.all(np.isfinite(r.x))


def test_the_trip_is_the_nns_divergence_not_a_false_alarm(runs):
    # GIVEN the same schedule flown with the thesis' law and the supervisor off, and with the baseline alone
    r, b = runs["nosup"], runs["baseline"]
    # THEN the NN's weights run to the bound of Assumption 4 and sigma2 keeps growing after the profile's end
    assert r.W_norm.max() >= 0.99 * W_M
    assert _last(r) > DIVERGED_SIGMA2
    # AND the baseline on the same commands settles: the divergence is the NN's, not the schedule's
    assert _last(b) < SETTLED_SIGMA2


def test_weights_held_on_saturated_steps_the_nn_flies_the_wire_schedule(runs):
    # GIVEN the same schedule with the defaults: NN on, supervisor on, no weight update on a saturated step
    r, b = runs["freeze"], runs["baseline"]
    # THEN the supervisor never has to switch it off, the weights stay far inside the ball, and 15 s after the
    # profile's last step sigma2 has settled as the baseline's does
    assert r.fallback_step is None and r.counts["fallback_steps"] == 0
    assert r.W_norm.max() < W_SMALL and np.all(np.isfinite(r.x))
    assert _last(r) < SETTLED_SIGMA2 and _last(b) < SETTLED_SIGMA2
    # AND the NN did act (its estimate is not zero) while it flew
    assert np.abs(r.nn_delta).max() > 0.1
