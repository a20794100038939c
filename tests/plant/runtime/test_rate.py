"""The real-time watch (`plant.runtime.pacing.RateWatch`): said when simulated time falls behind the asked speed."""

from __future__ import annotations

import math
import re

from plant.runtime.pacing import RateWatch


def _feed(w: RateWatch, wall0: float, sim0: float, seconds: float, rate: float, dt: float = 0.002
          ) -> tuple[float, float, list[tuple[float, str]]]:
    """Steps every dt of wall time for `seconds`, simulated time advancing at `rate` x wall; what was said, when."""
    said = []
    n = int(round(seconds / dt))
    wall, sim = wall0, sim0
    for _ in range(n):
        wall += dt
        sim += rate * dt
        text = w.step(wall, sim)
        if text is not None:
            said.append((wall, text))
    return wall, sim, said


def test_a_run_at_0_4x_is_said_after_5_s_and_once_then_back_after_5_s_above():
    # GIVEN a watch at speed 1 fed by a run whose simulated time advances at 0.4 of the wall clock
    w = RateWatch(1.0)
    wall, sim, said = _feed(w, 100.0, 0.0, 4.5, 0.4)
    # THEN nothing is said before 5 s of wall time have passed
    assert said == []
    wall, sim, said = _feed(w, wall, sim, 20.0, 0.4)
    # AND then once, with the rate measured over the window, in words a user reads
    assert [t for _, t in said] == ["running at 0.40x real time: the machine is busy"]
    assert 104.9 <= said[0][0] <= 105.3
    assert w.slow and math.isclose(w.rate, 0.4, rel_tol=1e-6)
    # WHEN the run keeps real time again
    t_back = wall
    wall, sim, said = _feed(w, wall, sim, 20.0, 1.0)
    # THEN it is said once, when the 5 s window's rate is above 0.95 again (0.4 + 0.6 x / 5 > 0.95: x > 4.58 s)
    assert len(said) == 1 and re.fullmatch(r"back at 0\.9[5-9]x real time", said[0][1])
    assert t_back + 4.5 < said[0][0] < t_back + 4.8
    assert not w.slow


def test_between_the_thresholds_nothing_flaps():
    # GIVEN a run at 0.93x (below the 0.95 needed to be back, above the 0.9 that is slow), after a slow spell
    w = RateWatch(1.0)
    wall, sim, said = _feed(w, 0.0, 0.0, 10.0, 0.5)
    assert len(said) == 1
    wall, sim, said = _feed(w, wall, sim, 30.0, 0.93)
    # THEN it is neither said again nor said back
    assert said == [] and w.slow
    # AND a fresh watch at 0.93x says nothing at all
    assert _feed(RateWatch(1.0), 0.0, 0.0, 30.0, 0.93)[2] == []


def test_the_asked_speed_is_the_reference_and_max_is_never_slow():
    # GIVEN --speed 4 and a run at 2x real time (half of what was asked)
    w = RateWatch(4.0)
    said = _feed(w, 0.0, 0.0, 10.0, 2.0)[2]
    # THEN it is said, naming both, in one STATUSTEXT (50 characters at most)
    assert [t for _, t in said] == ["running at 2x, not 4x: the machine is busy"]
    assert all(len(t) <= 50 for _, t in said)
    # AND --speed max (inf) never says anything, however slow
    assert _feed(RateWatch(math.inf), 0.0, 0.0, 20.0, 0.01)[2] == []


def test_a_stall_or_a_new_plant_starts_the_window_over():
    # GIVEN a run at real time, then 3 s without a step (a stall, said as such by the watchdog), then real time
    w = RateWatch(1.0)
    wall, sim, said = _feed(w, 0.0, 0.0, 8.0, 1.0)
    wall, sim, said2 = _feed(w, wall + 3.0, sim, 8.0, 1.0)
    # THEN the stall is not taken for slowness
    assert said == said2 == []
    # AND a new plant (simulated time back to 0) is not a negative rate
    assert _feed(w, wall, 0.0, 8.0, 1.0)[2] == []
