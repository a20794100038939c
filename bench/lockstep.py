"""Lockstep throughput: (a) no-physics echo pair, (b) plant + fcu, (c) plant + fcu both logging rerun to files,
(d) plant + fcu with plant realism on (drag, wind, sensor noise: a ground-tool flight's default).

Run: `python bench/lockstep.py [--seconds S]`. Prints steps/s of each, then `rrd ratio: c/b` (rate with `--rrd`
on both processes over the rate without), `realism ratio: d/b`, and ends with `ratio: b/a`. (b) and (c) fly the
thesis' clean plant (`--realism off`), as they did before the realism existed.
Targets: (b) >= 4,000 steps/s (10x real time: `gcs case` and the tests fly over the wire) on a 2-core machine,
ratio >= 0.5 (the physics and the control at least as costly as the transport, no more); rrd ratio >= 0.9
(recording costs at most a tenth of the rate).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from plant.hil import contract as hil  # noqa: E402
from plant.hil import messages as hilmsg  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.runtime.link import Link  # noqa: E402
from plant.runtime.pacing import SPIN_S  # noqa: E402
from plant.state import initial_state  # noqa: E402


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def echo_plant(port: int, steps: int) -> None:
    """The plant's loop without physics: encode a measurement, send, wait for the answer, decode it."""
    model = default_model()
    x = initial_state(model)
    link = Link(("127.0.0.1", port), 1, hil.COMP_PLANT, lean=True)
    while True:
        frames, addr = link.recv(1.0)
        if any(m.get_type() == "HEARTBEAT" for m in frames):
            break
    t0 = None
    for k in range(steps + 200):
        if k == 200:
            t0 = time.perf_counter()
        t_us = k * 2500
        data = hilmsg.encode_measurement(link.mav, hil.measure(x, t_us, model.n_links))
        link.send(data, addr)
        while True:
            frames, a = link.recv(0.05, SPIN_S)
            if a is None:
                link.send(data, addr)
                continue
            ans = [m for m in frames if m.get_type() == "HIL_ACTUATOR_CONTROLS" and m.time_usec == t_us]
            if ans:
                hil.decode_controls(hilmsg.decode_controls_msg(ans[0])[1], model.n_links)
                break
    print(json.dumps({"steps_per_s": steps / (time.perf_counter() - t0)}), flush=True)


def echo_fcu(port: int) -> None:
    """The fcu's loop without control: decode the three frames, answer zeros with the same time_usec.

    The fcu's transport work, all of it: the parse, `decode_measurement`, `encode_controls_msg`, the send. (The
    conversion to the thesis' frames is part of the fcu's control call, `fcu.controller.wire_step`.)
    """
    link = Link(("127.0.0.1", 0), 1, hil.COMP_FCU, lean=True)
    link.send(hilmsg.pack(link.mav, link.mav.heartbeat_encode(2, 0, 0, 0, 0)), ("127.0.0.1", port))
    zeros = hil.controls(np.zeros(4), np.zeros(2), False)
    last = 0.0
    while True:
        frames, addr = link.recv(2.0, SPIN_S if time.perf_counter() - last < 0.001 else 0.0)
        if addr is None:
            return
        last = time.perf_counter()
        by = {m.get_type(): m for m in frames}
        if all(t in by for t in hilmsg.FRAME_TYPES):
            m = hilmsg.decode_measurement(by["HIL_SENSOR"], by["HIL_STATE_QUATERNION"], by["DEBUG_FLOAT_ARRAY"], 2)
            link.send(hilmsg.encode_controls_msg(link.mav, m.time_us, zeros, True), addr)


def run_echo(seconds: float) -> float:
    port = free_port()
    steps = int(seconds * 8000)
    py = sys.executable
    p = subprocess.Popen([py, __file__, "--role", "echo-plant", "--port", str(port), "--steps", str(steps)],
                         stdout=subprocess.PIPE, text=True)
    time.sleep(0.5)
    f = subprocess.Popen([py, __file__, "--role", "echo-fcu", "--port", str(port)])
    try:
        out = p.communicate(timeout=120)[0]
    finally:
        for pr in (p, f):
            if pr.poll() is None:
                os.kill(pr.pid, signal.SIGTERM)
            pr.wait(10)
    return json.loads(out.strip().splitlines()[-1])["steps_per_s"]


