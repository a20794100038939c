"""The vehicle's ground-station side without I/O: modes, targets, parameters, routing; the messages it answers.

`Ground.handle(msg, now, t_us)` takes one decoded MAVLink message from a ground tool and returns the messages to
send back (`Out`); `tick(now)` runs the wall-clock failsafes; `streams(tel)` returns the telemetry due at the
step's simulated time; `target()` is what the control core is asked to track. The state and its changes are
`fcu.ground.state`'s, the commands `fcu.ground.commands`', the streams' timing `fcu.ground.streams`', the messages
they carry `fcu.ground.reports`', FTP `fcu.ground.ftp`'s, the served parameters `fcu.ground.params`'; frame
conversions are the HIL contract's (`plant.hil.contract`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.ground import commands, ftp, reports
from fcu.ground.contract import (
    MAIN_OFFBOARD,
    MASK_IGNORE_ATTITUDE,
    MASK_IGNORE_RATES,
    MASK_IGNORE_THRUST,
    QUAT_UNIT_TOL,
    Out,
    text_of,
)
from fcu.ground.params import decode, encode, wire_type
from fcu.ground.state import VehicleState
from fcu.ground.streams import Telemetry
from fcu.target import Target
from plant.frames import euler_from_quat
from plant.hil import contract as hil
from plant.hil.messages import Message


@dataclass
class Ground(VehicleState):
    """The ground-station side of the vehicle: routes and answers the messages, runs the failsafes and the streams
    (the state it changes, and how, is `VehicleState`'s)."""

    _target_key: tuple | None = None                    # what `target()` last built its Target from
    _target: Target | None = None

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

    def heartbeat(self) -> mav.MAVLink_message:
        return reports.heartbeat(self)

    def autopilot_version(self) -> mav.MAVLink_message:
        return reports.autopilot_version(self.sysid)

    def sys_status(self, tel: Telemetry) -> mav.MAVLink_message:
        return reports.sys_status(self, tel)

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
        self.set_attitude_target(None if ignore_att else q / np.linalg.norm(q), None if ignore_thr else thrust, now)
        self.counters.setpoints += 1
        return []

    def _position_target(self, m: Message, now: float, t_us: int) -> list[Out]:
        """SET_POSITION_TARGET_*: a position, velocity or acceleration setpoint, which this vehicle does not fly
        (attitude targets only); remembered, so that an OFFBOARD refusal can say what came instead."""
        kind = setpoint_kind(int(m.type_mask))
        self.note_other_setpoint(kind, now)
        self.counters.refused_targets += 1
        return self._drop(f"{kind} setpoints unsupported: attitude only", now)

    # -- parameters --

    def _param_value(self, i: int) -> Out:
        p = self.params.defs[i]
        return Out(mav.MAVLink_param_value_message(p.name.encode(), encode(p, self.params.values[p.name]),
                                                   wire_type(p), len(self.params), i), "reply")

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
        p = self.params.defs[i]
        value = decode(m.param_type, m.param_value)       # REAL32 for any parameter; INT32 for an integer one
        if value is None or (m.param_type == mav.MAV_PARAM_TYPE_INT32 and not p.integer):
            self.counters.refused_params += 1
            want = "INT32 or REAL32" if p.integer else "REAL32"
            return [self._param_value(i)] + self.refuse(f"{name}: type {m.param_type} refused ({want})", now)
        if self.scenario_running:
            self.counters.refused_params += 1
            return [self._param_value(i)] + self.refuse(f"{name} not set: scenario running", now)
        try:
            self.params.set(name, value)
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

    def restart_streams(self) -> None:
        """Streams due again from the next step (a new plant started its simulated time again at 0)."""
        self.scheduler.restart()

    def streams(self, tel: Telemetry) -> list[mav.MAVLink_message]:
        """The stream messages due at tel.time_us (each stream at its rate, on simulated time)."""
        return [m for mid in self.scheduler.due(tel) for m in reports.message(mid, tel, self)]


def setpoint_kind(type_mask: int) -> str:
    """What a SET_POSITION_TARGET_* sets (POSITION_TARGET_TYPEMASK): position, velocity or acceleration."""
    if type_mask & 0b111 != 0b111:
        return "position"
    if type_mask & 0b111000 != 0b111000:
        return "velocity"
    if type_mask & 0b111000000 != 0b111000000:
        return "acceleration"
    return "yaw"


_HANDLERS: dict[str, Callable[[Ground, object, float, int], list[Out]]] = {
    "SET_ATTITUDE_TARGET": Ground._set_attitude_target,
    "SET_POSITION_TARGET_LOCAL_NED": Ground._position_target,
    "SET_POSITION_TARGET_GLOBAL_INT": Ground._position_target,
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
