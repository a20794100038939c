"""The fcu's ground-link outbox: stream frames packed between HIL polls still leave in order, batched, all of them."""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.cli import GroundLink
from fcu.ground import DEFAULT_RATES, Ground, Telemetry
from plant import hil
from plant.link import Link
from plant.model import default_model
from plant.state import initial_state


def _pair():
    rx = Link(("127.0.0.1", 0), 255, 190, "test ground tool")
    tx = Link(("127.0.0.1", 0), 1, 1, "test fcu port")
    return rx, GroundLink(tx, rx.address, "ground")


def _hb():
    return mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)


def test_queued_frames_leave_in_packing_order_one_datagram_per_batch():
    rx, gl = _pair()
    try:
        # GIVEN a queued batch of two stream frames
        gl.queue([_hb(), mav.MAVLink_system_time_message(1, 2)], [rx.address])
        # WHEN one message is packed, nothing is sent yet; the batch goes when its last frame is packed
        gl.work()
        assert gl.pending and rx.recv(0.05) == ([], None)
        gl.work()
        frames, _ = rx.recv(1.0)
        assert [f.get_type() for f in frames] == ["HEARTBEAT", "SYSTEM_TIME"] and not gl.pending
        # AND an immediate send after a new queued batch first sends the batch: sequence numbers stay in order
        gl.queue([_hb()], [rx.address])
        gl.send([mav.MAVLink_system_time_message(3, 4)], [rx.address])
        got = [rx.recv(1.0)[0] for _ in range(2)]
        seqs = [f.get_seq() for d in got for f in d]
        assert [f.get_type() for d in got for f in d] == ["HEARTBEAT", "SYSTEM_TIME"]
        assert seqs == [2, 3]
    finally:
        rx.close()
        gl.link.close()


def test_streams_keep_their_rates_on_simulated_time_and_follow_a_new_interval():
    # GIVEN the default stream rates WHEN 2 s of 400 Hz steps are streamed
    model = default_model()
    m = hil.measure(initial_state(model), 0, model.n_links)
    g = Ground(sysid=1, n_links=model.n_links)

    def run(k0, k1):
        counts: dict[str, int] = {}
        for k in range(k0, k1):
            tel = Telemetry(k * 2500, m, np.array([1.0, 0, 0, 0]), np.zeros(4), np.zeros(2), np.zeros(3), 0.1)
            for msg in g.streams(tel):
                counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
        return counts

    c = run(0, 800)
    # THEN each stream sent rate x 2 s messages (NAMED_VALUE_FLOAT: 7 names per sample)
    assert c["ATTITUDE"] == 2 * DEFAULT_RATES[mav.MAVLINK_MSG_ID_ATTITUDE]
    assert c["SYS_STATUS"] == 2 and c["NAMED_VALUE_FLOAT"] == 7 * 20
    # AND after SET_MESSAGE_INTERVAL (ATTITUDE every 10 ms) the next second has 100 of them, none of SYS_STATUS off
    tx = mav.MAVLink(None, 255, 190)
    for mid, iv in ((mav.MAVLINK_MSG_ID_ATTITUDE, 10000.0), (mav.MAVLINK_MSG_ID_SYS_STATUS, -1.0)):
        frame = mav.MAVLink(None, 1, 1).parse_buffer(
            mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid, iv, 0, 0, 0, 0, 0)
            .pack(tx))[0]
        g.handle(frame, 100.0, 800 * 2500)
    c = run(800, 1200)
    assert c["ATTITUDE"] == 100 and "SYS_STATUS" not in c


def test_outbox_stays_bounded_when_nothing_drains_it():
    rx, gl = _pair()
    try:
        # GIVEN batches queued faster than any idle poll packs them
        from fcu.cli import OUTBOX_MAX
        for _ in range(5 * OUTBOX_MAX):
            gl.queue([_hb()], [rx.address])
        # THEN the link never holds more than OUTBOX_MAX of them, and nothing was dropped on the way
        assert len(gl._outbox) <= OUTBOX_MAX
        gl.drain()
        got = 0
        while (r := rx.recv(0.2))[1] is not None:
            got += len(r[0])
        assert got == 5 * OUTBOX_MAX
    finally:
        rx.close()
        gl.link.close()
