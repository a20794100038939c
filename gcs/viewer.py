"""The rerun viewer side of a run: the blueprint (opens ready to read), the sink flags, viewer processes, parts.

Sink choices (the same flags on `gcs watch`, `demo`, `case`, `reproduce`, `sitl`):

| flag | what happens |
|---|---|
| `--viewer` | spawn the native viewer (its gRPC server bound to 127.0.0.1 on a free port) and stream to it |
| `--rrd FILE` | save a recording; processes of one run write parts that are merged into FILE at the end |
| `--connect URL` | stream to a running viewer or server (e.g. `rerun+http://127.0.0.1:9876/proxy`) |
| `--web` | serve the web viewer on loopback (`rerun --serve-web --bind 127.0.0.1`: the SDK call has no bind option) |

Every process of a run logs under one recording id (flag `--recording-id`, or $QUADARM_RECORDING_ID) on one
timeline, `sim_time`.

When a viewer cannot be had, `start` says so in one line before anything flies: no display for `--viewer` (Linux
without DISPLAY / WAYLAND_DISPLAY), a viewer that exits at start-up, nothing listening at the `--connect` URL.
With a file to record to (`--rrd`, `gcs demo`'s default) the run goes on recording to it; without one the
command stops with a UserError (exit 2). A viewer that goes away mid-run is `plant.runtime.rrstream.Stream`'s.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

import rerun.blueprint as rrb

from gcs.cli import UserError
from gcs.sinks import add_flags  # noqa: F401  (re-exported: the sink flags every recording command has)
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn
from plant.runtime import rrstream

VIEW_3D_NAME = "vehicle — world NED (x north, y east, z down), body FRD"
VIEWER_START_S = 10.0        # wall: how long a spawned viewer gets to open its port
VIEWER_SETTLE_S = 0.5        # wall: ... and then to stay up (without a usable display it exits right after binding)


def rerun_exe() -> str:
    """The `rerun` command line of this environment (the venv's bin need not be on PATH)."""
    here = Path(sys.executable).with_name("rerun")
    return str(here) if here.exists() else (shutil.which("rerun") or "rerun")


def panels() -> list[tuple[str, str]]:
    """The time-series panels, (origin entity, title), in reading order (3 columns)."""
    out = [(f"{rn.PLOTS}/euler/{a}", f"{a} cmd vs actual (deg)") for a in rn.EULER_AXES]
    out += [(f"{rn.PLOTS}/rates/{a}", f"{a} rate cmd vs actual vs gyro (deg/s, FRD)") for a in rn.RATE_AXES]
    out += [(f"{rn.PLOTS}/delta/{a}", f"Δ{a}: NN estimate vs true (N·m, FRD)") for a in rn.MOMENT_AXES]
    out += [(rn.SIGMA1_PLOT, "σ1 outer sliding variable (deg)"),
            (rn.SIGMA2_PLOT, "σ2 inner sliding variable (deg/s, FRD)"),
            (rn.LOAD_PLOT, "fcu compute load (% of 2.5 ms)")]
    out += [(f"{rn.PLOTS}/joints", "joints cmd vs actual (deg)"),
            (rn.TORQUES_PLOT, "joint torques cmd vs delivered (N·m)"),
            (rn.ROTORS_PLOT, "rotor speeds cmd vs actual (rad/s)")]
    return out


def blueprint(n_links: int = 2) -> rrb.Blueprint:
    """3D vehicle on the left, every time-series panel on the right; no clicking needed to read a run.

    Each panel holds the truth (`true`), the controller's command or estimate (`cmd`, `nn`), the telemetry a
    ground tool heard (`mav*`) and, with plant realism on, what the fcu's sensors gave it (`gyro`) and the wind,
    whichever processes logged them. Angles in degrees, aerospace convention.
    """
    trail_range = rrb.VisibleTimeRanges(rrb.VisibleTimeRange(
        rn.TIMELINE, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-rn.TRAIL_S),
        end=rrb.TimeRangeBoundary.cursor_relative()))
    # The view's origin is the chase frame (the vehicle's position, world axes): the vehicle stays in the middle
    # of the view wherever it flies, the ground grid and the trail move past. The eye is behind-left and above.
    eye = rrb.EyeControls3D(position=[-4.0, -4.0, -2.5], look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, -1.0])
    view3d = rrb.Spatial3DView(origin=rn.CHASE, contents=[rn.WORLD + "/**"], name=VIEW_3D_NAME,
                               overrides={rn.TRAIL: trail_range}, eye_controls=eye,
                               line_grid=rrb.LineGrid3D(visible=False))      # our own ground grid is at z = 0

    def ts(origin: str, name: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=rrb.PlotLegend(visible=True))

    grid = rrb.Grid(*[ts(o, n) for o, n in panels()], grid_columns=3)
    bottom = rrb.Horizontal(ts(rn.ALTITUDE_PLOT, "altitude (m, up)"),
                            ts(rn.WIND_PLOT, "wind at the vehicle (m/s, NED; plant realism)"))
    side = rrb.Vertical(grid, bottom, row_shares=[6, 1])
    return rrb.Blueprint(rrb.Horizontal(view3d, side, column_shares=[2, 3]),
                         rrb.TimePanel(state="collapsed"), collapse_panels=True)


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_port(port: int, timeout_s: float = 10.0, proc: subprocess.Popen | None = None) -> bool:
    """Whether something accepts TCP connections on 127.0.0.1:port within timeout_s (False at once if proc exits)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc is not None and proc.poll() is not None:
            return False
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.05)
    return False


def has_display(env: dict[str, str] | os._Environ[str] = os.environ) -> bool:
    """Whether a native window can open here: always on macOS and Windows, else an X or Wayland display is set."""
    if sys.platform == "darwin" or sys.platform.startswith("win"):
        return True
    return any(env.get(k) for k in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"))


def grpc_url(port: int) -> str:
    return f"rerun+http://127.0.0.1:{port}/proxy"


@dataclass
class ViewerSession:
    """What a command's `--viewer/--rrd/--connect/--web` choices started: the URL to stream to, the file, parts."""

    recording_id: str
    rrd: Path | None = None
    connect: str | None = None
    web_url: str | None = None
    procs: list[subprocess.Popen] = field(default_factory=list)
    parts: list[Path] = field(default_factory=list)

    @property
    def enabled(self) -> bool:
        return self.rrd is not None or self.connect is not None

    def part_path(self, part: str) -> Path | None:
        """Where process `part` (e.g. "plant", "fcu") writes its share of the run's file."""
        if self.rrd is None:
            return None
        p = self.rrd.with_name(f"{self.rrd.stem}.{part}.rrd")
        self.parts.append(p)
        return p

    def recorder(self, part: str | None = None, n_links: int = 2) -> rrlog.Recorder | None:
        """This process's recorder, with the blueprint. part=None: this process writes the whole file itself.

        A part is written without the RRD footer (the file sink's memory stays flat however long the run);
        `merge_parts` writes the run's file with one.
        """
        if not self.enabled:
            return None
        path = self.rrd if part is None else self.part_path(part)
        return rrlog.open_recorder(self.recording_id, path, self.connect, blueprint(n_links), footer=part is None)

    def child_args(self, part: str) -> list[str]:
        """Flags for a child process (plant, fcu) so it logs into this run: recording id, URL, its part file."""
        if not self.enabled:
            return []
        out = ["--recording-id", self.recording_id]
        if self.connect:
            out += ["--connect", self.connect]
        p = self.part_path(part)
        if p is not None:
            out += ["--rrd", str(p), "--rrd-no-footer"]
        return out

    def child_env(self) -> dict[str, str]:
        """The environment for child processes: the run's recording id."""
        return {**os.environ, rrlog.RECORDING_ID_ENV: self.recording_id}

    def parts_note(self, what: str) -> str | None:
        """What to tell the user at start: where the parts go, and how to merge them if `gcs` is killed."""
        parts = [str(p) for p in dict.fromkeys(self.parts) if p != self.rrd]
        if self.rrd is None or not parts:
            return None
        return (f"{what}: the processes write {', '.join(parts)}; merged into {self.rrd} on exit. If {what} is "
                f"killed (kill -9), merge them yourself: rerun rrd merge --continue-on-error {' '.join(parts)} "
                f"-o {self.rrd}")

    def merge_parts(self) -> Path | None:
        """Merge the parts that exist into `rrd` (`rerun rrd merge`), delete them; the file's path, or None.

        A part whose process was killed without a footer is still merged (`--continue-on-error`).
        """
        parts = [p for p in dict.fromkeys(self.parts) if p.exists() and p != self.rrd]
        if self.rrd is None or not parts:
            return None
        inputs = [str(p) for p in parts]
        if self.rrd.exists():
            tmp = self.rrd.with_name(self.rrd.stem + ".self.rrd")
            self.rrd.replace(tmp)
            inputs.insert(0, str(tmp))
            parts.append(tmp)
        cmd = [rerun_exe(), "rrd", "merge", "--continue-on-error", *inputs, "-o", str(self.rrd)]
        try:
            # its own session: a second Ctrl-C at the terminal does not cut the merge short
            res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 start_new_session=True)
            why = "" if res.returncode == 0 else (res.stderr.strip().splitlines() or [f"exit {res.returncode}"])[-1]
        except OSError as exc:
            why = str(exc)
        if why:
            print(f"could not merge the recording's parts into {self.rrd} ({why}); they are kept: merge them with "
                  f"{' '.join(cmd)}", file=sys.stderr, flush=True)
            return None
        for p in parts:
            p.unlink(missing_ok=True)
        self.parts.clear()
        return self.rrd

    def discard_parts(self) -> None:
        """No run happened: delete the parts written so far (the file, if it was there before, stays as it was)."""
        for p in dict.fromkeys(self.parts):
            if p != self.rrd:
                p.unlink(missing_ok=True)
        self.parts.clear()

    def stop_servers(self) -> None:
        """Stop the web server this session started (a native viewer is left open for the user)."""
        for p in self.procs:
            if p.poll() is None and getattr(p, "_quadarm_server", False):
                os.killpg(p.pid, signal.SIGTERM)     # the `rerun` wrapper and the viewer binary it runs
                try:
                    p.wait(5)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)


