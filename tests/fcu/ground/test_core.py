"""The ground contract without sockets: every bad input is refused the way docs/spec/wire.md says, and counted."""

from __future__ import annotations

import math

import numpy as np
import pytest
from groundmsg import roundtrip
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import FORCE_DISARM, MAIN_OFFBOARD, MAIN_STABILIZED
from fcu.ground.core import Ground

NOW = 100.0


def att(q, thrust=0.5, mask=7, sysid=1):
    return roundtrip(mav.MAVLink_set_attitude_target_message(0, sysid, 1, mask, q, 0, 0, 0, thrust))


def cmd(command, *p, sysid=1):
    p = list(p) + [0.0] * (7 - len(p))
    return roundtrip(mav.MAVLink_command_long_message(sysid, 1, command, 0, *p))


def acks(outs):
    return [o.msg.result for o in outs if o.msg.get_type() == "COMMAND_ACK"]


def texts(outs):
    return [o.msg.text for o in outs if o.msg.get_type() == "STATUSTEXT"]


@pytest.fixture
def g():
    return Ground()


LEVEL = [1.0, 0.0, 0.0, 0.0]
ROLL10 = [math.cos(math.radians(5)), math.sin(math.radians(5)), 0.0, 0.0]


@pytest.mark.parametrize("q,thrust", [([1.1, 0, 0, 0], 0.5), ([math.nan, 0, 0, 0], 0.5), (LEVEL, 1.5),
                                      (LEVEL, -0.1), (LEVEL, math.nan)])
def test_bad_attitude_target_refused_counted_reported(g, q, thrust):
    g.handle(att(ROLL10, 0.4), NOW)
    before = g.q_target_ned.copy(), g.thrust
    out = g.handle(att(q, thrust), NOW + 0.01)
    assert g.counters.refused_targets == 1 and texts(out)
    assert np.array_equal(g.q_target_ned, before[0]) and g.thrust == before[1]


def test_good_target_is_normalised_and_thrust_mask_means_hold(g):
    g.handle(att([1.0005, 0, 0, 0], mask=7 | 64), NOW)
    assert abs(np.linalg.norm(g.q_target_ned) - 1) < 1e-12 and g.thrust is None
    assert g.counters.refused_targets == 0


def test_joint_target_beyond_limits_denied(g):
    out = g.handle(cmd(mav.MAV_CMD_DO_SET_ACTUATOR, 130 / 180, 0, math.nan, math.nan, math.nan, math.nan, 0), NOW)
    assert acks(out) == [mav.MAV_RESULT_DENIED] and np.all(g.q_joint == 0)
    out = g.handle(cmd(mav.MAV_CMD_DO_SET_ACTUATOR, 30 / 180, -20 / 180, math.nan, math.nan, math.nan, math.nan,
                       0), NOW)
    assert acks(out) == [mav.MAV_RESULT_ACCEPTED]
    assert np.allclose(np.degrees(g.q_joint), [30, -20], atol=1e-4)


def test_unknown_parameter_gets_no_param_value_only_statustext(g):
    out = g.handle(roundtrip(mav.MAVLink_param_set_message(1, 1, b"NO_SUCH", 1.0, 9)), NOW)
    assert not [o for o in out if o.msg.get_type() == "PARAM_VALUE"] and texts(out)
    assert g.counters.unknown_params == 1


@pytest.mark.parametrize("value", [1e9, -1.0, math.inf, math.nan])
def test_out_of_range_param_answered_with_value_in_force(g, value):
    old = g.params.values["SMC_EPS"]
    out = g.handle(roundtrip(mav.MAVLink_param_set_message(1, 1, b"SMC_EPS", value, 9)), NOW)
    pv = [o.msg for o in out if o.msg.get_type() == "PARAM_VALUE"]
    assert len(pv) == 1 and pv[0].param_value == old and texts(out)
    assert g.params.values["SMC_EPS"] == old and g.counters.refused_params == 1


def test_param_set_round_trip_and_list_order(g):
    out = g.handle(roundtrip(mav.MAVLink_param_set_message(1, 1, b"SMC_EPS", 0.2, 9)), NOW)
    pv = [o.msg for o in out if o.msg.get_type() == "PARAM_VALUE"][0]
    assert pv.param_value == np.float32(0.2) and pv.param_type == mav.MAV_PARAM_TYPE_REAL32
    lst = [o.msg for o in g.handle(roundtrip(mav.MAVLink_param_request_list_message(1, 1)), NOW)]
    assert [m.param_index for m in lst] == list(range(len(lst))) and {m.param_count for m in lst} == {len(lst)}
    assert "COM_OF_LOSS_T" in [m.param_id for m in lst]


