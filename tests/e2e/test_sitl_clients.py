"""What the docs tell a user to attach to a `gcs sitl` works as written: the README's MAVProxy endpoint (the same as
the banner's) and docs/examples/mavsdk_attitude.py, the complete MAVSDK 4.x example."""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

import pytest
from watch import wait_line

from fcu.ground.contract import Ports

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "mavsdk_attitude.py"
BANNER = r"vehicle 1 up, flying .* MAVProxy: mavproxy\.py --master=(\S+);"


def readme_mavproxy_master() -> str:
    line = next(ln for ln in (ROOT / "README.md").read_text().splitlines() if ln.startswith("- **MAVProxy**"))
    return re.search(r"--master=([^`\s]+)", line)[1]


@pytest.fixture(scope="module")
def sitl(module_procs):
    """`gcs sitl` as a user starts it (on free ports): its banner's MAVProxy endpoint."""
    proc, log = module_procs.gcs_cmd("sitl")
    seen = wait_line(log, BANNER, 300.0)
    assert seen is not None, log.read_text()
    yield seen[0][1]
    assert module_procs.interrupt(proc) == 0


def test_the_readme_and_the_banner_give_the_same_mavproxy_endpoint(sitl, module_procs) -> None:
    # THEN both say udpout to the fcu's ground-tool port (18570 + N: the fcu answers whoever sends there, beside
    # QGroundControl on 14550): the README for instance 0, the banner for the ports this vehicle has
    assert readme_mavproxy_master() == f"udpout:127.0.0.1:{Ports.of(0).gcs}" == "udpout:127.0.0.1:18570"
    assert sitl == f"udpout:127.0.0.1:{module_procs.gcs}"


def test_pymavlink_on_the_banners_endpoint_gets_a_heartbeat(sitl, module_procs) -> None:
    # GIVEN pymavlink (MAVLink 2) connecting with the banner's string, as MAVProxy's --master takes it
    code = ("import json, sys, time\nfrom pymavlink import mavutil\n"
            "c = mavutil.mavlink_connection(sys.argv[1], source_system=255)\n"
            "end = time.monotonic() + 20\nhb = None\n"
            "while hb is None and time.monotonic() < end:\n"
            "    c.mav.heartbeat_send(6, 8, 0, 0, 0)\n"
            "    hb = c.recv_match(type='HEARTBEAT', blocking=True, timeout=1)\n"
            "print(json.dumps(None if hb is None else [hb.get_srcSystem(), hb.get_srcComponent(), hb.type]))\n")
    r = module_procs.run([sys.executable, "-c", code, sitl], timeout=60, env={**os.environ, "MAVLINK20": "1"})
    assert r.returncode == 0, r.stdout + r.stderr
    # THEN the vehicle's heartbeat arrives: system 1, component 1 (the autopilot), a quadrotor
    assert json.loads(r.stdout.splitlines()[-1]) == [1, 1, 2]


def test_the_mavsdk_example_runs_as_the_docs_say(sitl, module_procs) -> None:
    pytest.importorskip("mavsdk")
    # GIVEN the example file of docs/mavsdk.md WHEN it runs against the vehicle's API stream port
    r = module_procs.run([sys.executable, str(EXAMPLE), "--connect", f"udpin://127.0.0.1:{module_procs.api_remote}"],
                         timeout=240)
    out = r.stdout
    assert r.returncode == 0, out + r.stderr
    # THEN it connects, reads a float and an integer parameter (gcs sitl flies the robust law: CTL_MODE 1), holds
    # the OFFBOARD attitude it asked for within 1.5 deg, and stops
    assert "connected: system 1" in out and "parameters: SMC_EPS = 0.05, CTL_MODE = 1" in out, out
    roll, pitch = (float(x) for x in re.findall(r"attitude: roll (\S+) pitch (\S+)", out)[-1])
    assert abs(roll - 6.0) <= 1.5 and abs(pitch + 4.0) <= 1.5, out
    assert out.rstrip().endswith("offboard: stopped (Hold)"), out
    # AND the doc shows this very file
    doc = (ROOT / "docs" / "mavsdk.md").read_text()
    assert EXAMPLE.read_text().strip() in doc
