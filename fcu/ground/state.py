"""The vehicle's ground-side state and the only code that changes it: arm state, mode, targets, what was said.

`VehicleState` owns every field: the commands (`fcu.ground.commands`) and the message handlers
(`fcu.ground.core`) change it through its methods, the streams (`fcu.ground.reports`) only read it. The link
status (`hil_up`, `hil_lost`, `in_flight`, `bad_packets`) is the process shell's to set.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import (
    CONTACT_TOL_M,
    MAIN_STABILIZED,
    PREARM_CONTACT,
    PREARM_JOINT,
    PREARM_NO_ATTITUDE,
    PREARM_NO_PLANT,
    PREARM_TILT,
    STATUSTEXT_REPEAT_S,
    Out,
    custom_mode,
    tilt_of,
)
from fcu.ground.params import ParamStore
from fcu.ground.streams import StreamScheduler
from plant import contact
from plant.frames import euler_from_quat, quat_from_euler
from plant.hil import contract as hil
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
class VehicleState:
    """The ground side's state: arm state and mode, the targets in force, the link status, the texts said."""

    sysid: int = 1
    n_links: int = 2
    armed: bool = True
    main_mode: int = MAIN_STABILIZED
    sub_mode: int = 0
    scenario_running: bool = False
    params: ParamStore = field(default_factory=ParamStore)
    vehicle: Model = field(default_factory=default_model)   # the nominal geometry the pre-arm contact check uses
    counters: Counters = field(default_factory=Counters)
    q_target_ned: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    thrust: float | None = None
    q_joint: np.ndarray = field(default_factory=lambda: np.zeros(2))
    gripper: bool = False
    last_setpoint: float = -math.inf       # wall time of the last accepted SET_ATTITUDE_TARGET
    last_other: tuple[str, float] | None = None   # the last setpoint of a kind it does not fly: kind, wall time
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

    def custom_mode(self) -> int:
        return custom_mode(self.main_mode, self.sub_mode)

    # -- what is said --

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

    # -- checks --

    def setpoint_fresh(self, now: float) -> bool:
        return now - self.last_setpoint <= self.params.values["COM_OF_LOSS_T"]

    def offboard_refusal(self, now: float) -> str:
        """Why OFFBOARD is refused (no fresh attitude setpoint): what was received last, and when (<= 50 chars)."""
        other = self.last_other
        if other is not None and other[1] > self.last_setpoint:
            return f"OFFBOARD refused: {other[0]} setpoint {now - other[1]:.1f} s ago"
        if not math.isfinite(self.last_setpoint):
            return "OFFBOARD refused: no attitude setpoint yet"
        return f"OFFBOARD refused: attitude setpoint {now - self.last_setpoint:.1f} s old"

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

    # -- changes --

    def set_mode(self, main: int, sub: int) -> None:
        self.main_mode, self.sub_mode = main, sub

    def arm(self) -> None:
        """Armed (a termination by the safety envelope ends with it)."""
        self.armed = True
        self.terminated = False

    def disarm(self) -> None:
        self.armed = False

    def terminate(self) -> None:
        """The safety envelope cut the motors: disarmed, FLIGHT_TERMINATION until re-armed."""
        self.armed = False
        self.terminated = True

    def set_attitude_target(self, q_ned: np.ndarray | None, thrust: float | None, now: float) -> None:
        """An accepted SET_ATTITUDE_TARGET at wall time now (q_ned None: the attitude target stays)."""
        if q_ned is not None:
            self.q_target_ned = q_ned
        self.thrust = thrust
        self.last_setpoint = now

    def note_other_setpoint(self, kind: str, now: float) -> None:
        """A setpoint of a kind it does not fly (position, velocity, ...) arrived at wall time now."""
        self.last_other = (kind, now)

    def set_joint_targets(self, q: np.ndarray) -> None:
        self.q_joint = q

    def set_gripper(self, grab: bool) -> None:
        self.gripper = grab

    def request_reset(self) -> None:
        """A vehicle reset accepted: the shell resets on the next step."""
        self.reset_pending = True

    def level_hold(self) -> None:
        """STABILIZED, level attitude at the present yaw target, altitude hold.

        (The 3-2-1 Euler <-> quaternion formulas are the same in any frame pair, so they apply to NED/FRD too.)
        """
        yaw = euler_from_quat(self.q_target_ned)[2]
        self.q_target_ned = quat_from_euler(0.0, 0.0, float(yaw))
        self.thrust = None
        self.main_mode, self.sub_mode = MAIN_STABILIZED, 0

    def reset_to_start(self) -> None:
        """The ground side of a vehicle reset: modes, targets, arm state as at start-up (parameters stay)."""
        self.armed = self.start_armed
        self.main_mode, self.sub_mode = MAIN_STABILIZED, 0
        self.q_target_ned = np.array([1.0, 0.0, 0.0, 0.0])
        self.thrust = None
        self.q_joint = np.zeros(2)
        self.gripper = False
        self.last_setpoint = -math.inf
        self.last_other = None
        self.terminated = False
        self.reset_pending = False