def _no_viewer(s: ViewerSession, args: argparse.Namespace, why: str, fix: str) -> None:
    """The viewer cannot be had: go on recording to the file, said in one line, or stop (UserError) if there is none.

    fix: what the user can do about it, e.g. "start `rerun` there first".
    """
    if s.rrd is None:
        raise UserError(f"{why}: {fix}, or record with --rrd FILE instead (`rerun FILE` opens it)")
    cmd = getattr(args, "command", None)
    print(f"{'gcs ' + cmd if cmd else 'gcs'}: {why}: recording to {s.rrd} instead (open it with `rerun {s.rrd}`"
          f"); to watch live, {fix}", file=sys.stderr, flush=True)


def _spawn(s: ViewerSession, args: argparse.Namespace) -> None:
    """Start the native viewer or the web server (`rerun`, its gRPC server on a free loopback port); s.connect."""
    port = free_port()
    cmd = [rerun_exe(), "--bind", "127.0.0.1", "--port", str(port)]
    out = None
    if args.web:
        web = args.web_port or free_port()
        cmd += ["--serve-web", "--web-viewer-port", str(web)]
        s.web_url = f"http://127.0.0.1:{web}/?url={quote(grpc_url(port), safe='')}"
    else:       # the native viewer's own log (its warnings are not the run's): a file, named if it fails
        out = tempfile.NamedTemporaryFile("w", prefix="quadarm-viewer-", suffix=".log", delete=False)
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT if out else None,
                            start_new_session=True)
    if out is not None:
        out.close()                                  # the viewer has it
    proc._quadarm_server = bool(args.web)  # type: ignore[attr-defined]
    s.procs.append(proc)
    up = wait_port(port, VIEWER_START_S, proc)
    if up and not args.web:
        try:
            proc.wait(VIEWER_SETTLE_S)
            up = False
        except subprocess.TimeoutExpired:
            pass
    if up:
        s.connect = grpc_url(port)
        return
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    s.procs.remove(proc)
    what = "web viewer" if args.web else "viewer"
    why = (f"the rerun {what} exited at start-up (code {proc.returncode})" if proc.returncode is not None
           and proc.returncode >= 0 else f"the rerun {what} did not open its port within {VIEWER_START_S:g} s")
    if out is not None:
        why += f"; its output: {out.name}"
    _no_viewer(s, args, why, "see what it printed" + ("" if out is not None else " above"))


