"""A viewer that cannot be had: no display, nothing listening at --connect, a viewer killed mid-run, Ctrl-C.

Each case runs the real command as a user does (no DISPLAY, free loopback ports) and asserts what the user sees:
one line saying what is wrong within a few seconds, no traceback, the run finishing (exit 0), stopping cleanly
on Ctrl-C (130) or refusing to start when there is nothing to record to (2), and the run's .rrd merged and
readable with no part files left. Every process a test starts is stopped by PID in teardown.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from gcs.viewer import free_port, rerun_exe, wait_port
from plant.runtime import rrnames as rn
from plant.runtime import rrstream

pytestmark = pytest.mark.process

ROOT = Path(__file__).resolve().parents[2]
SAY_S = 5.0                  # wall: the line saying what is wrong comes within this of the command's start
PARTS = ("*.plant.rrd", "*.fcu.rrd", "*.gcs.rrd")


def _env() -> dict[str, str]:
    """The environment of a machine without a display, running this checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


@dataclass
class Run:
    """A started command: its process, and its console output (stdout + stderr) with the wall time of each line."""

    proc: subprocess.Popen
    t0: float
    lines: list[tuple[float, str]] = field(default_factory=list)

    def text(self) -> str:
        return "".join(s for _, s in self.lines)

    def wait_line(self, needle: str, timeout: float) -> float | None:
        """Seconds from the start to the first line containing needle; None if none came within timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for t, s in list(self.lines):
                if needle in s:
                    return t
            if self.proc.poll() is not None and not self._reader.is_alive():
                return None
            time.sleep(0.05)
        return None

    def start_reader(self) -> None:
        def read() -> None:
            assert self.proc.stdout is not None
            for s in self.proc.stdout:
                self.lines.append((time.monotonic() - self.t0, s))
        self._reader = threading.Thread(target=read, daemon=True)
        self._reader.start()

    def finish(self, timeout: float) -> int | None:
        """The exit code within timeout (None: still running), once the output is read."""
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None
        self._reader.join(5)
        return code


@pytest.fixture
def started():
    """Start commands (each in its own session, like a terminal's job); stop each by PID in teardown."""
    runs: list[Run] = []

    def start(*args: str, cwd: Path) -> Run:
        cmd = [sys.executable, "-m", *args]
        p = subprocess.Popen(cmd, cwd=cwd, env=_env(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, start_new_session=True)
        r = Run(p, time.monotonic())
        r.start_reader()
        runs.append(r)
        return r

    yield start
    for r in reversed(runs):
        if r.proc.poll() is None:
            os.kill(r.proc.pid, signal.SIGTERM)          # gcs stops its plant and fcu (they die with it, too)
            try:
                r.proc.wait(15)
            except subprocess.TimeoutExpired:
                os.kill(r.proc.pid, signal.SIGKILL)
                r.proc.wait()


def _assert_merged(rrd: Path) -> None:
    """rrd is one verified recording with the plant's truth and the fcu's commands in it; no part is left."""
    left = [p.name for pat in PARTS for p in rrd.parent.glob(pat)]
    assert not left, left
    out = subprocess.run([rerun_exe(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    paths = {ch.entity_path for ch in RrdReader(str(rrd)).stream()}
    assert {rn.euler_path("roll", rn.TRUE), rn.euler_path("roll", rn.CMD)} <= paths


def test_demo_viewer_without_a_display_records_to_its_file_and_ctrl_c_merges_it(tmp_path: Path, started, procs) -> None:
    # GIVEN no display; WHEN a user runs `gcs demo --viewer`
    r = started("gcs", "demo", "--viewer", "--speed", "4", *procs.port_flags(), cwd=tmp_path)
    # THEN within a few seconds one line says there is no display and that the run records to its file
    t = r.wait_line("no display", SAY_S)
    assert t is not None, r.text()
    said = next(s for _, s in r.lines if "no display" in s)
    assert "recording to quadarm-demo.rrd" in said and "rerun quadarm-demo.rrd" in said, said
    # AND the demo flies on
    assert r.wait_line("t=  3.0 s", 40.0) is not None, r.text()
    # WHEN Ctrl-C reaches the whole job, as a terminal sends it
    os.killpg(r.proc.pid, signal.SIGINT)
    # THEN it stops cleanly: 130, no traceback, the parts merged into one readable file
    code = r.finish(20.0)
    assert code == 130, (code, r.text())
    assert "Traceback" not in r.text(), r.text()
    _assert_merged(tmp_path / "quadarm-demo.rrd")
    print(f"no-display line at {t:.2f} s; stopped at {time.monotonic() - r.t0:.1f} s")


def test_demo_connect_with_nothing_listening_flies_on_recording_to_its_file(tmp_path: Path, started, procs) -> None:
    # GIVEN a URL where nothing listens (a free port); WHEN a user runs `gcs demo --connect URL`
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    r = started("gcs", "demo", "--connect", url, "--speed", "4", *procs.port_flags(), cwd=tmp_path)
    # THEN within a few seconds one line says nothing is listening there and what to do
    t = r.wait_line(f"nothing is listening at {url}", SAY_S)
    assert t is not None, r.text()
    said = next(s for _, s in r.lines if "nothing is listening" in s)
    assert "recording to quadarm-demo.rrd" in said and "start `rerun` there first" in said, said
    # AND the whole demo is flown (30 s at speed 4) and exits 0, no traceback, the file merged
    code = r.finish(60.0)
    assert code == 0, (code, r.text())
    assert "overall attitude RMS" in r.text() and "Traceback" not in r.text(), r.text()
    _assert_merged(tmp_path / "quadarm-demo.rrd")
    print(f"nothing-listening line at {t:.2f} s; demo done at {time.monotonic() - r.t0:.1f} s")


def test_watch_rerun_without_a_display_says_so_or_records_to_the_file(tmp_path: Path, started, procs) -> None:
    # GIVEN a vehicle up under `gcs sitl` (free ports), and no display
    ports = procs.port_flags()
    api = ports[ports.index("--api-port") + 1]
    sitl = started("gcs", "sitl", *ports, cwd=tmp_path)
    assert sitl.wait_line("vehicle 1 up", 60.0) is not None, sitl.text()
    # WHEN a user runs `gcs watch --rerun` (the native viewer)
    w = started("gcs", "watch", "--rerun", "--seconds", "5", "--port", api, cwd=tmp_path)
    # THEN it stops at once with exit 2 and one line: no display, what to do instead; no traceback, no gRPC noise
    code = w.finish(SAY_S)
    assert code == 2, (code, w.text())
    out = w.text().strip().splitlines()
    assert len(out) == 1 and "no display" in out[0] and "--rrd FILE" in out[0], out
    # WHEN the viewer is asked for with a file too
    rrd = tmp_path / "watch.rrd"
    w = started("gcs", "watch", "--viewer", "--rrd", str(rrd), "--seconds", "2", "--port", api, cwd=tmp_path)
    # THEN one line says so, the telemetry is recorded to the file, exit 0, no traceback
    assert w.wait_line("no display", SAY_S) is not None, w.text()
    code = w.finish(20.0)
    assert code == 0 and "Traceback" not in w.text(), (code, w.text())
    res = subprocess.run([rerun_exe(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert rn.euler_path("roll", rn.MAV) in {ch.entity_path for ch in RrdReader(str(rrd)).stream()}


@pytest.fixture
def grpc_server():
    """A headless rerun gRPC server on a free loopback port (the binary itself: one PID), stopped in teardown."""
    port = free_port()
    exe = Path(rerun_exe())
    binary = Path(__import__("rerun_cli").__file__).with_name("rerun") if exe.name == "rerun" else exe
    p = subprocess.Popen([str(binary), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert wait_port(port, 20.0) and p.poll() is None, "rerun --serve-grpc did not start"
    yield p, f"rerun+http://127.0.0.1:{port}/proxy"
    if p.poll() is None:
        p.kill()
        p.wait()


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_a_viewer_killed_mid_run_is_dropped_in_one_line_and_the_file_goes_on(tmp_path: Path, grpc_server,
                                                                            capfd) -> None:
    # GIVEN a stream to a file and to a live viewer, as a process of a run with --viewer opens it
    server, url = grpc_server
    path = tmp_path / "run.plant.rrd"
    rec = rrstream.open_stream("live-1", path, url, footer=False)
    assert rec is not None
    n, rows, worst = 60, 400, 0.0
    for i in range(n):
        t = np.arange(i * rows, (i + 1) * rows).astype("timedelta64[ms]")
        rec.send_columns("/a", indexes=[rr.TimeColumn("t", duration=t)],
                         columns=rr.Scalars.columns(scalars=np.full((rows, 4), float(i))))
        t0 = time.monotonic()
        rec.flush(timeout_sec=rrstream.FLUSH_TIMEOUT_S)           # as a batch of the lockstep waits for the sinks
        worst = max(worst, time.monotonic() - t0)
        if i == 20:
            # WHEN the viewer goes away mid-run (its window closed, its process killed)
            server.kill()
            server.wait()
        time.sleep(0.01)
    rec.disconnect()
    # THEN no flush raised or held the caller for more than about one FLUSH_TIMEOUT_S, one line said it, and
    # the file has every row
    assert worst < rrstream.FLUSH_TIMEOUT_S + 0.5, worst
    err = capfd.readouterr().err
    said = [s for s in err.splitlines() if "stopped answering" in s]
    assert len(said) == 1 and url in said[0] and "recording to the file only" in said[0], err
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = sum(ch.num_rows for ch in RrdReader(str(path)).stream() if ch.entity_path == "/a" and not ch.is_static)
    assert got == n * rows, got