def test_offboard_needs_a_setpoint_and_falls_back_on_loss(g):
    set_off = (mav.MAV_CMD_DO_SET_MODE, 1, MAIN_OFFBOARD, 0)
    assert acks(g.handle(cmd(*set_off), NOW)) == [mav.MAV_RESULT_DENIED] and g.main_mode == MAIN_STABILIZED
    g.handle(att(ROLL10), NOW)
    assert acks(g.handle(cmd(*set_off), NOW + 0.1)) == [mav.MAV_RESULT_ACCEPTED] and g.main_mode == MAIN_OFFBOARD
    assert not g.tick(NOW + 0.5) and g.main_mode == MAIN_OFFBOARD
    assert texts(g.tick(NOW + 1.2)) and g.main_mode == MAIN_STABILIZED and g.counters.failsafes == 1
    assert np.allclose(g.q_target_ned, LEVEL) and g.thrust is None


def test_in_flight_disarm_needs_force(g):
    assert acks(g.handle(cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0), NOW)) == [mav.MAV_RESULT_DENIED]
    assert g.armed
    assert acks(g.handle(cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM), NOW)) == [mav.MAV_RESULT_ACCEPTED]
    assert not g.armed


def test_scenario_running_refuses_every_state_change(g):
    g.scenario_running = True
    for c in (cmd(mav.MAV_CMD_DO_SET_MODE, 1, MAIN_STABILIZED), cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM),
              cmd(mav.MAV_CMD_DO_GRIPPER, 1, 1), cmd(mav.MAV_CMD_DO_SET_ACTUATOR, 0.1, 0.1, 0, 0, 0, 0, 0)):
        assert acks(g.handle(c, NOW)) == [mav.MAV_RESULT_DENIED]
    g.handle(att(ROLL10), NOW)
    out = g.handle(roundtrip(mav.MAVLink_param_set_message(1, 1, b"SMC_EPS", 0.2, 9)), NOW)
    assert [o.msg.param_value for o in out if o.msg.get_type() == "PARAM_VALUE"] == [np.float32(0.05)]
    assert g.armed and not g.gripper and np.allclose(g.q_target_ned, LEVEL)
    assert g.counters.refused_commands == 4 and g.counters.refused_targets == 1
    # reads still work
    out = g.handle(roundtrip(mav.MAVLink_param_request_read_message(1, 1, b"SMC_EPS", -1)), NOW)
    assert [o.msg.param_value for o in out] == [np.float32(0.05)]


def test_other_system_ignored_and_counted(g):
    assert g.handle(cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM, sysid=7), NOW) == []
    assert g.handle(att(ROLL10, sysid=7), NOW) == [] and g.armed and np.allclose(g.q_target_ned, LEVEL)
    assert g.counters.other_system == 2


def test_every_command_is_acknowledged(g):
    for c in (cmd(31000), cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
              cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 100000)):
        assert len(acks(g.handle(c, NOW))) == 1
    assert g.rates[mav.MAVLINK_MSG_ID_ATTITUDE] == 10.0
    out = g.handle(cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION), NOW)
    av = [o.msg for o in out if o.msg.get_type() == "AUTOPILOT_VERSION"][0]
    assert av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert not av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST


def test_mission_count_zero(g):
    out = g.handle(roundtrip(mav.MAVLink_mission_request_list_message(1, 1, 0)), NOW)
    assert [o.msg.count for o in out if o.msg.get_type() == "MISSION_COUNT"] == [0]


def test_other_component_ignored_and_counted(g):
    # GIVEN messages for component 190 of our system THEN nothing is done or answered, and each is counted
    m = roundtrip(mav.MAVLink_command_long_message(1, 190, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, FORCE_DISARM,
                                                    0, 0, 0, 0, 0))
    assert g.handle(m, NOW) == [] and g.armed
    m = roundtrip(mav.MAVLink_param_set_message(1, 190, b"SMC_EPS", 0.2, 9))
    assert g.handle(m, NOW) == [] and g.params.values["SMC_EPS"] == np.float32(0.05)
    assert g.counters.other_component == 2 and g.counters.other_system == 0
    # AND component 0 (broadcast) is ours
    assert acks(g.handle(cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HEARTBEAT), NOW)) == [
        mav.MAV_RESULT_ACCEPTED]