def start(args: argparse.Namespace) -> ViewerSession:
    """Act on the sink flags: start a viewer or web server if asked, check a --connect URL; the session to log into.

    A viewer that cannot be had (no display, it exits at start-up, nothing at the URL) is said in one line; the run
    then records to its file only, or, with no file, a UserError stops the command before anything starts.
    """
    rid = args.recording_id or rrstream.recording_id_from_env()
    s = ViewerSession(rid, rrd=Path(args.rrd) if args.rrd else None, connect=args.connect)
    if (args.viewer or args.web) and s.connect is not None:
        raise UserError("choose one of --connect and --viewer/--web")
    if s.connect is not None:
        try:
            up = rrstream.listening(s.connect)
        except ValueError as exc:
            raise UserError(f"--connect: {exc}") from None
        if not up:
            url, s.connect = s.connect, None
            _no_viewer(s, args, f"nothing is listening at {url}", "start `rerun` there first (it listens on "
                       "rerun+http://127.0.0.1:9876/proxy), or use --viewer")
    elif args.viewer and not args.web and not has_display():
        _no_viewer(s, args, "no display: the native viewer cannot open here (DISPLAY and WAYLAND_DISPLAY are "
                   "unset)", "run where you have a screen, or serve the web viewer with --web")
    elif args.viewer or args.web:
        _spawn(s, args)
    return s
