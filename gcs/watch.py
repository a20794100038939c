"""`gcs watch`: a running vehicle's state on one terminal line that fits, its STATUSTEXTs above it, into rerun too."""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from collections.abc import Callable
from typing import TextIO

from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import MAIN_AUTO, MAIN_OFFBOARD, MAIN_STABILIZED, mode_of, text_of
from gcs.client import Vehicle

LOST_S = 2.0                     # wall: no HEARTBEAT for this long and the line says "LINK LOST"
REDRAW_S = 0.2                   # wall: the line is redrawn this often on a terminal
FIRST_S = 0.5                    # wall: the first line waits this long (HEARTBEAT and positions come at 1-10 Hz)
PIPE_S = 1.0                     # wall: a line this often when the output is not a terminal
CLEAR = "\x1b[K"                 # erase to the end of the line: no stale characters after a shorter line
ERASE_BELOW = "\x1b[J"           # erase from the cursor to the end of the screen
ROWS = 2                         # lines of the status block (an 80-column terminal needs two for every field)
MODES = {MAIN_STABILIZED: "STAB", MAIN_OFFBOARD: "OFFB", MAIN_AUTO: "HOLD"}


def fields(v: Vehicle, now: float, since: float = -math.inf) -> list[str]:
    """The status fields, most important first (the screen keeps as many as fit), each of a fixed width.

    since: when watching began (no heartbeat within LOST_S of it says so)."""
    a, hb, g = v.last.get("ATTITUDE"), v.last.get("HEARTBEAT"), v.last.get("GLOBAL_POSITION_INT")
    nv = v.named
    out: list[str] = []
    last_hb = v.heard_at.get("HEARTBEAT")
    if last_hb is not None and now - last_hb > LOST_S:
        out.append(f"LINK LOST {min(now - last_hb, 999):3.0f}s")
    elif last_hb is None and now - since > LOST_S:
        out.append("no heartbeat yet")
    if a is None:
        out.append("waiting for telemetry" + (v.signing_hint() or v.v1_hint()))
        return out
    out.append(f"t{a.time_boot_ms / 1000:7.1f}s")
    out.append(f"R{math.degrees(a.roll):+6.1f} P{math.degrees(a.pitch):+6.1f} Y{math.degrees(a.yaw):+6.1f}°")
    if g is not None:
        out.append(f"alt{g.relative_alt / 1000:6.1f}m")
    if hb is not None:
        main, _ = mode_of(hb.custom_mode)
        armed = "ARMED " if hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED else "DISARM"
        if hb.system_status == mav.MAV_STATE_FLIGHT_TERMINATION:
            armed = "CUT   "
        out.append(f"{MODES.get(main, str(main)):<4s} {armed}")
    sg = v.link.mav.signing
    if sg.secret_key is None and sg.sig_count > 0:
        out.append("signed: read-only without --signing-key")
    if "Q1" in nv:
        out.append(f"q{math.degrees(nv['Q1']):+5.0f}{math.degrees(nv.get('Q2', 0.0)):+5.0f}°")
    if "NN_ON" in nv:
        out.append("NN on " if nv["NN_ON"] >= 0.5 else "NN off")
    if "GRIP" in nv:
        out.append("payload held" if nv["GRIP"] >= 0.5 else "gripper open")
    if g is not None:
        out.append(f"v{g.vx / 100:+6.1f}{g.vy / 100:+6.1f}{g.vz / 100:+6.1f}m/s")
    out.append(f"ω{math.degrees(a.rollspeed):+5.0f}{math.degrees(a.pitchspeed):+5.0f}"
               f"{math.degrees(a.yawspeed):+5.0f}°/s")
    return out


def layout(parts: list[str], width: int, rows: int = ROWS) -> list[str]:
    """The parts in order, two spaces apart, on at most rows lines of width - 1 columns (the last column stays
    free: a full line wraps on some terminals); what does not fit is left out, a part too long for a line is cut."""
    limit = max(1, width - 1)
    lines: list[str] = []
    for p in parts:
        p = p[:limit]
        if lines and len(lines[-1]) + 2 + len(p) <= limit:
            lines[-1] += "  " + p
        elif len(lines) < rows:
            lines.append(p)
        else:
            break
    return lines


