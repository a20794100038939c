"""Recordings of the real processes: one merged .rrd per run, full-rate truth = the plant's file, kills survived."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from rrdread import read_rows, scalars
from tlogread import read_tlog

from fcu.record import control_series
from plant.dynamics import DT_US
from plant.frames import euler_rows
from plant.hil import contract as hil
from plant.model import default_model
from plant.runtime import rrnames as rn
from plant.sim.record import truth_series
from plant.sim.trajectory import header_rows, read_trajectory
from plant.state import Layout

BIN = Path(sys.executable).parent
RERUN = str(BIN / "rerun")
WAIT_S = 120.0                   # the longest a test waits for a process to get somewhere (not a timing check)


def verify(procs, path: Path) -> None:
    r = procs.run([RERUN, "rrd", "verify", str(path)])
    assert r.returncode == 0, r.stderr


def merge(procs, parts: list[Path], out: Path) -> Path:
    procs.run([RERUN, "rrd", "merge", "--continue-on-error", *map(str, parts), "-o", str(out)], check=True)
    return out


def wait_until(cond, what: str, timeout_s: float = WAIT_S) -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < end, f"gave up waiting for {what}"
        time.sleep(0.05)


def rows_so_far(traj: Path) -> int:
    """The trajectory file's row count so far (0 while it is being created)."""
    try:
        return header_rows(traj)
    except (OSError, SyntaxError, ValueError, KeyError):
        return 0


def assert_truth_matches(rows: dict, t_us: np.ndarray, x: np.ndarray) -> None:
    """Every truth series has one row per step of the trajectory, at its times, with its values."""
    model = default_model()
    lay = Layout(model.n_links)
    for s in truth_series(model.n_links):
        assert s.path in rows, s.path
        assert np.array_equal(rows[s.path].t_ns, t_us * 1000), s.path
    eul = np.degrees(hil.euler_to_mav(euler_rows(x[:, lay.quat])))
    for i, a in enumerate(rn.EULER_AXES):
        got = scalars(rows[rn.euler_path(a, rn.TRUE)])[:, 0]
        np.testing.assert_allclose(got, eul[:, i], atol=1e-9)
    np.testing.assert_array_equal(scalars(rows[f"{rn.ALTITUDE_PLOT}/{rn.TRUE}"])[:, 0], x[:, lay.p_W][:, 2])
    np.testing.assert_array_equal(scalars(rows[f"{rn.ROTORS_PLOT}/{rn.TRUE}"]), x[:, lay.omega])


def test_gcs_case_rrd_is_one_merged_file_with_the_plants_trajectory(tmp_path: Path, procs) -> None:
    # GIVEN `gcs case 1` over the wire for 2 s of simulated time with --rrd, in a directory of its own
    run = tmp_path / "run"
    run.mkdir()
    rrd = run / "case1.rrd"
    out = run / "out"
    p, _ = procs.gcs_cmd("case", "1", "--duration", "2", "--speed", "max", "--out", str(out), "--rrd", str(rrd),
                         group=True, capture=True)
    log, _ = p.communicate(timeout=600)
    assert p.returncode == 0, log
    # THEN the user has one file (the parts are merged and gone), which `rerun rrd verify` accepts
    assert f"recording: {rrd}" in log
    assert sorted(f.name for f in run.iterdir()) == ["case1.rrd", "out"]
    verify(procs, rrd)
    rows, static, recs = read_rows(rrd)
    assert len({r.recording_id for r in recs}) == 1
    # AND its full-rate truth is the plant's trajectory, one row per control step
    tr = read_trajectory(out / "case1_baseline.npy")
    assert tr.t_us.size == 800 and np.array_equal(tr.t_us, np.arange(800) * DT_US)
    assert_truth_matches(rows, tr.t_us, tr.x)
    # AND the fcu's side is there at full rate too (command, Ωc, NN, σ, load), on the same timeline
    for s in control_series(2):
        assert np.array_equal(rows[s.path].t_ns, tr.t_us * 1000), s.path
    assert rn.VEHICLE in rows and rn.BODY in static


