"""An OFFBOARD refusal says what the vehicle received instead of a fresh attitude setpoint, and when."""

from __future__ import annotations

import pytest
from groundmsg import roundtrip
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import MAIN_OFFBOARD, MAIN_STABILIZED
from fcu.ground.core import Ground
from gcs import advice

NOW = 100.0
SET_OFF = (mav.MAV_CMD_DO_SET_MODE, 1, MAIN_OFFBOARD, 0)
#: MAVSDK's offboard type masks (docs/spec/modes.md): set_position_ned, set_velocity_ned; and an acceleration setpoint.
POSITION, VELOCITY, ACCELERATION = 0x9F8, 0x9C7, 0xC3F


def cmd(command, *p):
    p = list(p) + [0.0] * (7 - len(p))
    return roundtrip(mav.MAVLink_command_long_message(1, 1, command, 0, *p))


def att():
    return roundtrip(mav.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0, 0, 0], 0, 0, 0, 0.5))


def local_ned(mask):
    return roundtrip(mav.MAVLink_set_position_target_local_ned_message(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, mask,
                                                                       0, 0, -10, 1, 0, 0, 0, 0, 0, 0, 0))


def refusal(g: Ground, now: float) -> str:
    outs = g.handle(cmd(*SET_OFF), now)
    assert [o.msg.result for o in outs if o.msg.get_type() == "COMMAND_ACK"] == [mav.MAV_RESULT_DENIED]
    assert g.main_mode == MAIN_STABILIZED
    (text,) = [o.msg.text for o in outs if o.msg.get_type() == "STATUSTEXT"]
    assert len(text) <= 50                               # one STATUSTEXT, whole
    return text


def test_no_setpoint_at_all():
    assert refusal(Ground(), NOW) == "OFFBOARD refused: no attitude setpoint yet"


def test_a_stale_stream_says_how_old_its_last_setpoint_is():
    g = Ground()
    g.handle(att(), NOW)
    text = refusal(g, NOW + 4.25)
    assert text == "OFFBOARD refused: attitude setpoint 4.2 s old" or text == "OFFBOARD refused: attitude setpoint " \
        "4.3 s old"
    assert "COM_OF_LOSS_T" in advice.explain("mode offboard", "DENIED", text)


@pytest.mark.parametrize("mask, kind", [(POSITION, "position"), (VELOCITY, "velocity"),
                                        (ACCELERATION, "acceleration")])
def test_setpoints_of_another_kind_are_named(mask, kind):
    g = Ground()
    outs = g.handle(local_ned(mask), NOW)                # dropped, and said so
    assert [o.msg.text for o in outs] == [f"{kind} setpoints unsupported: attitude only"]
    assert refusal(g, NOW + 0.5) == f"OFFBOARD refused: {kind} setpoint 0.5 s ago"
    assert "attitude setpoints only (SET_ATTITUDE_TARGET)" in advice.explain("mode offboard", "DENIED",
                                                                              f"OFFBOARD refused: {kind} setpoint")


def test_the_latest_kind_received_is_the_one_named():
    g = Ground()
    g.handle(local_ned(VELOCITY), NOW)
    g.handle(att(), NOW + 1.0)                          # then an attitude setpoint, now stale
    assert refusal(g, NOW + 3.0) == "OFFBOARD refused: attitude setpoint 2.0 s old"
    g.handle(local_ned(VELOCITY), NOW + 3.5)
    assert refusal(g, NOW + 4.0) == "OFFBOARD refused: velocity setpoint 0.5 s ago"
    g.handle(att(), NOW + 4.1)                          # a fresh attitude setpoint: accepted
    outs = g.handle(cmd(*SET_OFF), NOW + 4.2)
    assert [o.msg.result for o in outs if o.msg.get_type() == "COMMAND_ACK"] == [mav.MAV_RESULT_ACCEPTED]
