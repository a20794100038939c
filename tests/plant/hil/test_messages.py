"""The HIL messages: a measurement and the controls cross the wire lossless, one datagram of three frames."""

from __future__ import annotations

import copy

from states import random_state

from plant.hil import contract as hil
from plant.hil import messages as hilmsg

N_SWEEP = 200


def test_measurement_crosses_the_wire_bit_for_bit(model, rng):
    # GIVEN random plant states WHEN measured, encoded into one datagram and decoded on the other side
    tx, rx = hilmsg.mav_link(1, hil.COMP_PLANT), hilmsg.mav_link(1, hil.COMP_FCU)
    for k in range(N_SWEEP):
        x = random_state(model, rng)
        m = hil.measure(x, k * 2500, model.n_links, rng.uniform(-20, 20, 3))
        frames = rx.parse_buffer(hilmsg.encode_measurement(tx, m))
        # THEN it is three frames of one step, and the decoded measurement is the same numbers, bit for bit
        assert [f.get_type() for f in frames] == list(hilmsg.FRAME_TYPES)
        back = hilmsg.decode_measurement(*frames, model.n_links)
        assert hilmsg.same_measurement(m, back)
        assert m.core_vector().tobytes() == back.core_vector().tobytes()


def test_controls_cross_the_wire_bit_for_bit(rng):
    tx, rx = hilmsg.mav_link(1, hil.COMP_FCU), hilmsg.mav_link(1, hil.COMP_PLANT)
    for k in range(N_SWEEP):
        c = hil.controls(rng.uniform(0, 1700, 4), rng.uniform(-6, 6, 2), bool(k % 2))
        (msg,) = rx.parse_buffer(hilmsg.encode_controls_msg(tx, k * 2500, c, True))
        t, back, armed = hilmsg.decode_controls_msg(msg)
        assert t == k * 2500 and armed and msg.flags & hilmsg.LOCKSTEP_FLAG
        assert back.tobytes() == c.tobytes()


def test_step_frames_put_steps_back_together_in_any_order(model, rng):
    # GIVEN the frames of steps 0..11, one datagram each, then step 12 and 13's frames interleaved and shuffled,
    # one foreign DEBUG_FLOAT_ARRAY among them, and step 14..24 missing their HIL_SENSOR
    tx, rx = hilmsg.mav_link(1, hil.COMP_PLANT), hilmsg.mav_link(1, hil.COMP_FCU)

    def frames(k: int) -> list:
        return rx.parse_buffer(hilmsg.encode_measurement(tx, hil.measure(random_state(model, rng), k * 2500, 2)))
    sf = hilmsg.StepFrames()
    # THEN a whole datagram is one step at once, in order
    for k in range(12):
        (done,), dropped = sf.add(frames(k))
        assert (done[0], [m.get_type() for m in done[1:]], dropped) == (k * 2500, list(hilmsg.FRAME_TYPES), 0)
    a, b = frames(12), frames(13)
    foreign = copy.copy(b[2])
    foreign.array_id = hilmsg.ARM_ARRAY_ID + 1
    assert sf.add([b[1], a[2], foreign]) == ([], 0)
    done, _ = sf.add([a[0], b[2], b[0], a[1]])
    # AND split steps complete when their last frame arrives, whatever the order; a frame of another array is not one
    assert [(t, s.time_usec, q.time_usec, r.array_id) for t, s, q, r in done] == [
        (13 * 2500, 13 * 2500, 13 * 2500, hilmsg.ARM_ARRAY_ID), (12 * 2500, 12 * 2500, 12 * 2500, hilmsg.ARM_ARRAY_ID)]
    # AND no more than KEEP incomplete steps wait: the oldest go, counted
    dropped = [sf.add(frames(k)[1:])[1] for k in range(14, 25)]
    assert sum(dropped) == 11 - sf.KEEP and sorted(sf.pending) == [k * 2500 for k in range(25 - sf.KEEP, 25)]
