"""The vehicle's commands (COMMAND_LONG, COMMAND_INT, SET_MODE): one honest COMMAND_ACK each (docs/spec/wire.md).

Every index, selector or enum argument must be a finite whole number in range (`int_arg`) or the command is
DENIED; a refusal's reason goes to the requester as a STATUSTEXT in the datagram of its COMMAND_ACK.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from fcu.ground import reports
from fcu.ground.contract import (
    ACCEPTED,
    DENIED,
    FAILED,
    FORCE_DISARM,
    MAIN_AUTO,
    MAIN_OFFBOARD,
    MAIN_STABILIZED,
    MSG_ID_MAX,
    N_ACTUATORS,
    SUB_LOITER,
    UNSUPPORTED,
    Out,
    int_arg,
    mode_of,
)
from fcu.ground.state import VehicleState
from plant.hil.messages import Message

#: (result, reason for COMMAND_ACK.result_param2) or a bare result.
Result = int | tuple[int, int]

#: Commands that change the vehicle's state: refused while a scripted scenario flies.
STATE_CHANGING = frozenset((mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_DO_SET_ACTUATOR,
                            mav.MAV_CMD_DO_GRIPPER, mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN))


def command(g: VehicleState, m: Message, now: float, t_us: int) -> list[Out]:
    """COMMAND_LONG and COMMAND_INT: one COMMAND_ACK each, with an honest result."""
    g.counters.commands += 1
    if m.get_type() == "COMMAND_INT":
        p = [m.param1, m.param2, m.param3, m.param4, float(m.x), float(m.y), m.z]
    else:
        p = [m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7]
    cmd = int(m.command)
    result, extra = dispatch(g, cmd, p, now, t_us)
    return ack(g, m, cmd, result, extra)


def set_mode_message(g: VehicleState, m: Message, now: float, t_us: int) -> list[Out]:
    """SET_MODE (message 11, older tools): as MAV_CMD_DO_SET_MODE, answered by its COMMAND_ACK (as PX4)."""
    g.counters.commands += 1
    main, sub = mode_of(int(m.custom_mode))
    cmd = mav.MAV_CMD_DO_SET_MODE
    if g.scenario_running:
        return ack(g, m, cmd, DENIED, g.refuse("command refused: scenario running", now))
    result, extra = set_mode(g, [float(m.base_mode), float(main), float(sub)], now)
    return ack(g, m, cmd, result, extra)


def ack(g: VehicleState, m: Message, cmd: int, result: Result, extra: list[Out]) -> list[Out]:
    """The COMMAND_ACK of cmd to m's sender (a refused arming says why in result_param2), then extra."""
    reason = 0
    if isinstance(result, tuple):
        result, reason = result
    if result != ACCEPTED:
        g.counters.refused_commands += 1
    msg = mav.MAVLink_command_ack_message(cmd, result, 0, reason, m.get_srcSystem(), m.get_srcComponent())
    return [Out(msg)] + extra


def failure_answer(m: Message) -> list[Out]:
    """The protocol's failure answer to m (COMMAND_ACK FAILED for a command), when answering it raised."""
    kind = m.get_type()
    if kind in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE"):
        cmd = mav.MAV_CMD_DO_SET_MODE if kind == "SET_MODE" else int(m.command)
        return [Out(mav.MAVLink_command_ack_message(cmd, FAILED, 0, 0, m.get_srcSystem(), m.get_srcComponent()))]
    return []


def dispatch(g: VehicleState, cmd: int, p: list[float], now: float, t_us: int) -> tuple[Result, list[Out]]:
    """The result of one command with params p, and what else to send."""
    if cmd in STATE_CHANGING and g.scenario_running:
        return DENIED, g.refuse("command refused: scenario running", now)
    if cmd == mav.MAV_CMD_DO_SET_MODE:
        return set_mode(g, p, now)
    if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
        return arm_disarm(g, p, now)
    if cmd == mav.MAV_CMD_DO_SET_ACTUATOR:
        return set_actuator(g, p, now)
    if cmd == mav.MAV_CMD_DO_GRIPPER:
        return gripper(g, p, now)
    if cmd == mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
        return reboot(g, p, now)
    if cmd == mav.MAV_CMD_REQUEST_MESSAGE:
        return request_message(g, p[0], t_us)
    if cmd == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return ACCEPTED, [Out(reports.autopilot_version(g.sysid))]
    if cmd in (mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_CMD_GET_MESSAGE_INTERVAL):
        return message_interval(g, cmd, p, now)
    return UNSUPPORTED, []


