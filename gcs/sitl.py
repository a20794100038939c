"""`gcs sitl`: start plant + fcu as processes and keep them up for other tools; the process pair other commands use."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from fcu.ground.contract import GCS_REMOTE, Ports
from gcs.cli import UserError, about
from gcs.precheck import busy_message, busy_ports, free_instance, ports_of  # noqa: F401  (re-exported)
from gcs.telemetry import TelemetryLogger
from plant.runtime import args as argtypes
from plant.runtime import compiling

if TYPE_CHECKING:
    from gcs.viewer import ViewerSession
    from plant.runtime.recording import Recorder

START_S = 600.0                  # wall: how long a pair may take to answer (a first run compiles its kernels)
START_NOTE_S = 5.0               # wall: a start that takes longer than this (not compiling) is said, with the time
QUIET_S = 120.0                  # wall: ... while neither child compiles (starting up, or done compiling)
CTRL_C_GRACE_S = 3.0             # wall: after Ctrl-C, how long the children get to finish on their own
PR_SET_PDEATHSIG = 1             # prctl(2) option: the signal a child gets when its parent dies


def die_with_parent(parent_pid: int) -> Callable[[], None]:
    """A `preexec_fn`: the child gets SIGTERM when this process dies, even by kill -9 (Linux; elsewhere a no-op).

    So a killed `gcs` leaves no plant or fcu flying on: they stop as on Ctrl-C and close their recordings.
    """
    def _set() -> None:
        if sys.platform.startswith("linux"):
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent_pid:          # the parent died before prctl took effect
            os.kill(os.getpid(), signal.SIGTERM)
    return _set


def ensure_free(args: argparse.Namespace, command: str) -> Ports:
    """The pair's ports, checked free before anything starts (UserError naming the busy port and a free --instance).

    A command that starts its own plant and fcu must never fly a vehicle it did not start: with a port taken,
    its fcu could not bind, and the API port would answer for somebody else's vehicle. (`gcs.precheck` says the
    same before the numerical stack is imported; this is the check for callers that skip it.)
    """
    why = busy_message(args, command)
    if why is not None:
        raise UserError(why)
    return ports_of(args)


@dataclass
class Pair:
    """A running plant + fcu pair (children of this process), stopped by PID with SIGTERM (then SIGKILL)."""

    ports: Ports
    instance: int = 0
    plant_args: list[str] = field(default_factory=list)
    fcu_args: list[str] = field(default_factory=list)
    log_dir: Path | None = None
    what: str = "gcs"                # the command, in what is said while it waits ("gcs demo")
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)

    def start(self, wait_s: float = START_S, quiet: bool = False) -> None:
        """Start the plant, then the fcu; wait until the fcu's API port answers (UserError if not).

        While a child compiles its kernels (its numba cache cold or stale: a first run after an install or an
        update) this says so, with which kernel and the time so far (`plant.runtime.compiling`; quiet: not),
        and waits up to wait_s in all; a child that neither answers nor compiles gets QUIET_S.
        """
        import shutil
        import tempfile

        py = sys.executable
        p, n = self.ports, str(self.instance)
        plant = [py, "-m", "plant.process", "--instance", n, "--port", str(p.hil), *self.plant_args]
        fcu = [py, "-m", "fcu.process", "--instance", n, "--plant", f"127.0.0.1:{p.hil}", "--gcs-port", str(p.gcs),
               "--gcs-remote", str(p.gcs_remote), "--api-port", str(p.api), "--api-remote", str(p.api_remote),
               *self.fcu_args]
        if "--speed" in self.plant_args[:-1] and "--speed" not in self.fcu_args:     # the fcu says when it runs
            fcu += ["--speed", self.plant_args[self.plant_args.index("--speed") + 1]]   # behind the plant's speed
        status_dir = Path(tempfile.mkdtemp(prefix="quadarm-start-"))
        status = {name: status_dir / f"{name}.json" for name in ("plant", "fcu")}
        try:
            for name, cmd in (("plant", plant), ("fcu", fcu)):
                out = None
                if self.log_dir is not None:
                    out = open(self.log_dir / f"{name}.log", "w")
                self.procs[name] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT if out else None,
                                                    env={**os.environ, compiling.STATUS_ENV: str(status[name])},
                                                    start_new_session=False, preexec_fn=die_with_parent(os.getpid()))
                time.sleep(0.2)
                if self.procs[name].poll() is not None:
                    self.stop()
                    raise UserError(self._exited(name, "at start-up"))
            self._wait(status, wait_s, compiling.Progress(self.what, quiet=quiet))
        finally:
            shutil.rmtree(status_dir, ignore_errors=True)

    def _wait(self, status: dict[str, Path], wait_s: float, progress: compiling.Progress) -> None:
        """Until the fcu's API port answers: said while the children compile (or start slowly); UserError
        (children stopped) if a child exits, or at the deadline."""
        from gcs.client import Vehicle
        t0 = time.monotonic()
        active = t0                       # the last time a child was seen compiling
        next_note = t0 + START_NOTE_S
        while True:
            states = {name: compiling.read(path) for name, path in status.items()}
            progress.update(states)
            now = time.monotonic()
            if progress.active:
                active = now
                next_note = now + START_NOTE_S
            elif now >= next_note and not progress.quiet:
                print(f"{self.what}: waiting for the plant and the fcu to start ({compiling.elapsed(now - t0)})",
                      file=sys.stderr, flush=True)
                next_note = now + compiling.EVERY_S
            try:
                Vehicle("127.0.0.1", self.ports.api, 1 + self.instance, timeout=1.0).close()
                progress.done()
                return
            except UserError:
                for name, pr in self.procs.items():
                    if pr.poll() is not None:
                        self.stop()
                        raise UserError(self._exited(name, "before it answered")) from None
                now = time.monotonic()
                if now - t0 > wait_s or (not progress.active and now - active > QUIET_S):
                    doing = progress.active and "; ".join(f"the {w} was still compiling {c}"
                                                          for w, c in progress.compiling.items())
                    self.stop()
                    logs = f"; their logs: {self.log_dir}" if self.log_dir is not None else ""
                    raise UserError(f"the plant and the fcu it started did not come up: the fcu's API port udp "
                                    f"127.0.0.1:{self.ports.api} gave no answer within "
                                    f"{compiling.elapsed(now - t0)}" + (f" ({doing})" if doing else "")
                                    + f"{logs}; both are stopped — try again"
                                    ) from None

    def _exited(self, name: str, when: str) -> str:
        """Why a child stopped: its exit code and the last line it printed (from its log, or above on the terminal)."""
        code = self.procs[name].returncode
        if self.log_dir is None:
            return f"{name} exited {when} (code {code}); its message is above"
        log = self.log_dir / f"{name}.log"
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()] \
            if log.exists() else []
        last = next((ln for ln in reversed(lines) if "error" in ln.lower() or ln.startswith(f"{name}:")),
                    lines[-1] if lines else "")
        return f"{name} exited {when} (code {code})" + (f": {last}" if last else "") + f" (log: {log})"

    def wait_plant(self, timeout: float | None = None) -> int:
        return self.procs["plant"].wait(timeout)

    def stop(self, timeout: float = 10.0, grace: float = 0.0) -> dict[str, int | None]:
        """SIGTERM each child by PID, wait, SIGKILL if needed; returns the exit codes.

        grace: first give children this long to exit by themselves (a terminal's Ctrl-C reached them too: a
        SIGTERM arriving while Python finalizes would end them with -15 after a clean finish).
        """
        codes: dict[str, int | None] = {}
        end = time.monotonic() + grace
        for pr in self.procs.values():
            try:
                pr.wait(max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for name in ("fcu", "plant"):
            child = self.procs.get(name)
            if child is None:
                continue
            pr = child
            if pr.poll() is None:
                try:
                    os.kill(pr.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            try:
                codes[name] = pr.wait(timeout)
            except subprocess.TimeoutExpired:
                os.kill(pr.pid, signal.SIGKILL)
                codes[name] = pr.wait()
        return codes


def add_pair_flags(p: argparse.ArgumentParser) -> None:
    """The flags `sitl`, `demo` and `case` pass on to the processes."""
    p.add_argument("--instance", type=argtypes.instance, default=0,
                   help="PX4-style instance N (ports + N, system id 1 + N)")
    p.add_argument("--hil-port", type=argtypes.port, default=None, help="plant's HIL port (default 4560 + N)")
    p.add_argument("--gcs-port", type=argtypes.port, default=None, help="fcu's ground-tool port (default 18570 + N)")
    p.add_argument("--gcs-remote", type=argtypes.port, default=GCS_REMOTE, help="ground tools' port (default 14550)")
    p.add_argument("--api-port", type=argtypes.port, default=None, help="fcu's API port (default 14580 + N)")
    p.add_argument("--api-remote", type=argtypes.port, default=None, help="API clients' port (default 14540 + N)")


def signing_args(args: argparse.Namespace) -> list[str]:
    """The fcu's `--signing-key FILE` / `--signing-passphrase TEXT` as the command was given (checked here first)."""
    from gcs.client import signing_key
    signing_key(args)
    if getattr(args, "signing_key", None) is not None:
        return ["--signing-key", str(args.signing_key)]
    if getattr(args, "signing_passphrase", None) is not None:
        return ["--signing-passphrase", str(args.signing_passphrase)]
    return []


