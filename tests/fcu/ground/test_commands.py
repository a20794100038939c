"""The ground contract's commands: the pre-arm checks (a plant paired, joints, SAF_PREARM_TILT, ground contact)."""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import PREARM_CONTACT, PREARM_JOINT, PREARM_NO_PLANT, PREARM_TILT
from fcu.ground.core import Ground
from fcu.ground.streams import Telemetry
from plant.frames import quat_from_euler
from plant.hil import contract as hil
from plant.model import default_model
from plant.state import initial_state


def _arm(g: Ground) -> tuple[int, int, list[str]]:
    m = mav.MAVLink(None, 1, 1).parse_buffer(mav.MAVLink_command_long_message(
        1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav.MAVLink(None, 255, 190)))[0]
    outs = g.handle(m, 100.0)
    ack = next(o.msg for o in outs if o.msg.get_type() == "COMMAND_ACK")
    return ack.result, ack.result_param2, [o.msg.text for o in outs if o.msg.get_type() == "STATUSTEXT"]


def _tel(quat_thesis: np.ndarray) -> Telemetry:
    x = initial_state(default_model())
    return Telemetry(0, hil.measure(x, 0, 2), quat_thesis, np.zeros(4), np.zeros(2), np.zeros(3), 0.0)


def test_arming_is_refused_while_tilted_or_without_a_plant():
    g = Ground(armed=False)
    # GIVEN no plant paired THEN arming is refused, saying why
    assert _arm(g) == (mav.MAV_RESULT_DENIED, PREARM_NO_PLANT, ["Arming denied: no plant (HIL link down)"])
    g.hil_up = True
    # GIVEN the vehicle lying at roll 91 deg THEN refused, the tilt in the reason
    g.scheduler.last = _tel(quat_from_euler(math.radians(91), 0, 0))
    assert _arm(g) == (mav.MAV_RESULT_DENIED, PREARM_TILT, ["Arming denied: tilt 91 deg > 30 deg"])
    assert not g.armed and g.counters.refused_arming == 2
    # GIVEN it upright (tilt 20 deg) THEN armed
    g.scheduler.last = _tel(quat_from_euler(math.radians(20), 0, 0))
    assert _arm(g)[0] == mav.MAV_RESULT_ACCEPTED and g.armed


def _tel_state(roll_deg: float, z: float, q_deg: tuple[float, float]) -> Telemetry:
    """The telemetry of a vehicle at rest: roll, body-origin height z (m), joint angles (deg)."""
    x = initial_state(default_model())
    x[0:3] = [0.0, 0.0, z]
    quat = quat_from_euler(math.radians(roll_deg), 0, 0)
    x[6:10] = quat
    x[13:15] = np.radians(q_deg)
    return Telemetry(0, hil.measure(x, 0, 2), quat, np.zeros(4), np.zeros(2), np.zeros(3), 0.0)


def test_arming_is_refused_with_a_joint_beyond_its_limit():
    g = Ground(armed=False, hil_up=True)
    # GIVEN the vehicle upright on its gear, joint 1 resting at 150 deg (its stop, beyond ARM_QMAX = 120 deg)
    g.scheduler.last = _tel_state(0.0, 1.1, (150.0, 0.0))
    # THEN arming is refused, the joint and the limit in the reason
    assert _arm(g) == (mav.MAV_RESULT_DENIED, PREARM_JOINT, ["Arming denied: joint 1 at 150 deg > 120 deg"])
    # AND with the joint back within the limit it arms
    g.scheduler.last = _tel_state(0.0, 1.1, (119.0, -30.0))
    assert _arm(g)[0] == mav.MAV_RESULT_ACCEPTED and g.armed


def test_arming_is_refused_with_the_end_effector_on_the_ground():
    g = Ground(armed=False, hil_up=True)
    g.params.set("SAF_PREARM_TILT", 60.0)
    # GIVEN the vehicle resting at roll 40 deg on two feet (body [., -0.25, -1.1] at z = 0: the origin at
    # 0.25 sin 40 + 1.1 cos 40 m), the straight arm at q1 = -40 deg pointing down: its tip 1 m below the origin
    z = 0.25 * math.sin(math.radians(40)) + 1.1 * math.cos(math.radians(40))
    g.scheduler.last = _tel_state(40.0, z, (-40.0, 0.0))
    # THEN arming is refused: it cannot take off from there
    assert _arm(g) == (mav.MAV_RESULT_DENIED, PREARM_CONTACT, ["Arming denied: end effector on the ground"])
    # AND with the arm swung clear (q1 = +40 deg) it arms
    g.scheduler.last = _tel_state(40.0, z, (40.0, 0.0))
    assert _arm(g)[0] == mav.MAV_RESULT_ACCEPTED


def test_a_vehicle_standing_on_its_gear_arms():
    g = Ground(armed=False, hil_up=True)
    # GIVEN level at rest on the gear (feet at z = 0), arm hanging (tip 0.1 m above the ground) THEN it arms
    g.scheduler.last = _tel_state(0.0, 1.1, (0.0, 0.0))
    assert _arm(g)[0] == mav.MAV_RESULT_ACCEPTED
