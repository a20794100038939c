"""Real-time pacing at --speed 1, SYS_STATUS load, and the wall time of `gcs send-attitude 10 10 0`.

Run: `python bench/realtime.py [--seconds 60]`. Starts a plant + fcu pair on free ports at --speed 1 and
- samples ATTITUDE.time_boot_ms (simulated time) against the wall clock for --seconds: prints the largest
  deviation of (sim - sim0) from (wall - wall0) (target: within 10 ms over 60 s);
- reads SYS_STATUS.load (the control step's compute time / 2.5 ms) and prints it beside the controller's
  own per-step time measured in this process (fcu.controller, same gains);
- times `gcs send-attitude 10 10 0` as a user runs it, five times (target: <= 1.5 s wall).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from wireproc import start_pair  # noqa: E402

from fcu.controller import Controller, level_target  # noqa: E402
from fcu.params import defaults, gains_from_params  # noqa: E402
from gcs.client import Vehicle  # noqa: E402
from plant.hil import measure  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.state import initial_state  # noqa: E402

GCS = str(Path(sys.executable).parent / "gcs")


def control_step_us() -> float:
    """Best mean µs of one control step of the core, in this process."""
    model = default_model()
    ctl = Controller(gains_from_params(defaults()))
    meas = measure(initial_state(model), 0, model.n_links).core()
    tgt = level_target()
    for _ in range(200):
        ctl.step(meas, tgt)
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(2000):
            ctl.step(meas, tgt)
        best = min(best, (time.perf_counter() - t0) / 2000)
    return best * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="how long to watch the pacing (wall s)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadarm-rt-") as d:
        pair = start_pair(Path(d), plant_args=["--speed", "1", "--status-s", "0"], fcu_args=["--status-s", "0"])
        try:
            with Vehicle("127.0.0.1", pair.ports.api, 1) as v:
                # pacing: skip the first 2 s (start-up), then compare clocks
                v.wait_for(lambda m: m.get_type() == "ATTITUDE" and m.time_boot_ms > 2000, 10.0)
                first = v.wait_for(lambda m: m.get_type() == "ATTITUDE", 2.0)
                sim0, wall0 = first.time_boot_ms * 1e-3, time.monotonic()
                dev, loads = [], []
                end = wall0 + args.seconds
                while time.monotonic() < end:
                    for m in v.poll(0.05):
                        if m.get_type() == "ATTITUDE":
                            dev.append((m.time_boot_ms * 1e-3 - sim0) - (time.monotonic() - wall0))
                        elif m.get_type() == "SYS_STATUS":
                            loads.append(m.load / 1000.0)
            dev_ms = np.abs(np.array(dev)) * 1e3
            print(f"pacing at --speed 1 over {args.seconds:.0f} s: max |sim - wall| deviation {dev_ms.max():.2f} ms "
                  f"(median {np.median(dev_ms):.2f} ms, {len(dev)} ATTITUDE samples; target <= 10 ms)")
            hot = control_step_us()
            print(f"SYS_STATUS load: median {np.median(loads) * 100:.2f} % of the 2.5 ms step "
                  f"({len(loads)} samples, the fcu timing its own control step between sleeps: cold caches); "
                  f"the same core in a hot loop here: {hot:.1f} µs = {hot / 2500 * 100:.2f} %")
            walls = []
            for _ in range(5):
                t0 = time.perf_counter()
                r = subprocess.run([GCS, "send-attitude", "10", "10", "0", "--port", str(pair.ports.api)],
                                   capture_output=True, text=True, timeout=30)
                walls.append(time.perf_counter() - t0)
                if r.returncode != 0:
                    print(r.stderr)
            print(f"gcs send-attitude 10 10 0: {min(walls):.2f} s best, {np.median(walls):.2f} s median wall "
                  "(target <= 1.5 s)")
        finally:
            pair.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
