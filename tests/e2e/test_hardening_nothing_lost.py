"""After kill -9 of the fcu, the plant or gcs, the .tlog and .rrd written so far are readable to the last second."""

from __future__ import annotations

import os
import time

import pytest
from pymavlink import mavutil
from rerun.chunk import RrdReader
from rrdread import read_rows
from watch import fly_until, sim_time, wait_line

from gcs.viewer import rerun_exe
from plant.runtime import rrnames as rn

os.environ.setdefault("MAVLINK20", "1")


def _tlog_last_ms(path) -> int:
    m = mavutil.mavlink_connection(str(path), dialect="common")
    last = -1
    while (msg := m.recv_match(type="ATTITUDE")) is not None:
        last = max(last, msg.time_boot_ms)
    return last




@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_fcu_killed_its_tlog_is_readable_to_the_last_second(procs, tmp_path):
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
            if ch.entity_path == rn.euler_path("roll", rn.CMD) and not ch.is_static)
    assert n * 0.0025 >= t_kill - 2.0, (n, t_kill)     # batches are at most FLUSH_S = 0.5 s wall old at --speed 1
    print(f"fcu killed at t={t_kill:.2f} s: tlog to {last_ms / 1000:.2f} s, rrd {n} rows ({n * 0.0025:.2f} s)")


def _rrd_last_s(path, entity: str) -> float:
    """The last sim time (s) of entity's rows in a recording (footerless: streamed chunk by chunk); -1 if none."""
    rows, _, _ = read_rows(path)
    return float(rows[entity].t_ns[-1]) * 1e-9 if entity in rows else -1.0


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
@pytest.mark.parametrize("victim", ["fcu", "plant"])
def test_killed_process_rrd_is_readable_to_the_last_second(procs, tmp_path, victim):
    # GIVEN plant and fcu at real time, the victim recording to a footerless .rrd (as under gcs)
    rrd = tmp_path / f"{victim}.rrd"
    rec = ("--rrd", str(rrd), "--rrd-no-footer")
    plant, _ = procs.plant("--speed", "1", *(rec if victim == "plant" else ()))
    fcu, _ = procs.fcu(*(rec if victim == "fcu" else ()))
    with procs.vehicle() as v:
        fly_until(v, 6.0)
        t_kill = sim_time(v)
        # WHEN it is killed with SIGKILL
        procs.kill9(fcu if victim == "fcu" else plant)
    # THEN rerun reads its recording to within a second of the kill (a batch is flushed once its oldest row is
    # FLUSH_S wall / FLUSH_SIM_S sim old, and rr.flush puts it in the file descriptor, which survives the process)
    entity = rn.euler_path("roll", rn.CMD if victim == "fcu" else rn.TRUE)
    last = _rrd_last_s(rrd, entity)
    print(f"{victim} killed at t={t_kill:.2f} s: its rrd holds {entity} to {last:.2f} s "
          f"({t_kill - last:.2f} s lost)")
    assert last >= t_kill - 1.0, (last, t_kill)


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        return [int(c) for c in f.read().split()]


def _running(pid: int) -> bool:
    """Whether pid is alive and not a zombie (an orphan's zombie may linger if init does not reap it)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_gcs_killed_its_parts_and_tlog_are_readable_to_the_last_second(procs, tmp_path):
    # GIVEN `gcs sitl --rrd F --tlog T` flying at real time (plant and fcu write their parts, gcs its telemetry)
    rrd, tlog = tmp_path / "run.rrd", tmp_path / "run.tlog"
    gcs, out = procs.gcs_cmd("sitl", "--speed", "1", "--rrd", str(rrd), "--tlog", str(tlog))
    assert wait_line(out, r"vehicle 1 up", 90.0) is not None, out.read_text()
    children = _children(gcs.pid)
    procs.adopt(*children)                      # stopped by PID in teardown too, should they outlive gcs
    # AND it told the user at start how to merge the parts should it be killed
    assert "rerun rrd merge --continue-on-error" in out.read_text()
    parts = [rrd.with_name(f"run.{p}.rrd") for p in ("plant", "fcu", "gcs")]
    while _tlog_last_ms(tlog) < 5000:
        assert gcs.poll() is None, out.read_text()
        time.sleep(0.2)
    # WHEN gcs is killed with SIGKILL (no merge, no clean-up of its own)
    t_before = _tlog_last_ms(tlog) * 1e-3
    procs.kill9(gcs)
    # THEN plant and fcu got SIGTERM from the kernel (PR_SET_PDEATHSIG) and stopped, closing their parts
    for pid in children:
        end = time.monotonic() + 20.0
        while _running(pid):
            assert time.monotonic() < end, f"child {pid} still running after gcs was killed"
            time.sleep(0.05)
    t_end = _rrd_last_s(parts[0], rn.euler_path("roll", rn.TRUE))    # the plant's last step: the kill
    assert t_before <= t_end < t_before + 2.0, (t_before, t_end)
    # AND every part and the .tlog read back to within a second of the kill; gcs' part has its telemetry
    got = {"tlog": _tlog_last_ms(tlog) * 1e-3,
           "fcu part": _rrd_last_s(parts[1], rn.euler_path("roll", rn.CMD)),
           "gcs part": _rrd_last_s(parts[2], rn.euler_path("roll", rn.MAV))}
    print(f"gcs killed at t={t_end:.2f} s: " + ", ".join(f"{k} to {v:.2f} s ({t_end - v:.2f} s lost)"
                                                          for k, v in got.items()))
    for k, v in got.items():
        assert v >= t_end - 1.0, (k, v, t_end)
    # AND what the user gets: the unmerged parts merge with `rerun rrd merge` into one readable file
    merged = tmp_path / "merged.rrd"
    r = procs.run([rerun_exe(), "rrd", "merge", "--continue-on-error", *map(str, parts), "-o", str(merged)])
    assert r.returncode == 0, r.stderr
    rows, _, _ = read_rows(merged)
    for e in (rn.euler_path("roll", leaf) for leaf in (rn.TRUE, rn.CMD, rn.MAV)):
        assert rows[e].t_ns.size > 0, e