class Screen:
    """The status block, redrawn in place on a terminal (each line erased to its end); a line per PIPE_S when the
    output is a pipe or a file."""

    def __init__(self, out: TextIO, width: Callable[[], int] | None = None) -> None:
        self.out = out
        self.tty = out.isatty()
        self.width = width or (lambda: shutil.get_terminal_size((80, 24)).columns)
        self.next = time.monotonic() + FIRST_S     # the first line once the slower streams have come too
        self.rows = 0                            # lines of the block on the screen now
        try:
            "°ω".encode(getattr(out, "encoding", None) or "ascii")
            self.plain = False
        except (UnicodeEncodeError, LookupError):
            self.plain = True                    # an ASCII terminal: deg and w instead

    def _write(self, s: str) -> None:
        self.out.write(s.replace("°", " deg").replace("ω", "w") if self.plain else s)

    def _home(self) -> str:
        """Back to the block's first column and line."""
        return "\r" + (f"\x1b[{self.rows - 1}A" if self.rows > 1 else "")

    def text(self, s: str) -> None:
        """A STATUSTEXT (or any message) above the block: it stays, the block is redrawn below it."""
        if self.tty:
            self._write(self._home() + ERASE_BELOW + s + "\n")
            self.rows = 0
        else:
            self._write(s + "\n")
        self.next = 0.0
        self.out.flush()

    def draw(self, parts: list[str], now: float) -> None:
        if now < self.next:
            return
        if self.tty:
            lines = layout(parts, self.width())
            lines += [""] * (self.rows - len(lines))         # a block that shrank: its old lines erased
            self._write(self._home() + "\n".join(ln + CLEAR for ln in lines))
            self.rows = len(lines)
            self.next = now + REDRAW_S
        else:
            self._write("  ".join(parts) + "\n")
            self.next = now + PIPE_S
        self.out.flush()

    def close(self) -> None:
        if self.tty and self.rows:
            self.out.write("\n")
            self.out.flush()


def watch(v: Vehicle, seconds: float, on_message: Callable[[object], None] | None = None,
          out: TextIO | None = None) -> None:
    """Show the vehicle until seconds have passed (inf: until Ctrl-C)."""
    screen = Screen(out or sys.stdout)
    since = time.monotonic()
    end = since + seconds
    try:
        while (now := time.monotonic()) < end:
            for m in v.poll(min(0.1, max(0.0, end - now))):
                if m.get_type() == "STATUSTEXT":
                    screen.text(f"[{text_of(m.text)}]")
                if on_message is not None:
                    on_message(m)
            now = time.monotonic()
            screen.draw(fields(v, now, since), now)
    except KeyboardInterrupt:
        pass
    finally:
        screen.close()


def run(args: argparse.Namespace) -> int:
    """`gcs watch`."""
    from gcs.client import connect
    seconds = math.inf if args.seconds is None else args.seconds
    if not (args.rerun or args.rrd or args.connect or args.web or args.viewer):
        with connect(args) as v:             # no rerun sink: rerun (seconds to import) is not imported at all
            watch(v, seconds)
        return 0
    from gcs import viewer
    from gcs.telemetry import TelemetryLogger
    if args.rerun and not (args.rrd or args.connect or args.web):
        args.viewer = True                   # --rerun alone: the native viewer
    vs = viewer.start(args)
    if vs.web_url:
        print(f"web viewer at {vs.web_url}")
    rec = vs.recorder()                      # this process writes the whole --rrd file itself
    tel = rec.attach(TelemetryLogger) if rec is not None else None
    try:
        with connect(args) as v:
            watch(v, seconds, tel.log_message if tel else None)
    finally:
        from gcs.sitl import shielded
        with shielded("gcs watch"):
            if rec is not None:
                rec.close()
            vs.stop_servers()
    if vs.rrd is not None:
        print(f"recording: {vs.rrd}")
    return 0
