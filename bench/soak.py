"""Soak: the demo profile flown over and over for 1 h of simulated time at --speed max; memory, rate, counters.

Run: `python bench/soak.py [--sim-seconds 3600] [--realism on|off]`. Prints the resident memory of both processes
at start (after warm-up) and at the end, steps/s over the first and the last minute of simulated time (from the
plant's status lines), every counter of both summaries and what the plant's realism did (on by default, as for
any flight from a ground tool: drag, wind, sensor noise). Targets (a vehicle left up for an hour neither leaks nor
slows): memory growth < 20 MB per process, last-minute rate >= 0.9 x first-minute rate, zero lost steps; with
realism on, no int16 velocity saturation (without drag the profile's tilted segments accelerate the vehicle
without end: 2.0 M saturations an hour).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from pymavlink.dialects.v20 import common as mav  # noqa: E402

from gcs.client import Vehicle, quat_ned  # noqa: E402
from gcs.demo import PROFILE  # noqa: E402
from plant.hil import contract as hil  # noqa: E402

STATUS = re.compile(r"t=([0-9.]+) s .* steps=(\d+)")
CYCLE_S = PROFILE[-1][0]                 # the demo profile's length (s, simulated)


def rss_mb(pid: int) -> float:
    """Resident memory of a process (MB) from /proc."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def free_ports(n: int) -> list[int]:
    import socket
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def read_status(proc: subprocess.Popen, samples: list[tuple[float, float, int]], log: Path) -> None:
    """Collect (wall, sim s, steps) from the plant's status lines; keep the whole output in log."""
    with open(log, "w") as f:
        for line in proc.stdout:
            f.write(line)
            m = STATUS.search(line)
            if m and "summary" not in line:
                samples.append((time.monotonic(), float(m.group(1)), int(m.group(2))))


def window_rate(samples: list[tuple[float, float, int]], t0: float, t1: float) -> float:
    """steps/s between the samples nearest simulated times t0 and t1."""
    a = min(samples, key=lambda s: abs(s[1] - t0))
    b = min(samples, key=lambda s: abs(s[1] - t1))
    return (b[2] - a[2]) / (b[0] - a[0]) if b[0] > a[0] else math.nan


