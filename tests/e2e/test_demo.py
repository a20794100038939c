"""The README's main job: `gcs demo` flies its profile over MAVLink with no other flags than free ports."""

from __future__ import annotations

import sys
from pathlib import Path

GCS = str(Path(sys.executable).parent / "gcs")
RERUN = str(Path(sys.executable).parent / "rerun")


def test_gcs_demo_flies_the_profile_and_writes_its_recording(tmp_path, procs):
    # GIVEN free ports (the defaults are the standard ones, which a user's QGroundControl may hold)
    # WHEN the demo flies at --speed max from a fresh working directory
    r = procs.run([GCS, "demo", "--speed", "max", *procs.port_flags()], cwd=tmp_path, timeout=240)
    # THEN it exits 0 with the per-segment summary and both processes exited cleanly
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert "Traceback" not in out + r.stderr
    for what in ("roll +10 deg", "grab the 0.3 kg payload", "release, arm home", "overall attitude RMS"):
        assert what in out, what
    assert "processes exited {'fcu': 0, 'plant': 0}" in out
    # AND it flew the default controller, the robust law, selected over the wire
    assert "controller: robust (the sliding-mode control on the whole AB model" in out
    assert "(PARAM_SET NN_ENABLE 0, echoed 0; CTL_MODE 1, echoed 1)" in out
    # AND the recording it announces is one verified file
    rrd = tmp_path / "quadarm-demo.rrd"
    assert rrd.exists() and str(rrd) in out
    assert not list(tmp_path.glob("quadarm-demo.*.rrd")), "parts left behind"
    v = procs.run([RERUN, "rrd", "verify", str(rrd)])
    assert v.returncode == 0, v.stdout + v.stderr