def run_real(seconds: float, rrd: bool = False, realism: str = "off") -> float:
    """Steady steps/s of plant + fcu at --speed max; rrd: both log rerun to a file each (as `gcs` runs them);
    realism: the plant's --realism."""
    sim_s = seconds * 10.0 + 1.0
    hil_p, gcs_p, api_p, rem_a, rem_g = (free_port() for _ in range(5))
    d = tempfile.mkdtemp(prefix="quadarm-bench-")
    summary = os.path.join(d, "plant.json")
    log = ["--recording-id", "bench", "--rrd-no-footer"] if rrd else []
    py = sys.executable
    p = subprocess.Popen([py, "-m", "plant.process", "--port", str(hil_p), "--speed", "max", "--duration",
                          f"{sim_s:g}", "--summary", summary, "--status-s", "0", "--realism", realism,
                          *(log + ["--rrd", os.path.join(d, "plant.rrd")] if rrd else [])],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL if rrd else None)
    time.sleep(0.3)
    f = subprocess.Popen([py, "-m", "fcu.process", "--plant", f"127.0.0.1:{hil_p}", "--gcs-port", str(gcs_p),
                          "--api-port", str(api_p), "--api-remote", str(rem_a), "--gcs-remote", str(rem_g),
                          "--status-s", "0", *(log + ["--rrd", os.path.join(d, "fcu.rrd")] if rrd else [])],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL if rrd else None)
    try:
        p.wait(timeout=300)
    finally:
        for pr in (f, p):
            if pr.poll() is None:
                os.kill(pr.pid, signal.SIGTERM)
            pr.wait(10)
    with open(summary) as fh:
        return json.load(fh)["steps_per_s_steady"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="approximate wall seconds per measurement")
    ap.add_argument("--repeats", type=int, default=5,
                    help="(a), (b) and (c) are measured this many times, interleaved; the best of each is printed "
                         "(a shared machine's other load only ever slows a run down)")
    ap.add_argument("--role", choices=("echo-plant", "echo-fcu"), help=argparse.SUPPRESS)
    ap.add_argument("--port", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "echo-plant":
        echo_plant(args.port, args.steps)
        return 0
    if args.role == "echo-fcu":
        echo_fcu(args.port)
        return 0
    as_, bs, cs, ds = [], [], [], []
    for _ in range(max(1, args.repeats)):               # interleaved, so slow phases of the machine hit all four
        as_.append(run_echo(args.seconds))
        bs.append(run_real(args.seconds))
        cs.append(run_real(args.seconds, rrd=True))
        ds.append(run_real(args.seconds, realism="on"))
    a, b, c, d = max(as_), max(bs), max(cs), max(ds)
    print(f"(a) echo pair, no physics:          {a:8.0f} steps/s (best of {len(as_)}: "
          f"{', '.join(f'{v:.0f}' for v in as_)})")
    print(f"(b) plant + fcu at --speed max:     {b:8.0f} steps/s ({b * 0.0025:.1f}x real time; target 4000)")
    print(f"(c) the same with --rrd on both:    {c:8.0f} steps/s (rerun logging to a file in each process; "
          f"best of {len(cs)}: {', '.join(f'{v:.0f}' for v in cs)}; without: {', '.join(f'{v:.0f}' for v in bs)})")
    print(f"(d) with plant realism on:          {d:8.0f} steps/s (best of {len(ds)}: "
          f"{', '.join(f'{v:.0f}' for v in ds)})")
    print(f"rrd ratio: rate_with_rrd / rate_without = {c / b:.2f} (target 0.9)")
    print(f"realism ratio: rate_with_realism / rate_without = {d / b:.2f}")
    print(f"ratio: {b / a:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
