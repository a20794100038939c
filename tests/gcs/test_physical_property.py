"""Property: forced disarms at random heights and attitudes, falls, re-arms, attitude and joint commands and resets
never give a non-physical state (in-process: plant core, fcu core and the ground side's pre-arm checks).

Every value finite; every joint within its stops; with the motors off the energy (Pinocchio's, an independent
library) never rises more than 1e-6 J over 1 s; at rest no touchdown / lift-off chatter (`physical.check_physical`).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from physical import Session, check_physical

EXAMPLES = 6

seconds = st.floats(0.3, 2.5)
fly = st.tuples(st.just("fly"), seconds, st.floats(-30, 30), st.floats(-30, 30), st.floats(-120, 120),
                st.floats(-120, 120))
action = st.one_of(fly, st.tuples(st.just("wait"), st.floats(0.5, 3.0)), st.just(("disarm",)),
                   st.just(("arm",)), st.just(("reset",)))


@st.composite
def sequences(draw) -> tuple[float, list[tuple]]:
    """A start height and 3..7 actions, with at least one forced disarm followed by a fall long enough to land."""
    alt = draw(st.floats(2.0, 12.0))
    acts = draw(st.lists(action, min_size=2, max_size=6))
    k = draw(st.integers(0, len(acts)))
    acts = acts[:k] + [("disarm",), ("wait", draw(st.floats(2.0, 4.0)))] + acts[k:] + [("arm",), ("wait", 1.0)]
    return alt, acts


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])   # no shrinking: a failure prints its sequence
@given(sequences())
def test_no_sequence_gives_a_non_physical_state(seq):
    alt, acts = seq
    s = Session(alt).run(acts)
    check_physical(s.model, np.array(s.X), np.array(s.armed_rows), np.array(s.contact_rows), s.resets)


def test_the_issue_sequence_lies_still_and_refuses_to_arm_on_its_stop():
    # GIVEN the reported crash: joint targets, a forced disarm at 10 m, the fall, 4 s on the ground, an arming
    s = Session(10.0).run([("fly", 2.0, 0.0, 0.0, 90.0, -60.0), ("disarm",), ("wait", 5.0), ("arm",),
                           ("wait", 2.0)])
    f = check_physical(s.model, np.array(s.X), np.array(s.armed_rows), np.array(s.contact_rows), s.resets)
    # THEN nothing non-physical (the old plant: joint 1 at -244 deg, energy +1.6 J at rest, then +26,000 deg)
    assert f["q_max_deg"] <= 150.0 + 1e-6
    # AND the vehicle, having come down on its arm, may not arm: the ground side says why
    assert s.refused and s.refused[0].startswith("Arming denied")
