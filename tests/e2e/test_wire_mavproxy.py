"""MAVProxy against the real fcu (opt-in: MAVProxy's install is ~1 GB, so CI does not have it).

Run with `QUADARM_MAVPROXY=/path/to/mavproxy.py pytest tests/e2e/test_wire_mavproxy.py` (a `pip install --no-deps
MAVProxy` beside pymavlink, pyserial and numpy is enough for the console).
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import threading
import time

import numpy as np
import pytest

from gcs.client import Vehicle

MAVPROXY = os.environ.get("QUADARM_MAVPROXY") or shutil.which("mavproxy.py")
pytestmark = pytest.mark.skipif(not MAVPROXY, reason="MAVProxy not installed (opt-in: set QUADARM_MAVPROXY)")


def test_mavproxy_heartbeat_params_set_and_attitude(tmp_path, procs):
    pair = procs.pair(plant_args=["--status-s", "0"], fcu_args=["--status-s", "0"])
    try:
        # MAVProxy first asks for "@PARAM/param.pck" over MAVLink FTP; the fcu has no files and says so at once
        # (NAK, file not found), so MAVProxy falls back to PARAM_REQUEST_LIST without its ~10 s FTP timeout
        t0 = time.monotonic()
        p, _ = procs.start("mavproxy", [MAVPROXY, f"--master=udpout:127.0.0.1:{pair.ports.gcs}"],  # the README's
                           capture=True, cwd=tmp_path, stdin=subprocess.PIPE)
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(ln) for ln in p.stdout], daemon=True).start()
        out: list[str] = []

        def until(pattern: str, deadline_s: float) -> float | None:
            end = time.monotonic() + deadline_s
            while time.monotonic() < end:
                try:
                    ln = lines.get(timeout=0.2)
                except queue.Empty:
                    continue
                out.append(ln)
                if re.search(pattern, ln):
                    return time.monotonic() - t0
            return None

        try:
            t_params = until(r"Received \d+ parameters", 30.0)
            for command in ("param set SMC_EPS 0.06", "param show SMC_EPS", "status ATTITUDE"):
                p.stdin.write(command + "\n")
                p.stdin.flush()
                time.sleep(1.5)
            until(r"ATTITUDE \{", 5.0)
        finally:
            if p.poll() is None:
                procs.kill9(p)
        text = "".join(out)
        print(f"MAVProxy had every parameter {t_params} s after it started")
        assert "Detected vehicle 1:1" in text
        # a fresh MAVProxy takes 2-4 s to load its modules; the FTP timeout alone would add ~10 s
        assert t_params is not None and t_params < 9.0, t_params
        with Vehicle("127.0.0.1", pair.ports.api, 1) as v:
            n = len(v.param_list())
            assert f"Received {n} parameters" in text
            assert "ATTITUDE {" in text
            assert v.param_get("SMC_EPS") == np.float32(0.06)
    finally:
        assert pair.stop() == {"fcu": 0, "plant": 0}
