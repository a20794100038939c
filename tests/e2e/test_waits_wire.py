"""`gcs demo` and `gcs.sitl.Pair` with their own children compiling (simulated: $QUADARM_SIMULATE_COMPILE_S makes
each child behave as one compile of that many seconds), and the fcu saying it runs behind real time."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from gcs.cli import UserError
from plant.runtime import compiling


def _gcs() -> str:
    import sys
    return str(Path(sys.executable).parent / "gcs")


def test_a_pair_that_is_still_compiling_at_its_limit_says_so_and_never_blames_gcs_sitl(procs, monkeypatch, capsys):
    # GIVEN children that compile for a minute
    monkeypatch.setenv(compiling.SIMULATE_ENV, "60")
    # WHEN the pair waits for them for 6 s only
    with pytest.raises(UserError) as e:
        procs.pair(wait_s=6.0)
    err = capsys.readouterr().err
    # THEN it said while waiting what compiled, in which process, with the time
    assert "gcs: compiling the kernels (a first run after an install or an update" in err, err
    assert "plant plant (simulated compile)" in err and "fcu fcu (simulated compile)" in err, err
    # AND its refusal says its own children were still compiling, not that a `gcs sitl` is missing
    msg = str(e.value)
    assert "was still compiling" in msg and "did not come up" in msg, msg
    assert "gcs sitl" not in msg and "start one" not in msg, msg
    # AND both children were stopped
    assert all(p.poll() is not None for p in procs.running)


def test_the_demo_waits_for_its_compiling_children_flies_and_leaves_no_temp_folder(procs, tmp_path):
    # GIVEN a first run: the demo's plant and fcu compile for 8 s before they answer; temp files go to tmp/
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    rrd = tmp_path / "demo.rrd"
    env = {**os.environ, compiling.SIMULATE_ENV: "8", "TMPDIR": str(tmp)}
    # WHEN `gcs demo` runs
    r = procs.run([_gcs(), "demo", "--speed", "max", "--rrd", str(rrd), *procs.port_flags()], timeout=600,
                  env=env)
    out = r.stdout + r.stderr
    # THEN it waited, saying what compiled and for how long, and flew
    assert r.returncode == 0, out
    assert "gcs demo: compiling the kernels" in r.stderr and "(simulated compile)" in r.stderr, r.stderr
    assert "gcs demo: kernels compiled in" in r.stderr, r.stderr
    assert "start one with" not in out and "overall attitude RMS" in r.stdout, out
    assert rrd.exists() and f"recording: {rrd.resolve()}" in r.stdout
    # AND it left nothing in the temporary directory (its log folder was deleted after the good flight)
    assert sorted(p.name for p in tmp.iterdir()) == [], list(tmp.iterdir())


def test_a_demo_interrupted_while_compiling_writes_no_recording(procs, tmp_path):
    # GIVEN a demo whose children compile for two minutes, recording to demo.rrd
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    rrd = tmp_path / "demo.rrd"
    env = {**os.environ, compiling.SIMULATE_ENV: "120", "TMPDIR": str(tmp)}
    p, log = procs.start("gcs_demo", [_gcs(), "demo", "--rrd", str(rrd), *procs.port_flags()], group=True, env=env)
    end = time.monotonic() + 120
    while "compiling the kernels" not in log.read_text() and time.monotonic() < end and p.poll() is None:
        time.sleep(0.2)
    assert "compiling the kernels" in log.read_text(), log.read_text()
    # WHEN the user presses Ctrl-C while it compiles
    code = procs.interrupt(p, group=True, timeout=60)
    text = log.read_text()
    # THEN it stops, and no recording stands for the flight that never happened: no file, no parts, not announced
    assert code == 130, text
    assert not rrd.exists() and not list(tmp_path.glob("demo*.rrd")), list(tmp_path.iterdir())
    assert "recording:" not in text, text
    # AND no temporary folder is left behind
    assert list(tmp.iterdir()) == [], list(tmp.iterdir())


def test_the_fcu_says_over_the_wire_when_the_vehicle_runs_behind_the_asked_speed(procs):
    # GIVEN a pair asked for 1000x real time, far more than any machine flies
    procs.pair(plant_args=["--speed", "1000", "--status-s", "0"], fcu_args=["--status-s", "0"])
    v = procs.vehicle()
    try:
        # WHEN a ground tool listens for 30 s
        end = time.monotonic() + 30
        slow = []
        while not slow and time.monotonic() < end:
            v.poll(0.2)
            slow = [s for s in v.statustexts if s.startswith("running at")]
    finally:
        v.close()
    # THEN the fcu said, as a STATUSTEXT, how fast it really runs against what was asked
    assert slow and slow[0].endswith(", not 1000x: the machine is busy"), v.statustexts
    # AND on its console too
    fcu_log = next(p for p in procs.logs if p.name == "fcu.log").read_text()
    assert "fcu: t=" in fcu_log and slow[0] in fcu_log, fcu_log