def test_sigterm_of_plant_and_fcu_leaves_recording_and_tlog_complete(tmp_path: Path, procs) -> None:
    # GIVEN plant and fcu at --speed max, each writing its footerless part, the fcu a .tlog
    traj, tlog = tmp_path / "traj.npy", tmp_path / "fcu.tlog"
    parts = [tmp_path / "run.plant.rrd", tmp_path / "run.fcu.rrd"]
    rid = ["--recording-id", "sigterm-run", "--rrd-no-footer", "--status-s", "0"]
    plant, _ = procs.plant("--speed", "max", "--scenario", "5", "--trajectory", str(traj), "--rrd", str(parts[0]),
                           *rid)
    fcu, _ = procs.fcu("--scenario", "5", "--controller", "adaptive", "--rrd", str(parts[1]), "--tlog", str(tlog),
                       "--summary", str(tmp_path / "fcu.json"), *rid)
    # WHEN both are stopped by SIGTERM mid-run (past the first full batch, mid-way through a later one)
    wait_until(lambda: rows_so_far(traj) >= 2400, "2400 plant steps")
    assert procs.term(plant, 60) == 0
    assert procs.term(fcu, 60) == 0
    # THEN each part holds every step up to the last, and the merged run verifies
    tr = read_trajectory(traj)
    run = merge(procs, parts, tmp_path / "run.rrd")
    verify(procs, run)
    rows, _, recs = read_rows(run)
    assert {r.recording_id for r in recs} == {"sigterm-run"}
    assert_truth_matches(rows, tr.t_us, tr.x)
    steps = json.loads((tmp_path / "fcu.json").read_text())["steps"]
    assert rows[rn.euler_path("roll", rn.CMD)].t_ns.size == steps >= tr.t_us.size
    # AND the tlog reads back with every lockstep answer the fcu sent
    msgs = read_tlog(tlog)
    answers = {m.time_usec for m in msgs if m.get_type() == "HIL_ACTUATOR_CONTROLS"}
    assert answers >= set(tr.t_us.tolist())


def test_ctrl_c_of_gcs_sitl_leaves_one_recording_and_the_tlog(tmp_path: Path, procs) -> None:
    # GIVEN `gcs sitl --rrd --tlog` at --speed max, telemetry heard by its own client
    rrd, tlog = tmp_path / "sitl.rrd", tmp_path / "sitl.tlog"
    p, log_file = procs.gcs_cmd("sitl", "--speed", "max", "--rrd", str(rrd), "--tlog", str(tlog), group=True)
    part = tmp_path / "sitl.plant.rrd"
    # (~215 bytes per truth row on disk, ~400 with plant realism's gyro and wind series, on by default: 1 MB is past
    # the first batch or two)
    wait_until(lambda: part.exists() and part.stat().st_size > 1_000_000, "the plant's first rows")
    # WHEN the user presses Ctrl-C (SIGINT to the terminal's process group: gcs and both children)
    code = procs.interrupt(p, group=True, timeout=120)
    log = log_file.read_text()
    assert code == 0, log
    # THEN one file is left, with a footer, verified; truth and control at full rate, telemetry beside them
    assert f"recording: {rrd}" in log
    assert not [f for f in tmp_path.iterdir() if f.name.startswith("sitl.") and f.name.count(".") > 1]
    verify(procs, rrd)
    rows, _, recs = read_rows(rrd)
    assert len({r.recording_id for r in recs}) == 1
    t = rows[rn.euler_path("roll", rn.TRUE)].t_ns
    assert t.size >= 2000 and np.array_equal(t, np.arange(t.size) * DT_US * 1000)
    c = rows[rn.euler_path("roll", rn.CMD)].t_ns
    assert abs(c.size - t.size) <= 1 and np.array_equal(c, np.arange(c.size) * DT_US * 1000)
    assert rows[rn.euler_path("roll", rn.MAV)].t_ns.size > 0
    # AND the tlog reads back (pymavlink), the lockstep and the ground traffic in it
    kinds = {m.get_type() for m in read_tlog(tlog)}
    assert {"HIL_SENSOR", "HIL_ACTUATOR_CONTROLS", "HEARTBEAT", "ATTITUDE"} <= kinds
