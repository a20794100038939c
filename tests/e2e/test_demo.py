"""The README's main job: `gcs demo` flies its profile over MAVLink with no other flags than free ports."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from gcs import demo

GCS = str(Path(sys.executable).parent / "gcs")
RERUN = str(Path(sys.executable).parent / "rerun")


def test_gcs_demo_flies_the_profile_and_writes_its_recording(tmp_path, procs):
    # GIVEN free ports (the defaults are the standard ones, which a user's QGroundControl may hold)
    # WHEN the demo flies at --speed max from a fresh working directory
    r = procs.run([GCS, "demo", "--speed", "max", *procs.port_flags()], cwd=tmp_path, timeout=600)
    # THEN it exits 0 with the per-segment summary and both processes exited cleanly
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert "Traceback" not in out + r.stderr
    for what in ("roll +10 deg", "grab the 0.3 kg payload", "release, arm home", "overall attitude RMS"):
        assert what in out, what
    assert "processes exited {'fcu': 0, 'plant': 0}" in out
    # AND it flew the default controller, the robust law, and says so plainly: no project history, no merge advice
    # before anything flies
    assert "flying the ~30 s profile with the robust controller" in out
    assert not re.search(r"issue|#\d|kill -9|rrd merge|PARAM_SET", out), out
    # AND each segment's RMS stands beside its bound (the clean plant's, x 1.5 and at least +0.5 deg) with a verdict
    rows = re.findall(r"^\s+\d+-\d+\s+.+?\s(\d+\.\d+) / +(\d+\.\d+) (ok|high)\s+(\d+\.\d+) / +(\d+\.\d+) (ok|high)\s*$",
                      out, re.M)
    assert len(rows) == len(demo.PROFILE) - 1, out
    for att, b, v, q, bq, vq in rows:
        assert v == ("ok" if float(att) <= float(b) else "high") and vq == ("ok" if float(q) <= float(bq) else "high")
    assert re.search(r"bound: the clean plant's RMS .* (\d+) of \1 segments within it", out), out
    # AND the recording it announces is one verified file
    rrd = tmp_path / "quadarm-demo.rrd"
    assert rrd.exists() and str(rrd) in out
    assert not list(tmp_path.glob("quadarm-demo.*.rrd")), "parts left behind"
    v = procs.run([RERUN, "rrd", "verify", str(rrd)])
    assert v.returncode == 0, v.stdout + v.stderr
