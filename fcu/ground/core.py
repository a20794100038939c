"""The vehicle's ground-station side without I/O: modes, targets, parameters, routing; the messages it answers.

`Ground.handle(msg, now, t_us)` takes one decoded MAVLink message from a ground tool and returns the messages to
send back (`Out`); `tick(now)` runs the wall-clock failsafes; `streams(tel)` returns the telemetry due at the
step's simulated time; `target()` is what the control core is asked to track. The commands are in
`fcu.ground.commands`, the streams in `fcu.ground.streams`, FTP in `fcu.ground.ftp`, the served parameters in
`fcu.ground.params`; frame conversions are the HIL contract's (`plant.hil.contract`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.ground import commands, ftp, streams
from fcu.ground.contract import (
    CONTACT_TOL_M,
    MAIN_OFFBOARD,
    MAIN_STABILIZED,
    MASK_IGNORE_ATTITUDE,
    MASK_IGNORE_RATES,
    MASK_IGNORE_THRUST,
    PREARM_CONTACT,
    PREARM_JOINT,
    PREARM_NO_ATTITUDE,
    PREARM_NO_PLANT,
    PREARM_TILT,
    QUAT_UNIT_TOL,
    STATUSTEXT_REPEAT_S,
    Out,
    custom_mode,
    text_of,
    tilt_of,
)
from fcu.ground.params import ParamStore
from fcu.ground.streams import StreamScheduler, Telemetry
from fcu.target import Target
from plant import contact
from plant.frames import euler_from_quat, quat_from_euler
from plant.hil import contract as hil
from plant.hil.messages import Message
from plant.model import Model, default_model


@dataclass
class Counters:
    """Refusals and other events the ground side counts."""

    commands: int = 0
    refused_commands: int = 0
    refused_targets: int = 0
    refused_params: int = 0
    unknown_params: int = 0
    other_system: int = 0
    other_component: int = 0         # addressed to another component of this system: ignored, as PX4 routes
    setpoints: int = 0
    failsafes: int = 0
    ignored: int = 0                 # well-formed messages of a type the vehicle does not handle
    errors: int = 0                  # messages whose handling or answer raised (counted by the shell; should stay 0)
    refused_arming: int = 0          # pre-arm checks that failed


@dataclass
class Ground:
    """The ground-station side of the vehicle: state machine for modes, targets, commands, params, streams."""

    sysid: int = 1
    n_links: int = 2
    armed: bool = True
    main_mode: int = MAIN_STABILIZED
    sub_mode: int = 0
    scenario_running: bool = False
    params: ParamStore = field(default_factory=ParamStore)
    counters: Counters = field(default_factory=Counters)
    q_target_ned: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    thrust: float | None = None
    q_joint: np.ndarray = field(default_factory=lambda: np.zeros(2))
    gripper: bool = False
    last_setpoint: float = -math.inf       # wall time of the last accepted SET_ATTITUDE_TARGET
    in_flight: bool = True
    hil_lost: bool = False                 # the plant is silent (stall): heartbeat system_status CRITICAL
    hil_up: bool = False                   # paired with a plant that is not stalled (a pre-arm check)
    terminated: bool = False               # the safety envelope cut the motors: FLIGHT_TERMINATION until re-armed
    start_armed: bool = True               # armed at start-up (hovering) or not (on the ground): a reset's state
    reset_pending: bool = False            # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN accepted: the shell resets next step
    bad_packets: int = 0                   # frames the links could not parse (the shell's count; SYS_STATUS)
    scheduler: StreamScheduler = field(default_factory=StreamScheduler)
    _said: dict[str, float] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)     # texts for the shell's console log
    _target_key: tuple | None = None                    # what `target()` last built its Target from
    _target: Target | None = None
    vehicle: Model = field(default_factory=default_model)   # the nominal geometry the pre-arm contact check uses

    # -- what the controller tracks --

    def target(self) -> Target:
        """The target in force, in the thesis' frames (filtered: ground targets are steps)."""
        key = (self.q_target_ned.tobytes(), self.thrust, self.q_joint.tobytes(), self.gripper)
        if key != self._target_key or self._target is None:     # built once per change, not once per step
            euler = euler_from_quat(hil.quat_from_mav(self.q_target_ned))
            self._target = Target(euler=euler, filtered=True, thrust=self.thrust, q=self.q_joint.copy(),
                                  q_dot=np.zeros(self.n_links), gripper=self.gripper)
            self._target_key = key
        return self._target

    def custom_mode(self) -> int:
        return custom_mode(self.main_mode, self.sub_mode)

    def heartbeat(self) -> mav.MAVLink_message:
        """HEARTBEAT: quadrotor, autopilot GENERIC, PX4-layout custom_mode."""
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        status = (mav.MAV_STATE_FLIGHT_TERMINATION if self.terminated else mav.MAV_STATE_CRITICAL if self.hil_lost
                  else mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY)
        return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC, base,
                                             self.custom_mode(), status, 3)

    def autopilot_version(self) -> mav.MAVLink_message:
        return streams.autopilot_version(self.sysid)

    def sys_status(self, tel: Telemetry) -> mav.MAVLink_message:
        return streams.sys_status(self, tel)

    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO, now: float | None = None) -> list[Out]:
        """A STATUSTEXT to every link (a repeated text at most once per STATUSTEXT_REPEAT_S)."""
        now = time.monotonic() if now is None else now
        if now - self._said.get(text, -math.inf) < STATUSTEXT_REPEAT_S:
            return []
        self._said[text] = now
        self.events.append(text)
        return [Out(mav.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0), "all")]

    def refuse(self, text: str, now: float, severity: int = mav.MAV_SEVERITY_WARNING) -> list[Out]:
        """Why a request was refused: a STATUSTEXT to the requester, every time, in the datagram of its answer (it
        is part of the answer, as the COMMAND_ACK is); the console is told at most once per STATUSTEXT_REPEAT_S."""
        if now - self._said.get(text, -math.inf) >= STATUSTEXT_REPEAT_S:
            self._said[text] = now
            self.events.append(text)
        return [Out(mav.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0), "reply")]

    def _drop(self, text: str, now: float) -> list[Out]:
        """Why a message without an answer (SET_ATTITUDE_TARGET) was dropped: said at most once per
        STATUSTEXT_REPEAT_S (a stream of bad setpoints must not become a stream of texts)."""
        return self.statustext(text, mav.MAV_SEVERITY_WARNING, now)

    # -- incoming messages --

    def _for_us(self, msg: Message) -> bool:
        """MAVLink routing as PX4: our system (or 0, broadcast) and our component (or 0); others counted, ignored."""
        ts = getattr(msg, "target_system", 0)
        if ts not in (0, self.sysid):
            self.counters.other_system += 1
            return False
        tc = getattr(msg, "target_component", 0)
        if tc not in (0, hil.COMP_FCU):
            self.counters.other_component += 1
            return False
        return True

    def handle(self, msg: Message, now: float, t_us: int = 0) -> list[Out]:
        """Answer one message from a ground tool (now: wall time, s; t_us: simulated time)."""
        h = _HANDLERS.get(msg.get_type())
        if h is None:
            self.counters.ignored += 1
            return []
        if not self._for_us(msg):
            return []
        return h(self, msg, now, t_us)

    def failure_answer(self, m: Message) -> list[Out]:
        """The protocol's failure answer to m (COMMAND_ACK FAILED for a command), when answering it raised."""
        return commands.failure_answer(m)

    def _set_attitude_target(self, m: Message, now: float, t_us: int) -> list[Out]:
        mask = int(m.type_mask)
        if self.scenario_running:
            self.counters.refused_targets += 1
            return self._drop("attitude target refused: scenario running", now)
        q = np.array(m.q, dtype=float)
        thrust = float(m.thrust)
        ignore_att, ignore_thr = bool(mask & MASK_IGNORE_ATTITUDE), bool(mask & MASK_IGNORE_THRUST)
        if ignore_att and (mask & MASK_IGNORE_RATES) != MASK_IGNORE_RATES:
            self.counters.refused_targets += 1
            return self._drop("body-rate targets are not supported", now)
        if not ignore_att:
            nq = float(np.linalg.norm(q)) if np.all(np.isfinite(q)) else math.nan
            if not (abs(nq - 1.0) <= QUAT_UNIT_TOL):
                self.counters.refused_targets += 1
                return self._drop(f"attitude target refused: |q|={nq:.4g} not unit", now)
        if not ignore_thr and not (0.0 <= thrust <= 1.0):
            self.counters.refused_targets += 1
            return self._drop(f"attitude target refused: thrust {thrust:.4g} not in [0,1]", now)
        if not ignore_att:
            self.q_target_ned = q / np.linalg.norm(q)
        self.thrust = None if ignore_thr else thrust
        self.last_setpoint = now
        self.counters.setpoints += 1
        return []

    def setpoint_fresh(self, now: float) -> bool:
        return now - self.last_setpoint <= self.params.values["COM_OF_LOSS_T"]

    def level_hold(self) -> None:
        """STABILIZED, level attitude at the present yaw target, altitude hold.

        (The 3-2-1 Euler <-> quaternion formulas are the same in any frame pair, so they apply to NED/FRD too.)
        """
        yaw = euler_from_quat(self.q_target_ned)[2]
        self.q_target_ned = quat_from_euler(0.0, 0.0, float(yaw))
        self.thrust = None
        self.main_mode, self.sub_mode = MAIN_STABILIZED, 0

    def prearm_failure(self) -> tuple[int, str] | None:
        """Why the vehicle may not arm now (PREARM_* code, the STATUSTEXT), or None: a plant paired and heard and,
        with the safety envelope on, the vehicle upright (tilt within SAF_PREARM_TILT), every joint within its
        command limit (ARM_QMAX) and standing on its landing gear: no rotor hub, link or end effector on the ground
        (within CONTACT_TOL_M of it, from the measured altitude, attitude and joints and the nominal geometry)."""
        if not self.hil_up or self.hil_lost:
            return PREARM_NO_PLANT, "Arming denied: no plant (HIL link down)"
        if self.params.values["SAF_EN"] < 0.5:
            return None
        tel = self.scheduler.last
        if tel is None:
            return PREARM_NO_ATTITUDE, "Arming denied: no attitude yet"
        tilt = math.degrees(tilt_of(tel.quat))
        limit = self.params.values["SAF_PREARM_TILT"]
        if tilt > limit:
            return PREARM_TILT, f"Arming denied: tilt {tilt:.0f} deg > {limit:.0f} deg"
        q = np.asarray(tel.meas.arm[:self.n_links], dtype=float)
        qmax = self.params.values["ARM_QMAX"]
        for i, qi in enumerate(q):
            if not abs(qi) <= qmax + 1e-6:
                return PREARM_JOINT, (f"Arming denied: joint {i + 1} at {math.degrees(qi):.0f} deg > "
                                      f"{math.degrees(qmax):.0f} deg")
        z = tel.meas.alt * 1e-3 - hil.HOME_ALT_M
        h = contact.point_heights(self.vehicle, tel.quat, z, q)
        names = contact.point_names(self.n_links)
        for j in range(4, len(names)):              # the feet are what it stands on
            if h[j] <= CONTACT_TOL_M:
                return PREARM_CONTACT, f"Arming denied: {names[j]} on the ground"
        return None

    # -- parameters --

    def _param_value(self, i: int) -> Out:
        p = self.params.defs[i]
        return Out(mav.MAVLink_param_value_message(p.name.encode(), self.params.values[p.name],
                                                   mav.MAV_PARAM_TYPE_REAL32, len(self.params), i), "reply")

    def _param_list(self, m: Message, now: float, t_us: int) -> list[Out]:
        return [self._param_value(i) for i in range(len(self.params))]

    def _param_read(self, m: Message, now: float, t_us: int) -> list[Out]:
        if m.param_index >= 0:                   # otherwise (-1, or any negative) by name
            if m.param_index >= len(self.params):
                return self.refuse(f"no parameter with index {m.param_index}", now)
            return [self._param_value(m.param_index)]
        name = text_of(m.param_id)
        if name not in self.params.index:
            self.counters.unknown_params += 1
            return self.refuse(f"unknown parameter {name}", now)
        return [self._param_value(self.params.index[name])]

    def _param_set(self, m: Message, now: float, t_us: int) -> list[Out]:
        name = text_of(m.param_id)
        if name not in self.params.index:
            self.counters.unknown_params += 1
            return self.refuse(f"unknown parameter {name}", now)
        i = self.params.index[name]
        if m.param_type != mav.MAV_PARAM_TYPE_REAL32:
            self.counters.refused_params += 1
            return [self._param_value(i)] + self.refuse(f"{name}: type {m.param_type} refused (all REAL32)", now)
        if self.scenario_running:
            self.counters.refused_params += 1
            return [self._param_value(i)] + self.refuse(f"{name} not set: scenario running", now)
        try:
            self.params.set(name, float(m.param_value))
        except ValueError as exc:
            self.counters.refused_params += 1
            return [self._param_value(i)] + self.refuse(str(exc), now)
        return [self._param_value(i)]

    def load_params(self, values: Mapping[str, float]) -> None:
        for k, v in values.items():
            self.params.set(k, v)

    # -- other messages --

    def _mission_list(self, m: Message, now: float, t_us: int) -> list[Out]:
        kind = getattr(m, "mission_type", 0)
        if kind not in (mav.MAV_MISSION_TYPE_MISSION, mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY):
            return [Out(mav.MAVLink_mission_ack_message(m.get_srcSystem(), m.get_srcComponent(),
                                                        mav.MAV_MISSION_UNSUPPORTED, kind))]
        return [Out(mav.MAVLink_mission_count_message(m.get_srcSystem(), m.get_srcComponent(), 0, kind))]

    def _timesync(self, m: Message, now: float, t_us: int) -> list[Out]:
        if m.tc1 != 0:
            return []
        return [Out(mav.MAVLink_timesync_message(int(t_us) * 1000 + 1, m.ts1))]

    def _heartbeat(self, m: Message, now: float, t_us: int) -> list[Out]:
        return []

    def _ftp(self, m: Message, now: float, t_us: int) -> list[Out]:
        return ftp.handle(m)

    # -- wall-clock failsafes --

    def tick(self, now: float) -> list[Out]:
        """OFFBOARD setpoint loss (COM_OF_LOSS_T, wall): back to STABILIZED level hold."""
        if self.main_mode == MAIN_OFFBOARD and not self.setpoint_fresh(now):
            self.level_hold()
            self.counters.failsafes += 1
            return self.statustext("offboard setpoints lost: STABILIZED level hold", mav.MAV_SEVERITY_WARNING, now)
        return []

    # -- streams on simulated time --

    @property
    def rates(self) -> dict[int, float]:
        """Stream rates (Hz of simulated time) by message id."""
        return self.scheduler.rates

    def reset_to_start(self) -> None:
        """The ground side of a vehicle reset: modes, targets, arm state as at start-up (parameters stay)."""
        self.armed = self.start_armed
        self.main_mode, self.sub_mode = MAIN_STABILIZED, 0
        self.q_target_ned = np.array([1.0, 0.0, 0.0, 0.0])
        self.thrust = None
        self.q_joint = np.zeros(2)
        self.gripper = False
        self.last_setpoint = -math.inf
        self.terminated = False
        self.reset_pending = False

    def restart_streams(self) -> None:
        """Streams due again from the next step (a new plant started its simulated time again at 0)."""
        self.scheduler.restart()

    def streams(self, tel: Telemetry) -> list[mav.MAVLink_message]:
        """The stream messages due at tel.time_us (each stream at its rate, on simulated time)."""
        return self.scheduler.due(tel, self)


_HANDLERS: dict[str, Callable[[Ground, object, float, int], list[Out]]] = {
    "SET_ATTITUDE_TARGET": Ground._set_attitude_target,
    "COMMAND_LONG": commands.command,
    "COMMAND_INT": commands.command,
    "SET_MODE": commands.set_mode_message,
    "PARAM_REQUEST_LIST": Ground._param_list,
    "PARAM_REQUEST_READ": Ground._param_read,
    "PARAM_SET": Ground._param_set,
    "MISSION_REQUEST_LIST": Ground._mission_list,
    "TIMESYNC": Ground._timesync,
    "HEARTBEAT": Ground._heartbeat,
    "FILE_TRANSFER_PROTOCOL": Ground._ftp,
}