def fly(v: Vehicle, sim_seconds: float, plant: subprocess.Popen) -> int:
    """Send the demo profile's commands at their simulated times, cycle after cycle; returns commands sent."""
    n = 0
    cycle = 0
    while plant.poll() is None:
        for t, _what, att, joints, grip in PROFILE:
            due = cycle * CYCLE_S + t
            if due >= sim_seconds - 1.0:
                return n
            while plant.poll() is None:
                a = v.last.get("ATTITUDE")
                if a is not None and a.time_boot_ms * 1e-3 >= due:
                    break
                v.poll(0.05)
            if att is not None:
                v.send(mav.MAVLink_set_attitude_target_message(0, 1, 1, 7 | 64, quat_ned(*att), 0, 0, 0, 0))
                n += 1
            if joints is not None:
                v.command(mav.MAV_CMD_DO_SET_ACTUATOR, math.radians(joints[0]) / math.pi,
                          math.radians(joints[1]) / math.pi, math.nan, math.nan, math.nan, math.nan, 0.0)
                n += 1
            if grip is not None:
                v.command(mav.MAV_CMD_DO_GRIPPER, 1.0, 1.0 if grip == "grab" else 0.0)
                n += 1
        cycle += 1
    return n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-seconds", type=float, default=3600.0, help="simulated seconds to fly (default 3600)")
    ap.add_argument("--realism", choices=("on", "off"), default="on", help="the plant's realism (default on)")
    args = ap.parse_args()
    S = args.sim_seconds
    win = min(60.0, S / 4.0)
    d = Path(tempfile.mkdtemp(prefix="quadarm-soak-"))
    hil_p, gcs_p, api_p, ar, gr = free_ports(5)
    py = sys.executable
    plant = subprocess.Popen([py, "-m", "plant.process", "--port", str(hil_p), "--speed", "max", "--duration", f"{S:g}",
                              "--status-s", "1", "--summary", str(d / "plant.json"), "--realism", args.realism],
                             stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    fcu = subprocess.Popen([py, "-m", "fcu.process", "--plant", f"127.0.0.1:{hil_p}", "--gcs-port", str(gcs_p),
                            "--gcs-remote", str(gr), "--api-port", str(api_p), "--api-remote", str(ar),
                            "--status-s", "0", "--summary", str(d / "fcu.json")], stdout=open(d / "fcu.log", "w"),
                           stderr=subprocess.STDOUT)
    samples: list[tuple[float, float, int]] = []
    reader = threading.Thread(target=read_status, args=(plant, samples, d / "plant.log"), daemon=True)
    reader.start()
    rss0: dict[str, float] = {}
    rss1: dict[str, float] = {}
    try:
        with Vehicle("127.0.0.1", api_p, hil.system_id(0), timeout=60.0) as v:
            while not samples or samples[-1][1] < min(10.0, S / 10):      # warmed up
                v.poll(0.1)
            rss0 = {"plant": rss_mb(plant.pid), "fcu": rss_mb(fcu.pid)}
            print(f"soak: {S:g} s simulated at --speed max (logs in {d}); RSS at start plant {rss0['plant']:.1f} MB, "
                  f"fcu {rss0['fcu']:.1f} MB", flush=True)

            def last_rss() -> None:
                while plant.poll() is None:
                    try:
                        rss1.update(plant=rss_mb(plant.pid), fcu=rss_mb(fcu.pid))
                    except (OSError, ValueError):
                        return
                    time.sleep(0.5)

            threading.Thread(target=last_rss, daemon=True).start()
            cmds = fly(v, S, plant)
        plant.wait()
    finally:
        for pr in (fcu, plant):
            if pr.poll() is None:
                os.kill(pr.pid, signal.SIGTERM)
            pr.wait(30)
        reader.join(5)
    p = json.loads((d / "plant.json").read_text())
    f = json.loads((d / "fcu.json").read_text())
    first = window_rate(samples, samples[0][1], samples[0][1] + win)
    last = window_rate(samples, S - win, S)
    expected = int(round(S / 0.0025))
    lost = expected - p["steps"]
    print(f"soak: {cmds} ground commands sent over {p['wall_s']:.0f} s wall")
    for name in ("plant", "fcu"):
        print(f"  RSS {name}: start {rss0[name]:.1f} MB, end {rss1.get(name, math.nan):.1f} MB, growth "
              f"{rss1.get(name, math.nan) - rss0[name]:+.1f} MB (target < 20)")
    print(f"  steps/s: first {win:g} s {first:.0f}, last {win:g} s {last:.0f}, ratio {last / first:.3f} "
          "(target >= 0.9)")
    print(f"  steps: plant {p['steps']}, fcu {f['steps']}, expected {expected}: lost {lost} (target 0)")
    print("  plant counters: " + json.dumps({k: v for k, v in p.items() if isinstance(v, int | float)}))
    print("  fcu counters: " + json.dumps({k: v for k, v in f.items() if k not in ("process",)}))
    r = p.get("realism") or {}
    print("  plant realism: " + json.dumps(r))
    print(f"  velocity saturations (int16 cm/s): {p['vel_saturated']}; fastest ground speed "
          f"{r.get('ground_speed_max_m_s', math.nan):.1f} m/s" + (" (target 0 with realism on)" if r.get("enabled")
                                                                  else ""))
    ok = (lost == 0 and f["steps"] == p["steps"] and last >= 0.9 * first
          and all(rss1.get(n, math.inf) - rss0[n] < 20.0 for n in rss0)
          and (p["vel_saturated"] == 0 or not r.get("enabled")))
    print("soak: " + ("all targets met" if ok else "TARGET MISSED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
