"""The `plant` process: serves the simulated vehicle to one fcu over the lockstep HIL protocol (docs/spec/wire.md)."""

from __future__ import annotations

import argparse
import gc
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from plant import dynamics, scenarios
from plant.hil import contract as hil
from plant.hil import messages as hilmsg
from plant.payload import UNCERTAINTIES, Payload, PayloadSchedule
from plant.realism.options import GROUND_TOOL_SCENARIO, add_realism_flags, describe_realism, realism_from_args
from plant.runtime import args as argtypes
from plant.runtime import recording
from plant.runtime.link import Address, Link, PortInUse
from plant.runtime.pacing import SPIN_S, Stop
from plant.sim import lockstep
from plant.sim.lockstep import ST_SPEED_MAX, PlantCore
from plant.sim.record import TruthLogger

WARM_STEPS = 400                # steps/s "steady" is counted after these (the fcu compiles on its first steps)


@dataclass
class LinkStats:
    """Lockstep counters of the plant's side."""

    resends: int = 0
    stale: int = 0            # answers for an earlier step (late duplicates)
    rejected: int = 0         # frames from an unpaired address, or answers for a future step, or bad bytes
    stalls: int = 0
    pairings: int = 0


@dataclass
class Pacing:
    """How closely simulated time followed wall time at a finite --speed (each step's start against its due time)."""

    max_late_ms: float = 0.0      # the latest a step started after its wall-clock due time
    late_10ms: int = 0            # steps that started more than 10 ms late
    rebased: int = 0              # falls behind of more than 0.25 s (a stall): paced from there on


def build_parser() -> argparse.ArgumentParser:
    """The `plant` command line."""
    p = argtypes.Parser(prog="plant", description="quadarm plant: the simulated quadrotor + 2-DOF arm, "
                                "served over UDP MAVLink 2 in lockstep with one fcu.")
    p.add_argument("--instance", type=argtypes.instance, default=0,
                   help="PX4-style instance N: port 4560+N, system id 1+N")
    p.add_argument("--port", type=argtypes.port, default=None, help="UDP port to bind (default 4560 + instance)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default loopback)")
    p.add_argument("--speed", type=argtypes.parse_speed, default=1.0,
                   help="1 (real time, default), N (N x real time), max")
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="the plant half (vehicle, initial state, Delta, payload) of a shipped scenario (1..7, "
                   "payload, demo, free, ...) or of a scenario file (default: free, a gripper grasp picks up 0.3 kg)")
    p.add_argument("--sample", type=argtypes.sample, default=None, metavar="K",
                   help="fly draw K of the scenario file's distributions (default: the nominal flight)")
    p.add_argument("--uncertainty", choices=sorted(UNCERTAINTIES), default=None,
                   help="additive moment uncertainty (thesis Eq. 4.4)")
    p.add_argument("--payload-mass", type=float, default=None,
                   help="mass (kg) of the scenario's payload (default 0.3)")
    p.add_argument("--on-ground", action="store_true", help="start disarmed on the ground instead of at 10 m")
    p.add_argument("--duration", type=argtypes.positive_seconds, default=None,
                   help="stop after this much simulated time (s)")
    p.add_argument("--trajectory", default=None, help="record the full-rate trajectory to this .npy file")
    p.add_argument("--summary", default=None, help="write the exit summary as JSON to this file")
    p.add_argument("--resend-ms", type=argtypes.positive_ms, default=50.0, help="resend timeout, wall ms (default 50)")
    p.add_argument("--stall-ms", type=argtypes.positive_ms, default=500.0, help="stall timeout, wall ms (default 500)")
    p.add_argument("--status-s", type=argtypes.period_seconds, default=5.0,
                   help="status line period, wall s (0: never)")
    add_realism_flags(p)
    recording.add_flags(p)
    argtypes.add_version(p)
    return p