def set_mode(g: VehicleState, p: list[float], now: float) -> tuple[Result, list[Out]]:
    """MAV_CMD_DO_SET_MODE [base mode, PX4 main mode, sub mode]: STABILIZED, OFFBOARD (with a fresh setpoint),
    AUTO.LOITER as a level hold."""
    base, main, sub = int_arg(p[0], 0, 255), int_arg(p[1], 0, 255), int_arg(p[2], 0, 255)
    if base is None or main is None or sub is None:
        return DENIED, g.refuse(f"set mode: {p[0]:g}, {p[1]:g}, {p[2]:g} are not mode numbers", now)
    if not base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return UNSUPPORTED, g.refuse("set mode: only custom (PX4-layout) modes", now)
    if main == MAIN_STABILIZED:
        changed = g.main_mode != MAIN_STABILIZED
        g.set_mode(MAIN_STABILIZED, 0)
        return ACCEPTED, g.statustext("mode: STABILIZED", now=now) if changed else []
    if main == MAIN_OFFBOARD:
        if not g.setpoint_fresh(now):
            return DENIED, g.refuse(g.offboard_refusal(now), now)
        changed = g.main_mode != MAIN_OFFBOARD
        g.set_mode(MAIN_OFFBOARD, 0)
        return ACCEPTED, g.statustext("mode: OFFBOARD", now=now) if changed else []
    if main == MAIN_AUTO and sub == SUB_LOITER:
        g.level_hold()
        return ACCEPTED, g.statustext("Hold: STABILIZED level, holding altitude", now=now)
    return UNSUPPORTED, g.refuse(f"mode {main}.{sub} is not supported (6, 7)", now)


def arm_disarm(g: VehicleState, p: list[float], now: float) -> tuple[Result, list[Out]]:
    """MAV_CMD_COMPONENT_ARM_DISARM: arming passes the pre-arm checks; a disarm in flight needs PX4's force."""
    arm, force = p[0], p[1] == FORCE_DISARM
    if arm == 1.0:
        if g.armed:
            return ACCEPTED, []
        why = g.prearm_failure()
        if why is not None:
            g.counters.refused_arming += 1
            return (DENIED, why[0]), g.refuse(why[1], now, mav.MAV_SEVERITY_CRITICAL)
        g.arm()
        return ACCEPTED, g.statustext("armed", now=now)
    if arm == 0.0:
        if g.in_flight and g.armed and not force:
            return DENIED, g.refuse("disarm refused: in flight (force: 21196)", now)
        changed = g.armed
        g.disarm()
        return ACCEPTED, g.statustext("disarmed" + (" (forced)" if force else ""), now=now) if changed else []
    return DENIED, g.refuse(f"arm/disarm: param1 {arm} is not 0 or 1", now)


def set_actuator(g: VehicleState, p: list[float], now: float) -> tuple[Result, list[Out]]:
    """MAV_CMD_DO_SET_ACTUATOR: joint targets q_i = param_i * pi (NaN keeps a joint's), actuator set 0 only."""
    if int_arg(p[6], 0, 0) is None:
        return DENIED, g.refuse(f"set actuator: no actuator set {p[6]:g} (only 0)", now)
    for i in range(g.n_links, N_ACTUATORS):
        if not math.isnan(p[i]):
            return DENIED, g.refuse(f"set actuator: no actuator {i + 1} (the arm has {g.n_links})", now)
    q = g.q_joint.copy()
    lim = g.params.values["ARM_QMAX"]
    for i in range(min(g.n_links, 2)):
        v = p[i]
        if math.isnan(v):
            continue                       # NaN: leave this actuator as it is (MAVLink)
        qi = v * math.pi
        if not (math.isfinite(qi) and abs(qi) <= lim + 1e-6):
            return DENIED, g.refuse(f"joint {i + 1} target {math.degrees(qi):.1f} deg beyond "
                                    f"+-{math.degrees(lim):.0f} deg", now)
        q[i] = qi
    g.set_joint_targets(q)
    return ACCEPTED, []


