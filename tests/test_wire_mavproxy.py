"""MAVProxy against the real fcu (opt-in: MAVProxy's install is ~1 GB, so CI does not have it).

Run with `QUADARM_MAVPROXY=/path/to/mavproxy.py pytest tests/test_wire_mavproxy.py` (a `pip install --no-deps
MAVProxy` beside pymavlink, pyserial and numpy is enough for the console).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time

import numpy as np
import pytest
from wireproc import start_pair

from gcs.client import Vehicle

MAVPROXY = os.environ.get("QUADARM_MAVPROXY") or shutil.which("mavproxy.py")
pytestmark = pytest.mark.skipif(not MAVPROXY, reason="MAVProxy not installed (opt-in: set QUADARM_MAVPROXY)")


def test_mavproxy_heartbeat_params_set_and_attitude(tmp_path):
    pair = start_pair(tmp_path, plant_args=["--status-s", "0"], fcu_args=["--status-s", "0"])
    try:
        # MAVProxy first tries a MAVLink-FTP parameter download (not served: it times out after ~10 s) and then
        # falls back to PARAM_REQUEST_LIST; the commands are typed after that.
        p = subprocess.Popen([MAVPROXY, f"--master=udpin:127.0.0.1:{pair.ports.gcs_remote}"], cwd=tmp_path,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            time.sleep(18.0)
            for command in ("param set SMC_EPS 0.06", "param show SMC_EPS", "status ATTITUDE"):
                p.stdin.write(command + "\n")
                p.stdin.flush()
                time.sleep(1.5)
            out, _ = p.communicate(timeout=20)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait(5)
        assert "Detected vehicle 1:1" in out
        with Vehicle("127.0.0.1", pair.ports.api, 1) as v:
            n = len(v.param_list())
            assert f"Received {n} parameters" in out
            assert "ATTITUDE {" in out
            assert v.param_get("SMC_EPS") == np.float32(0.06)
    finally:
        assert pair.stop() == {"fcu": 0, "plant": 0}