def _scenario(args: argparse.Namespace) -> tuple[scenarios.PlantScenario, float | None]:
    """The plant scenario from --scenario (default "free") and the scenario flags; and the run's duration."""
    try:
        sc = scenarios.load(args.scenario or "free", args.sample)
    except ValueError as exc:                       # a ScenarioError: one line naming the file and the key
        raise SystemExit(f"plant: --scenario: {exc}") from None
    delta, payload = sc.delta, sc.payload
    if args.uncertainty is not None:
        delta = None if args.uncertainty == "none" else UNCERTAINTIES[args.uncertainty]
    if args.payload_mass is not None:
        try:
            p = Payload(args.payload_mass)
        except ValueError as exc:
            raise SystemExit(f"plant: --payload-mass: {exc}") from None
        payload = PayloadSchedule(p, payload.intervals if payload is not None else ())
    if delta is not sc.delta or payload is not sc.payload:
        changed = [f for f, v in (("--uncertainty", args.uncertainty), ("--payload-mass", args.payload_mass))
                   if v is not None]
        sc = replace(sc, name=sc.name + "+flags", delta=delta, payload=payload, _inertia={},
                     file={**sc.file, "changed_by": changed})
    return sc, args.duration


class PlantProcess:
    """The shell: pairs with one fcu, sends each step's datagram, waits for its answer, integrates."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.sysid = hil.system_id(args.instance)
        port = hil.HIL_PORT + args.instance if args.port is None else args.port
        sc, self.duration = _scenario(args)
        model = sc.model()
        self.realism = realism_from_args(args, args.scenario or GROUND_TOOL_SCENARIO)
        self.core = PlantCore(model, sc.initial_state(model, on_ground=args.on_ground), sc, realism=self.realism,
                              seed=args.seed)
        self.link = Link((args.bind, port), self.sysid, hil.COMP_PLANT, "plant HIL port", lean=True)
        self.stats = LinkStats()
        self.pacing = Pacing()
        self.peer: Address | None = None
        self.peer_sys: int | None = None
        self.last_heard = 0.0
        self.stalled = False
        self.writer = None
        if args.trajectory:
            from plant.sim.trajectory import TrajectoryWriter
            self.writer = TrajectoryWriter(args.trajectory, model.n_links)
        self.stop = Stop()
        self.t_warm: float | None = None
        self.exit_code = 0                  # 3: the physics diverged (reported, not a traceback)
        self.reset_asked = False            # the last answer asked for the start state (a vehicle reset)
        self._unrecorded: tuple | None = None   # (t_us, x_k, controls, holding, wind, rates) not yet written
        self.t_start = time.monotonic()    # wall: the run's start (never moved: the figures are true wall time)
        self.sim_start_us = 0              # simulated time at that start (rtf = simulated / wall since then)
        self.rr = recording.recorder_from_args(args)         # after Stop: its SIGTERM/SIGINT handlers stay
        self.truth = self.rr.attach(TruthLogger, model, realism=self.realism.enabled) if self.rr else None

    def log(self, text: str) -> None:
        print(f"plant: {text}", flush=True)

    def _pair(self, frames: list, addr: Address, now: float) -> bool:
        """Pair with an fcu whose HEARTBEAT (component 1) is among frames; True if paired now."""
        for m in frames:
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == hil.COMP_FCU:
                if m.get_srcSystem() != self.sysid:
                    self.log(f"heartbeat of fcu system {m.get_srcSystem()} at udp {addr[0]}:{addr[1]} ignored: "
                             f"this plant is system {self.sysid} (same --instance on both)")
                    continue
                again = self.stats.pairings > 0
                self.peer, self.peer_sys, self.last_heard = addr, m.get_srcSystem(), now
                self.stats.pairings += 1
                self.stalled = False
                self.log(("paired with a new fcu" if again else "paired with fcu") + f" system {self.peer_sys} at "
                         f"udp {addr[0]}:{addr[1]}" + (f", going on at t={self.core.t_us * 1e-6:.4f} s"
                                                       if again else ""))
                return True
        return False

    def wait_for_fcu(self) -> bool:
        """Block until an fcu's heartbeat arrives (or a stop is asked)."""
        a = self.link.address
        self.log(describe_realism(self.realism, self.core.seed))
        self.log(f"listening on udp {a[0]}:{a[1]} (system {self.sysid}), waiting for an fcu")
        while not self.stop.requested:
            frames, addr = self.link.recv(0.1)
            if addr is not None and self._pair(frames, addr, time.monotonic()):
                return True
        return False

    def exchange(self, data: bytes, t_us: int, while_waiting: Callable[[], None] | None = None
                 ) -> np.ndarray | None:
        """Send step t_us's datagram until its answer comes; the answer's controls, or None on stop.

        while_waiting: called once right after the first send, while the fcu computes (the recording of the
        previous step goes there: off the lockstep's critical path).
        """
        link = self.link
        resend = self.args.resend_ms * 1e-3
        link.send(data, self.peer)
        if while_waiting is not None:
            while_waiting()
        sent = time.monotonic()
        while True:
            now = time.monotonic()
            wait = sent + resend - now
            if wait <= 0.0:
                if self.stop.requested:
                    return None
                self._resend(data, t_us, now)
                sent = now
                continue
            frames, addr = link.recv(wait, SPIN_S)
            if addr is None:
                continue
            if addr != self.peer:
                if self.stalled and self._pair(frames, addr, now):
                    link.send(data, self.peer)
                    sent = now
                else:
                    self.stats.rejected += len(frames) or 1
                continue
            controls = self._answer(frames, t_us, now)
            if controls is not None:
                return controls

    def _resend(self, data: bytes, t_us: int, now: float) -> None:
        """No answer within the resend timeout: say so once the fcu has been silent for the stall timeout, resend."""
        if not self.stalled and now - self.last_heard > self.args.stall_ms * 1e-3:
            self.stalled = True
            self.stats.stalls += 1
            self.log(f"fcu silent for {now - self.last_heard:.2f} s: stalled at t={t_us * 1e-6:.4f} s, "
                     "holding the clock")
            self.log(self.status(now - self.t_start))
        self.link.send(data, self.peer)
        self.stats.resends += 1

    def _answer(self, frames: list, t_us: int, now: float) -> np.ndarray | None:
        """The controls of the paired fcu's answer to step t_us among frames (None: not there); counts the rest."""
        st = self.stats
        ours = [m for m in frames if m.get_srcSystem() == self.peer_sys and m.get_srcComponent() == hil.COMP_FCU]
        if len(ours) != len(frames):
            st.rejected += len(frames) - len(ours)
        if not ours:
            return None
        if self.stalled:
            self.stalled = False
            self.log(f"fcu answering again after {now - self.last_heard:.2f} s")
            self.log(self.status(now - self.t_start))
        self.last_heard = now
        for m in ours:
            if m.get_type() != "HIL_ACTUATOR_CONTROLS":
                continue
            tu, controls, _armed = hilmsg.decode_controls_msg(m)
            if tu == t_us:
                if controls.shape != (hil.N_CONTROLS,) or not math.isfinite(sum(controls.tolist())):   # NaN, inf
                    st.rejected += 1
                    continue
                self.reset_asked = hilmsg.wants_reset(m)
                return controls
            if tu < t_us:
                st.stale += 1
            else:
                st.rejected += 1
        return None

    def status(self, wall: float) -> str:
        c, st = self.core.counters, self.stats
        t = self.core.t_us * 1e-6
        rtf = (self.core.t_us - self.sim_start_us) * 1e-6 / wall if wall > 0 else 0.0
        return (f"t={t:.2f} s  rtf={rtf:.2f}  steps={c.steps}  resends={st.resends}  stale={st.stale}  "
                f"rejected={st.rejected + self.link.counters.bad_frames}  sat rotor/joint={c.sat_rotor}/"
                f"{c.sat_joint}  vel_sat={c.vel_saturated}" + self._realism_status()
                + ("  STALLED" if self.stalled else ""))

    def _realism_status(self) -> str:
        """The status line's realism part: the wind now (realism on) and the fastest the vehicle went."""
        w = self.core.wind_ned
        vmax = f"  vmax={self.core.stats[ST_SPEED_MAX]:.1f} m/s"
        return (f"  wind={math.sqrt(float(w @ w)):.1f} m/s" if self.realism.enabled else "") + vmax

    def run(self) -> int:
        """The lockstep loop until the duration is reached or a stop is asked; prints the summary."""
        core = self.core
        speed = self.args.speed
        status_s = self.args.status_s
        end_us = None if self.duration is None else int(round(self.duration * 1e6))
        lockstep.warm()                 # compiled before pairing: a first step that compiles would look a stall
        gc.collect()
        gc.freeze()                     # what start-up built is never scanned again: a full collection of the
                                        # ~150k objects of numba, numpy and pymavlink would stall a step ~40 ms
        if not self.wait_for_fcu():
            return self.finish(0.0)
        t0 = self.t_start = time.monotonic()
        base_us = self.sim_start_us = core.t_us
        pace_t0, pace_us = t0, base_us  # the pacing origin: moved after a stall (the clock does not race to catch up)
        next_status = t0 + status_s if status_s > 0 else float("inf")
        while not self.stop.requested and (end_us is None or core.t_us < end_us):
            t_us = core.t_us
            if speed != float("inf"):
                due = pace_t0 + (t_us - pace_us) * 1e-6 / speed
                lag = due - time.monotonic()
                if lag > 0:
                    time.sleep(lag)
                    lag = due - time.monotonic()
                pc = self.pacing
                pc.max_late_ms = max(pc.max_late_ms, -lag * 1e3)   # how far behind wall time the step starts
                pc.late_10ms += lag < -0.010
                if lag < -0.25:                                 # fell behind (a stall): pace from here on
                    pace_t0, pace_us = time.monotonic(), t_us
                    pc.rebased += 1
            meas = core.measurement()
            controls = self.exchange(hilmsg.encode_measurement(self.link.mav, meas), t_us, self._record)
            if controls is None:
                break
            if self.reset_asked:                        # a vehicle reset: the start state, time runs on
                self._unrecorded = (t_us, core.x, controls, core.holding, core.wind_ned.copy(), meas.rates)
                core.reset_to_start()
                self.log(f"reset at t={t_us * 1e-6:.3f} s: back to the start state (asked by the fcu)")
                continue
            was_contact = core.contact
            x_k = core.x                                # advance() rebinds core.x: x_k stays the state at t_k
            try:
                core.advance(controls)
            except dynamics.Diverged as exc:
                self.log(f"CRITICAL at t={t_us * 1e-6:.4f} s: {exc}; stopping (state before the step kept)")
                self.exit_code = 3
                self._unrecorded = (t_us, x_k, controls, core.holding, core.wind_ned.copy(), meas.rates)
                break
            self._unrecorded = (t_us, x_k, controls, core.holding, core.wind_ned.copy(), meas.rates)
            if core.counters.steps == WARM_STEPS:
                self.t_warm = time.monotonic()
            if core.contact != was_contact:
                self.log(("touchdown" if core.contact else "lift-off") + f" at t={core.t_us * 1e-6:.3f} s")
            now = time.monotonic()
            if now >= next_status:
                self.log(self.status(now - t0))
                next_status = now + status_s
        self._record()
        return self.finish(time.monotonic() - t0)

    def _record(self) -> None:
        """Write the last completed step to the trajectory file and the recording (called while the fcu works)."""
        if self._unrecorded is None:
            return
        t_us, x_k, controls, holding, wind, rates = self._unrecorded
        self._unrecorded = None
        if self.writer is not None:
            self.writer.append(t_us, x_k, controls)
        if self.truth is not None:
            delta = self.core.scenario.delta
            self.truth.log_step(t_us, x_k, None if delta is None else delta(t_us * 1e-6), holding, wind, rates)

    def finish(self, wall: float) -> int:
        steady = 0.0
        if self.t_warm is not None and self.core.counters.steps > WARM_STEPS:
            steady = (self.core.counters.steps - WARM_STEPS) / max(1e-9, time.monotonic() - self.t_warm)
        """Close the trajectory file, print and (optionally) write the summary."""
        if self.writer is not None:
            self.writer.close()
        if self.rr is not None:
            self.rr.close()
        c = self.core.counters
        summary = {"process": "plant", "system": self.sysid, "sim_time_s": self.core.t_us * 1e-6,
                   "wall_s": wall, "steps_per_s": c.steps / wall if wall > 0 else 0.0, "steps_per_s_steady": steady,
                   **asdict(c), **asdict(self.stats), "bad_frames": self.link.counters.bad_frames,
                   "trajectory": self.args.trajectory, "scenario": self.core.scenario.file,
                   "realism": self.core.realism_report(),
                   "pacing": asdict(self.pacing) if self.args.speed != float("inf") else None}
        pace = "" if self.args.speed == float("inf") else (
            f"  pacing: max late {self.pacing.max_late_ms:.1f} ms, {self.pacing.late_10ms} steps > 10 ms late")
        self.log("summary: " + self.status(wall) + f"  wall={wall:.2f} s  steps/s={summary['steps_per_s']:.0f}"
                 + pace)
        if self.args.summary:
            with open(self.args.summary, "w") as f:
                json.dump(summary, f, indent=1)
        self.link.close()
        return self.exit_code


def main(argv: list[str] | None = None) -> int:
    """The plant shell (`python -m plant.process` sets up the runtime first)."""
    args = build_parser().parse_args(argv)
    try:
        proc = PlantProcess(args)
    except PortInUse as exc:
        print(f"plant: {exc}", file=sys.stderr)
        return 2
    return proc.run()

