"""After kill -9 of the fcu, its .tlog and .rrd written so far are readable; the .tlog up to the last second."""

from __future__ import annotations

import os

import pytest
from hardproc import fly_until, procs, sim_time  # noqa: F401
from pymavlink import mavutil
from rerun.chunk import RrdReader

from plant import rrlog

os.environ.setdefault("MAVLINK20", "1")


def _tlog_last_ms(path) -> int:
    m = mavutil.mavlink_connection(str(path), dialect="common")
    last = -1
    while (msg := m.recv_match(type="ATTITUDE")) is not None:
        last = max(last, msg.time_boot_ms)
    return last




@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_fcu_killed_its_tlog_is_readable_to_the_last_second(procs, tmp_path):  # noqa: F811
    tlog, rrd = tmp_path / "fcu.tlog", tmp_path / "fcu.rrd"
    procs.plant("--speed", "1")
    fcu, _ = procs.fcu("--tlog", str(tlog), "--rrd", str(rrd), "--rrd-no-footer")
    with procs.vehicle() as v:
        # GIVEN the fcu recording for 7 s of flight
        fly_until(v, 7.0)
        t_kill = sim_time(v)
        # WHEN it is killed with SIGKILL
        procs.kill9(fcu)
    # THEN pymavlink reads the .tlog to within a second of the kill
    last_ms = _tlog_last_ms(tlog)
    assert last_ms >= (t_kill - 1.0) * 1000, (last_ms, t_kill)
    # AND rerun reads the .rrd (no footer) chunk by chunk: every batch written before the kill is there
    n = sum(ch.num_rows for ch in RrdReader(str(rrd)).stream()
            if ch.entity_path == rrlog.euler_path("roll", rrlog.CMD) and not ch.is_static)
    assert n >= rrlog.FILE_BATCH
    print(f"fcu killed at t={t_kill:.2f} s: tlog to {last_ms / 1000:.2f} s, rrd {n} rows ({n * 0.0025:.2f} s)")


@pytest.mark.xfail(strict=True, reason="rrlog batches FILE_BATCH rows (5 s simulated) per file write: a kill -9 "
                   "loses up to the last batch; needs a wall-clock flush for file sinks (plant/rrlog.py)")
@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_fcu_killed_its_rrd_is_readable_to_the_last_second(procs, tmp_path):  # noqa: F811
    rrd = tmp_path / "fcu.rrd"
    procs.plant("--speed", "1")
    fcu, _ = procs.fcu("--rrd", str(rrd), "--rrd-no-footer")
    with procs.vehicle() as v:
        fly_until(v, 8.0)
        t_kill = sim_time(v)
        procs.kill9(fcu)
    n = sum(ch.num_rows for ch in RrdReader(str(rrd)).stream()
            if ch.entity_path == rrlog.euler_path("roll", rrlog.CMD) and not ch.is_static)
    assert n * 0.0025 >= t_kill - 1.0, (n, t_kill)