def tlog_args(args: argparse.Namespace) -> list[str]:
    """The fcu's `--tlog FILE` when the command was given one."""
    return ["--tlog", str(args.tlog)] if getattr(args, "tlog", None) else []


@contextmanager
def shielded(what: str) -> Iterator[None]:
    """While the children stop and the parts merge, a further Ctrl-C says so once instead of cutting it short.

    A second Ctrl-C would otherwise leave the parts of the run unmerged. What runs inside is bounded (Pair.stop's
    timeouts, one `rerun rrd merge`); SIGTERM and kill -9 still stop it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    told = False

    def _again(signum: int, frame: object) -> None:
        nonlocal told
        if not told:
            print(f"{what}: stopping; finishing the recording first", file=sys.stderr, flush=True)
            told = True

    old = signal.signal(signal.SIGINT, _again)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def finish_recording(vs: ViewerSession, rec: Recorder | None, what: str, flown: bool = True) -> None:
    """After the children have exited: close our part, merge the parts into the one file, stop a web server.

    flown False (the vehicle never came up): the parts are deleted and nothing is said, so no recording stands for
    a flight that did not happen.
    """
    if rec is not None:
        rec.close()
    if not flown:
        vs.discard_parts()
        vs.stop_servers()
        return
    out = vs.merge_parts()
    vs.stop_servers()
    if out is not None:
        print(f"{what}: recording: {out.resolve()}  (open it with `rerun {out.resolve()}`)", flush=True)


def scenario_args(args: argparse.Namespace) -> tuple[list[str], bool, str | None]:
    """`--scenario FILE [--sample K]`: the plant's arguments for the file's plant half, whether it starts on the
    ground, and a line saying what it flies (UserError, one line, for a file that cannot be flown)."""
    if args.scenario is None:
        if args.sample is not None:
            raise UserError("--sample K draws from a scenario file: give --scenario FILE too")
        return [], False, None
    from fcu import scenarios as fscen
    from plant import scenario_file as sf
    from plant import scenarios as pscen
    try:
        f = fscen.load_file(args.scenario)
        s = f.sample(args.sample)
        ps = pscen.of(s)
    except sf.ScenarioError as exc:
        raise UserError(str(exc)) from None
    path = args.scenario if args.scenario in sf.shipped_names() else str(Path(args.scenario).resolve())
    which = "nominal" if s.sample is None else f"sample {s.sample}"
    unknown = ("Delta(t)" if ps.delta is not None else "no Delta") + (
        "" if ps.payload is None else f", a {ps.payload.payload.mass:g} kg payload "
        + ("the gripper grasps" if ps.grasp_by_gripper else "held by schedule"))
    note = (f"gcs sitl: the plant flies scenario {s.name} ({s.source}, sha256 {s.content_hash[:12]}, {which}): "
            f"{'its vehicle' if not s.vehicle.is_thesis else 'the thesis vehicle'}, {unknown}; the fcu takes ground "
            "commands (the file's command profile is `gcs run`'s and `gcs case`'s)")
    return (["--scenario", path] + ([] if args.sample is None else ["--sample", str(args.sample)]),
            s.initial.on_ground, note)


def _run(args: argparse.Namespace) -> int:
    from gcs import viewer
    plant_scenario, file_on_ground, flying = scenario_args(args)
    ports = ensure_free(args, "gcs sitl")
    fcu_signing = signing_args(args)
    on_ground = args.on_ground or file_on_ground
    extra = ["--speed", args.speed, *realism_args(args)] + (["--on-ground"] if args.on_ground else []) \
        + plant_scenario
    stop = {"now": False, "sigint": False}

    def _stop(signum: int, frame: object) -> None:
        stop["now"] = True
        stop["sigint"] = stop["sigint"] or signum == signal.SIGINT

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    vs = viewer.start(args)
    pair = Pair(ports, args.instance, plant_args=extra + vs.child_args("plant"),
                fcu_args=(["--on-ground"] if on_ground else []) + ["--controller", args.controller]
                + vs.child_args("fcu") + tlog_args(args) + fcu_signing, what="gcs sitl")
    rec = vs.recorder("gcs")            # the blueprint, and the telemetry lines of the panels
    tel = rec.attach(TelemetryLogger) if rec is not None else None
    v = None
    codes: dict[str, int | None] = {}
    up = False
    try:
        pair.start()
        up = True
        if (note := vs.parts_note("gcs sitl")) is not None:
            print(note, flush=True)
        if vs.web_url:
            print(f"gcs sitl: web viewer at {vs.web_url}", flush=True)
        if vs.enabled:
            print(f"gcs sitl: rerun recording id {vs.recording_id} (`gcs watch --rerun --recording-id "
                  f"{vs.recording_id}` joins it)", flush=True)
        from fcu import scenarios as fscen
        if flying is not None:
            print(flying, flush=True)
        print(f"gcs sitl: vehicle {1 + args.instance} up, flying {fscen.describe(args.controller)}, plant realism "
              f"{'on (drag, wind, sensor noise)' if args.realism else 'off'} — "
              f"QGroundControl: UDP {ports.gcs_remote} (automatic); "
              f"MAVProxy: mavproxy.py --master=udpout:127.0.0.1:{ports.gcs}; MAVSDK / gcs: udpin 127.0.0.1:"
              f"{ports.api_remote} or udpout 127.0.0.1:{ports.api}. Ctrl-C stops both.", flush=True)
        if tel is not None:
            from gcs.client import Vehicle, signing_key
            v = Vehicle("127.0.0.1", ports.api, 1 + args.instance, on_message=tel.log_message,
                        signing_key=signing_key(args))
        while not stop["now"]:
            if v is not None:
                v.poll(0.1)
            else:
                time.sleep(0.1)
            for name, pr in pair.procs.items():
                if pr.poll() is not None:
                    print(f"gcs sitl: {name} exited (code {pr.returncode}); stopping", file=sys.stderr)
                    stop["now"] = True
    finally:
        with shielded("gcs sitl"):
            if v is not None:
                v.close()
            codes = pair.stop(grace=CTRL_C_GRACE_S if stop["sigint"] else 0.0)
            finish_recording(vs, rec, "gcs sitl", flown=up)
    print(f"gcs sitl: stopped (exit codes {codes})")
    return 0 if all(c == 0 for c in codes.values()) else 1


def add_realism_flag(p: argparse.ArgumentParser) -> None:
    """`--realism on|off`: the plant's realism (drag, wind, sensor noise; `plant --help` has its knobs), default on
    for a flight from a ground tool (`gcs sitl`, `gcs demo`)."""
    p.add_argument("--realism", type=argtypes.on_off, default=True, metavar="on|off",
                   help="plant realism: body and rotor drag, a 2 m/s wind toward the east with Dryden turbulence, "
                        "sensor noise on what the fcu reads (default on; off: the thesis' clean plant)")


def realism_args(args: argparse.Namespace) -> list[str]:
    """The plant's `--realism on|off` as the command was given."""
    return ["--realism", "on" if args.realism else "off"]


