"""The `fcu` process: one control step per sensor set from the plant, and the ground links (docs/spec/wire.md)."""

from __future__ import annotations

import argparse
import gc
import json
import math
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from fcu import controller as ctl
from fcu import kernels, scenarios
from fcu.ground import reports, signing
from fcu.ground.contract import API_PORT, API_REMOTE, GCS_PORT, Out
from fcu.ground.core import Ground
from fcu.ground.streams import Telemetry
from fcu.params import gains_from_params
from fcu.process import options
from fcu.process.ground_side import GroundSide
from fcu.process.options import build_parser
from fcu.process.tlog import TlogWriter
from fcu.record import ControlLogger
from plant.hil import contract as hil
from plant.hil import messages as hilmsg
from plant.hil.contract import M
from plant.hil.messages import Message
from plant.model import default_model
from plant.runtime import recording
from plant.runtime.link import Address, Link, PortInUse
from plant.runtime.pacing import SPIN_S, RateWatch, Stop
from plant.runtime.watchdog import PeerWatch, Step, classify

TLOG_ONCE_S = 0.002              # wall: a frame repeated within this is the same message sent to another peer
GROUND_POLL_S = 0.005            # wall: how often the ground links are drained while the HIL link is busy
AIRBORNE_M = 0.05                # m above landing-gear height: in flight (a disarm needs PX4's force)


@dataclass
class HilStats:
    """Lockstep counters of the fcu's side."""

    steps: int = 0               # control steps run
    repeats: int = 0             # a repeated time_usec answered from the stored answer
    stale: int = 0               # sensor frames for an earlier step
    rejected: int = 0            # frames from another address or inconsistent sets
    resets: int = 0              # controller resets (a restarted plant)
    vehicle_resets: int = 0      # vehicle resets asked from the ground (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)
    stalls: int = 0