def gripper(g: VehicleState, p: list[float], now: float) -> tuple[Result, list[Out]]:
    """MAV_CMD_DO_GRIPPER [instance 0 or 1, action 0 release / 1 grab]: forwarded to the plant (controls[6])."""
    if int_arg(p[0], 0, 1) is None:
        return DENIED, g.refuse(f"gripper {p[0]:g} does not exist (0 or 1)", now)
    action = int_arg(p[1], 0, 1)
    if action is None:
        return DENIED, g.refuse(f"gripper action {p[1]:g} is not 0 or 1", now)
    g.set_gripper(action == 1)
    return ACCEPTED, g.statustext("gripper: grab" if g.gripper else "gripper: release", now=now)


def reboot(g: VehicleState, p: list[float], now: float) -> tuple[Result, list[Out]]:
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN [autopilot 1 = reboot, companion, ..., param6 force]: a vehicle reset.

    The fcu returns to its start state and asks the plant over the HIL link to return to its own (the shell does
    it on the next step: HIL_ACTUATOR_CONTROLS flags bit 1); simulated time runs on. Refused while armed unless
    param6 is the force value 21196 (as a disarm in flight); shutdown and bootloader do not exist here.
    """
    action = int_arg(p[0], 0, 3)
    if action is None or int_arg(p[1], 0, 3) is None:
        return DENIED, g.refuse(f"reboot: {p[0]:g}, {p[1]:g} are not reboot actions (0..3)", now)
    if action == 0:
        return (ACCEPTED, []) if p[1] == 0 else (UNSUPPORTED, g.refuse("reboot: no companion computer", now))
    if action != 1:
        return UNSUPPORTED, g.refuse("reboot: only 1 (reset to the start state)", now)
    if g.armed and p[5] != FORCE_DISARM:
        return DENIED, g.refuse("reset refused: armed (force: 21196)", now)
    if not g.hil_up:
        return DENIED, g.refuse("reset refused: no plant (HIL link down)", now)
    g.request_reset()
    return ACCEPTED, []


def request_message(g: VehicleState, mid_f: float, t_us: int) -> tuple[Result, list[Out]]:
    """MAV_CMD_REQUEST_MESSAGE: AUTOPILOT_VERSION, HOME_POSITION, HEARTBEAT and every stream's message."""
    mid = int_arg(mid_f, 0, MSG_ID_MAX)
    if mid is None:
        return DENIED, []
    if mid == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        return ACCEPTED, [Out(reports.autopilot_version(g.sysid))]
    if mid == mav.MAVLINK_MSG_ID_HOME_POSITION:
        return ACCEPTED, [Out(reports.home_position(t_us))]
    if mid == mav.MAVLINK_MSG_ID_HEARTBEAT:
        return ACCEPTED, [Out(reports.heartbeat(g))]
    last = g.scheduler.last
    if mid in g.scheduler.rates and last is not None:
        return ACCEPTED, [Out(m) for m in reports.message(mid, last, g)]
    return UNSUPPORTED, []


def message_interval(g: VehicleState, cmd: int, p: list[float], now: float) -> tuple[Result, list[Out]]:
    """MAV_CMD_SET_MESSAGE_INTERVAL [id, interval µs] and MAV_CMD_GET_MESSAGE_INTERVAL [id] (MESSAGE_INTERVAL)."""
    mid = int_arg(p[0], 0, MSG_ID_MAX)
    if mid is None:
        return DENIED, g.refuse(f"message interval: {p[0]:g} is not a message id", now)
    if cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
        return g.scheduler.set_interval(mid, p[1]), []
    if mid not in g.scheduler.rates:
        return UNSUPPORTED, []
    return ACCEPTED, [Out(mav.MAVLink_message_interval_message(mid, g.scheduler.interval_us(mid)))]