def add_controller_flag(p: argparse.ArgumentParser, how: str = "") -> None:
    """`--controller`: which attitude law flies (`gcs demo`, `gcs sitl`), the same default for both."""
    from fcu import scenarios as fscen
    p.add_argument("--controller", choices=fscen.CONTROLLERS, default=fscen.DEFAULT_CONTROLLER,
                   help="which attitude law flies: " + "; ".join(fscen.describe(c) for c in fscen.CONTROLLERS)
                   + f"; default {fscen.DEFAULT_CONTROLLER}{how}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs sitl`."""
    p = sub.add_parser("sitl", help=about("sitl"),
                       description="Start the plant and the fcu as processes in lockstep and keep them flying "
                                   "(hovering at 10 m, or disarmed on the ground) until Ctrl-C, for other tools: "
                                   "QGroundControl on UDP 14550, MAVProxy on the ground-tool port, MAVSDK and "
                                   "the gcs commands on the API port. If gcs is killed, plant and fcu stop too.")
    add_pair_flags(p)
    p.add_argument("--speed", type=argtypes.speed_text, default="1",
                   help="plant speed: 1 (real time, default), N (N x real time) or max")
    p.add_argument("--on-ground", action="store_true", help="start disarmed on the ground")
    p.add_argument("--scenario", metavar="FILE", default=None,
                   help="the plant flies this scenario file's plant half (vehicle, initial state, Delta(t), payload; "
                        "or a shipped name: 5, payload, ...); the fcu still takes ground commands")
    p.add_argument("--sample", type=argtypes.sample, default=None, metavar="K",
                   help="with --scenario: draw K of the file's distributions (default: the nominal flight)")
    add_controller_flag(p, "; the fcu sets its parameters at start-up")
    add_realism_flag(p)
    p.add_argument("--tlog", metavar="FILE", help="the fcu records all its MAVLink traffic to this .tlog")
    from gcs.client import add_signing_flag
    add_signing_flag(p)
    from gcs import viewer
    viewer.add_flags(p)
    p.set_defaults(func=_run)