class FcuProcess:
    """The shell: HIL link to the plant, two ground links, the control core and the ground contract."""

    def __init__(self, args: argparse.Namespace) -> None:
        n = args.instance
        self.args = args
        self.sysid = hil.system_id(n)
        self.model = default_model()
        self.plant_addr = options.address(args.plant) if args.plant else ("127.0.0.1", hil.HIL_PORT + n)
        self.ground = Ground(sysid=self.sysid, n_links=self.model.n_links, armed=not args.on_ground,
                             start_armed=not args.on_ground)
        self.scenario: scenarios.FlightScenario | None = None
        try:
            key = signing.key_of(args.signing_key, args.signing_passphrase)
        except ValueError as exc:
            raise SystemExit(f"fcu: {exc}") from None
        if args.params:
            try:
                self.ground.params.load(args.params)
            except (OSError, ValueError) as exc:
                raise SystemExit(f"fcu: --params: {exc}") from None
        self._set_scenario(args)
        self.controller = ctl.Controller(gains_from_params(self.ground.params.controller_values()))
        self._gains_version = self.ground.params.version
        links = []
        try:                             # the fixed ports first: the HIL client's free port cannot take one of them
            gp = GCS_PORT + n if args.gcs_port is None else args.gcs_port
            ap = API_PORT + n if args.api_port is None else args.api_port
            ar = API_REMOTE + n if args.api_remote is None else args.api_remote
            g = Link((args.bind, gp), self.sysid, hil.COMP_FCU, "fcu ground-tool port")
            links.append(g)
            a = Link((args.bind, ap), self.sysid, hil.COMP_FCU, "fcu API port")
            links.append(a)
            self.hil = Link((args.bind, 0), self.sysid, hil.COMP_FCU, "fcu HIL client", lean=True)
        except PortInUse:
            for lk in links:
                lk.close()
            raise
        self.gs = GroundSide(self.ground, [(g, ("127.0.0.1", args.gcs_remote) if args.gcs_remote else None, "ground"),
                                           (a, ("127.0.0.1", ar) if ar else None, "api")], self.log)
        self.glinks = self.gs.links
        self.signed = key is not None
        for i, gl in enumerate(self.glinks):
            if key is not None:
                signing.enable(gl.link.mav, key, link_id=i)
        self.stats = HilStats()
        self.stop = Stop()
        # one record per message: a stream frame sent on both ground links (or to several peers) is written once
        self.tlog = TlogWriter(args.tlog, once_s=TLOG_ONCE_S) if args.tlog else None
        if self.tlog is not None:
            for lk in (self.hil, g, a):
                lk.tap = self.tlog.write
        self.rr = recording.recorder_from_args(args)         # after Stop: its SIGTERM/SIGINT handlers stay
        self.ctl_log = self.rr.attach(ControlLogger, self.model.n_links) if self.rr else None
        self.paired: Address | None = None
        self.watch = PeerWatch(args.stall_ms * 1e-3)
        self._wrong_peer_said = False
        self.frames = hilmsg.StepFrames()
        self.last_t: int | None = None
        self.last_answer = b""
        self.load = 0.0
        self.t_us = 0
        self._n_links = self.model.n_links
        self._airborne_z = self.model.gear_h + AIRBORNE_M   # base above this: in flight (a disarm needs force)
        self.fallbacks: list[dict[str, object]] = []   # every NN switch-off: sim time, reason code and text
        self._limited: ctl.Target | None = None              # the target whose tilt was last limited (said once)
        self.rate = RateWatch(args.speed)                    # simulated time against the wall: said when behind
        self.rate_events: list[dict[str, object]] = []

    def _set_scenario(self, args: argparse.Namespace) -> None:
        """--scenario / --controller: their parameters set at start-up (after --params); a scripted scenario refuses
        the ground commands that change state."""
        self.scenario, overrides = options.scenario_params(args)
        for k, v in overrides.items():
            self.ground.params.set(k, v)
        self.ground.scenario_running = self.scenario is not None

    def log(self, text: str) -> None:
        print(f"fcu: {text}", flush=True)

    @property
    def stalled(self) -> bool:
        """The paired plant has been silent for the stall timeout."""
        return self.watch.stalled

    @property
    def contract_errors(self) -> dict[str, int]:
        """Exceptions raised answering the ground or streaming, by kind (`GroundSide.contract_error`)."""
        return self.gs.contract_errors

    def _announce(self, text: str, severity: int, now: float) -> None:
        """A STATUSTEXT on every ground link and an immediate heartbeat (its system_status may have changed)."""
        self.gs.say(text, severity, now)
        self.heartbeat(now)

    # -- HIL --

    def _on_hil(self, frames: list, addr: Address, now: float) -> None:
        ours = [m for m in frames if m.get_srcSystem() == self.sysid and m.get_srcComponent() == hil.COMP_PLANT]
        if len(ours) != len(frames):
            self.stats.rejected += len(frames) - len(ours)
            if not self._wrong_peer_said:
                self._wrong_peer_said = True
                m = next(m for m in frames if m not in ours)
                self.log(f"HIL frames from system {m.get_srcSystem()} component {m.get_srcComponent()} at udp "
                         f"{addr[0]}:{addr[1]} refused: the plant is system {self.sysid} component "
                         f"{hil.COMP_PLANT} (same --instance on both)")
        if not ours:
            return
        if self.paired is None or (self.stalled and addr != self.paired):
            self.paired = addr
            self.ground.hil_up = True
            self.log(f"paired with plant at udp {addr[0]}:{addr[1]}")
        elif addr != self.paired:
            self.stats.rejected += len(ours)
            return
        silence = now - self.watch.last_heard
        stall_s = self.watch.heard(now)
        if stall_s is not None:
            self.ground.hil_lost = False
            self._announce(f"plant back after {stall_s:.2f} s", mavlink2.MAV_SEVERITY_NOTICE, now)
        steps, dropped = self.frames.add(ours)
        self.stats.rejected += dropped
        for t, sensor, state, arm in steps:
            self._on_step(t, sensor, state, arm, now, silence)

    def _on_step(self, t: int, sensor: Message, state: Message, arm: Message, now: float, silence: float) -> None:
        """The complete sensor set of step t (HIL_SENSOR, HIL_STATE_QUATERNION, DEBUG_FLOAT_ARRAY "ARM")."""
        st = self.stats
        kind = classify(t, self.last_t, silence, self.watch.stall_s)
        if kind is Step.REPEAT:
            st.repeats += 1
            self.hil.send(self.last_answer, self.paired)
            return
        if kind is Step.STALE:
            st.stale += 1
            return
        if kind is Step.RESTART:
            st.resets += 1
            self.controller.reset()
            self.ground.restart_streams()
            self._announce(f"new plant, time {(self.last_t or 0) * 1e-6:.2f}->{t * 1e-6:.2f} s: controller reset",
                           mavlink2.MAV_SEVERITY_NOTICE, now)
        try:
            meas = hilmsg.decode_measurement(sensor, state, arm, self._n_links)
        except ValueError:
            st.rejected += 1
            return
        self.step(meas)

    def step(self, meas: hil.Measurement) -> None:
        """One control step for meas (the control core, unchanged), the answer, then the streams."""
        g = self.ground
        if g.reset_pending:
            self._reset(meas)
            return
        if g.params.version != self._gains_version:
            self.controller.gains = gains_from_params(g.params.controller_values())
            self._gains_version = g.params.version
        target = self.scenario.target(meas.time_us) if self.scenario is not None else g.target()
        c0 = time.perf_counter()
        # the control core on the wire's numbers, and the answer's controls (zeros unless armed), in one call
        out, diag, controls, core = self.controller.wire_step(meas, target, g.armed)
        self.load = (time.perf_counter() - c0) / ctl.DT
        self.last_answer = hilmsg.encode_controls_msg(self.hil.mav, meas.time_us, controls, g.armed)
        self.last_t = meas.time_us
        self.t_us = meas.time_us
        self.hil.send(self.last_answer, self.paired)
        self.stats.steps += 1
        # the answer is out: what follows overlaps with the plant's step, off the lockstep's critical path
        try:
            self._after_step(meas, target, out, diag, core)
        except Exception as exc:                         # telemetry must never take the vehicle down
            self.gs.contract_error("streaming telemetry", exc, time.monotonic())

    def _after_step(self, meas: hil.Measurement, target: ctl.Target, out: ctl.Output, diag: ctl.Diag,
                    core: np.ndarray) -> None:
        """The step's events (NN switch-off, tilt limit, motor cut), its recording and its stream frames."""
        g = self.ground
        now = time.monotonic()
        if (behind := self.rate.step(now, meas.time_us * 1e-6)) is not None:
            self._on_rate(meas.time_us, behind, now)
        g.in_flight = bool(core[M.P_W + 2] > self._airborne_z)
        omega_c, tau_c = (out.omega_c, out.tau_c) if g.armed else (np.zeros(4), np.zeros(self._n_links))
        if diag.fallback_tripped:
            self._on_fallback(meas.time_us, diag.fallback_reason, diag.fallback_text)
        limited = diag.tilt_limited
        if limited and target is not self._limited:
            self._on_tilt_limited(target)
        self._limited = target if limited else None
        if diag.cut_tripped:
            self._on_cut(meas.time_us, diag)
        if self.ctl_log is not None:
            self.ctl_log.log_step(meas.time_us, diag.euler_c, diag.Omega_c, target.q, tau_c, omega_c,
                                  diag.nn_delta, diag.sigma1, diag.sigma2, self.load)
        tel = Telemetry(meas.time_us, meas, core[:4], omega_c, tau_c, diag.nn_delta, self.load,
                        diag.euler_target if limited else None, diag.cut, bool(diag.nn_active))
        msgs = g.streams(tel)
        if diag.cut_tripped and not any(m.get_msgId() == mavlink2.MAVLINK_MSG_ID_ATTITUDE for m in msgs):
            # the attitude the failure detector judged, beside its text: the tilt the telemetry shows is the cut's
            msgs = msgs + reports.message(mavlink2.MAVLINK_MSG_ID_ATTITUDE, tel, g)
        if msgs:
            self.gs.stream(msgs, time.monotonic())

    def _on_rate(self, t_us: int, text: str, now: float) -> None:
        """Simulated time fell behind the requested speed, or is back: said here and on every ground link."""
        self.rate_events.append({"t_s": t_us * 1e-6, "text": text})
        self.log(f"t={t_us * 1e-6:.1f} s: {text}")  # the console first: a tool that hears the text finds the line
        self._announce(text, mavlink2.MAV_SEVERITY_WARNING if self.rate.slow else mavlink2.MAV_SEVERITY_NOTICE, now)
        if self.ground.events and self.ground.events[-1] == text:
            self.ground.events.pop()             # logged here, with the time, not again by the ground poll

    def _on_tilt_limited(self, target: ctl.Target) -> None:
        """The safety envelope flies this target at SAF_TILT_MAX: said once per target."""
        e = target.euler
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(e[0]) * math.cos(e[1])))))
        lim = self.ground.params.values["SAF_TILT_MAX"]
        self._announce(f"target tilt {tilt:.0f} deg flown at {lim:.0f} (SAF_TILT_MAX)", mavlink2.MAV_SEVERITY_WARNING,
                       time.monotonic())

    def _reset(self, meas: hil.Measurement) -> None:
        """A vehicle reset (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN): controller and ground side to their start state;
        this step's answer asks the plant for its own (flags bit 1) and carries no command. Time runs on."""
        g = self.ground
        self.controller.reset()
        g.reset_to_start()
        self._limited = None
        controls = hil.controls(np.zeros(4), np.zeros(self._n_links), False, armed=False)
        self.last_answer = hilmsg.encode_controls_msg(self.hil.mav, meas.time_us, controls, False, reset=True)
        self.last_t = self.t_us = meas.time_us
        self.hil.send(self.last_answer, self.paired)
        self.stats.steps += 1
        self.stats.vehicle_resets += 1
        self._announce(f"reset at t={meas.time_us * 1e-6:.2f} s: start state", mavlink2.MAV_SEVERITY_NOTICE,
                       time.monotonic())

    def _on_cut(self, t_us: int, diag: ctl.Diag) -> None:
        """The failure detector cut the motors: disarmed, FLIGHT_TERMINATION, said (CRITICAL) on every link."""
        g = self.ground
        v = g.params.values
        if diag.cut_tripped == kernels.CUT_TILT:
            text = (f"Failsafe: tilt {math.degrees(diag.tilt):.0f}>{v['SAF_FAIL_TILT']:.0f} deg for "
                    f"{v['SAF_FAIL_T']:g} s, motors cut")
        else:
            text = (f"Crash: tilt error {math.degrees(diag.tilt_error):.0f}>{v['SAF_CRASH_ERR']:.0f} deg "
                    f"{v['SAF_CRASH_T']:g} s, motors cut")
        g.terminate()
        self._announce(text, mavlink2.MAV_SEVERITY_CRITICAL, time.monotonic())
        self.log(f"t={t_us * 1e-6:.3f} s: {text} (CRITICAL)")

    def _on_fallback(self, t_us: int, reason: int, text: str) -> None:
        """The control core switched the NN off on this step (latched): say so on every ground link and here.

        Non-finite NN output is CRITICAL; a supervisor trip (sigma growing, weights at bound, attitude error) a
        WARNING: the baseline sliding-mode law flies on either way.
        """
        critical = reason == kernels.FB_NONFINITE
        sev = mavlink2.MAV_SEVERITY_CRITICAL if critical else mavlink2.MAV_SEVERITY_WARNING
        self.fallbacks.append({"t_s": t_us * 1e-6, "reason": reason, "text": text})
        self._announce(text, sev, time.monotonic())
        if self.ground.events and self.ground.events[-1] == text:
            self.ground.events.pop()             # logged here, with the time, not again by the ground poll
        self.log(f"t={t_us * 1e-6:.3f} s: {text} ({'CRITICAL' if critical else 'WARNING'})")

    def _on_plant_lost(self, now: float, silence: float) -> None:
        """The plant went silent: say so (CRITICAL, heartbeat CRITICAL), command safe outputs, level hold.

        Safe outputs: rotors at hover speed, no joint torque, reported at once in ACTUATOR_OUTPUT_STATUS. The
        answer stored for the last step stays (a plant that comes back re-sends that step and must get the same
        answer: determinism); a new plant resets the controller (classify: RESTART).
        """
        self.stats.stalls += 1
        g = self.ground
        g.hil_lost = True
        g.level_hold()
        safe = [self.model.omega_hover] * 4 + [0.0] * self.model.n_links
        status = mavlink2.MAVLink_actuator_output_status_message(self.t_us, len(safe),
                                                                 safe + [0.0] * (32 - len(safe)))
        self.gs.send_all([Out(status, "all")], now)
        self._announce(f"plant lost ({silence:.2f} s silent): safe outputs", mavlink2.MAV_SEVERITY_CRITICAL, now)

    def heartbeat(self, now: float) -> None:
        """The 1 Hz HEARTBEAT on every ground link, and to the plant's port until paired (how the plant pairs)."""
        hb = self.gs.heartbeat(now)
        if hb is not None and (self.paired is None or self.stalled):
            self.hil.send(hilmsg.pack(self.hil.mav, hb), self.plant_addr)

    def status(self) -> str:
        st, c = self.stats, self.ground.counters
        return (f"t={self.t_us * 1e-6:.2f} s  steps={st.steps}  repeats={st.repeats}  stale={st.stale}  "
                f"rejected={st.rejected + self.hil.counters.bad_frames}  mode={self.ground.main_mode}  "
                f"armed={int(self.ground.armed)}  refused cmd/target/param={c.refused_commands}/"
                f"{c.refused_targets}/{c.refused_params + c.unknown_params}  other_system={c.other_system}  "
                f"load={self.load:.2f}  nn_fallbacks={len(self.fallbacks)}  "
                f"bad ground frames={sum(gl.link.counters.bad_frames for gl in self.glinks)}"
                + ("  STALLED" if self.stalled else ""))

    def run(self) -> int:
        a = [gl.link.address for gl in self.glinks]
        self.log(f"system {self.sysid}: ground tools on udp {a[0][0]}:{a[0][1]}, API on udp {a[1][0]}:{a[1][1]}; "
                 f"plant at udp {self.plant_addr[0]}:{self.plant_addr[1]}")
        status_s = self.args.status_s
        t0 = time.monotonic()
        next_hb = t0
        next_poll = t0
        next_status = t0 + status_s if status_s > 0 else math.inf
        spin = 0.0
        ctl.warm()                      # compiled before pairing: a first step that compiles would look a stall
        gc.collect()
        gc.freeze()                     # what start-up built is never scanned again: a full collection of the
                                        # ~150k objects of numba, numpy and pymavlink would stall a step ~40 ms
        outbox = self.gs.outbox
        while not self.stop.requested:
            busy = outbox.pending
            # with stream frames to pack, only poll the HIL socket: they are packed one message per empty poll
            frames, addr = self.hil.recv(0.0) if busy else self.hil.recv(0.01, spin)
            now = time.monotonic()
            if addr is not None:
                spin = SPIN_S if now - self.watch.last_heard < 0.001 else 0.0
                self._on_hil(frames, addr, now)
            elif busy:
                outbox.work()
            elif self.paired is not None and (silence := self.watch.check(now)) is not None:
                self._on_plant_lost(now, silence)
            if now >= next_poll:
                self.ground.bad_packets = self.hil.counters.bad_frames + self.gs.bad_frames()
                self.gs.poll(now, self.t_us)
                next_poll = now + GROUND_POLL_S
            if now >= next_hb:
                self.heartbeat(now)
                next_hb += 1.0
                if next_hb < now:
                    next_hb = now + 1.0
            if now >= next_status:
                self.log(self.status())
                next_status = now + status_s
        return self.finish(time.monotonic() - t0)

    def finish(self, wall: float) -> int:
        self.gs.outbox.drain()                           # queued stream frames go out before the counts are taken
        summary = {"process": "fcu", "system": self.sysid, "sim_time_s": self.t_us * 1e-6, "wall_s": wall,
                   **asdict(self.stats), "bad_frames": self.hil.counters.bad_frames,
                   "ground": asdict(self.ground.counters), "hil_link": asdict(self.hil.counters),
                   "signed": self.signed, "nn_fallbacks": len(self.fallbacks), "nn_fallback_events": self.fallbacks,
                   "rate_events": self.rate_events,
                   "contract_errors": self.contract_errors,
                   "scenario": None if self.scenario is None else {**self.scenario.scenario.meta(),
                                                                    "source": self.scenario.scenario.source},
                   "ground_links": {gl.name: {**asdict(gl.link.counters),
                                              "signing": asdict(signing.counters(gl.link.mav))}
                                    for gl in self.glinks}}
        self.log("summary: " + self.status() + f"  wall={wall:.2f} s")
        if self.args.summary:
            with open(self.args.summary, "w") as f:
                json.dump(summary, f, indent=1)
        for lk in [self.hil] + [gl.link for gl in self.glinks]:
            lk.close()
        if self.tlog is not None:
            self.tlog.close()
        if self.rr is not None:
            self.rr.close()
        return 0


def main(argv: list[str] | None = None) -> int:
    """The fcu shell (`python -m fcu.process` sets up the runtime first)."""
    args = build_parser().parse_args(argv)
    try:
        proc = FcuProcess(args)
    except PortInUse as exc:
        print(f"fcu: {exc}", file=sys.stderr)
        return 2
    return proc.run()

