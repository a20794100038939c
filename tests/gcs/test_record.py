"""An in-process run, and a saved trace file, recorded for the viewer and read back: one row per control step."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from rrdread import read_rows, scalars

from fcu.record import control_series
from gcs import viewer
from gcs.record import log_run
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn
from plant.sim.record import truth_series
from plant.state import Layout

RERUN = str(Path(sys.executable).with_name("rerun"))


@pytest.fixture(scope="module")
def case5_run():
    from gcs import sim
    return sim.run("5", "adaptive", duration_s=1.0)


def test_in_process_run_recorded_one_row_per_control_step(tmp_path: Path, model, case5_run, procs) -> None:
    # GIVEN 1 s of case 5 flown in-process (400 control steps)
    res = case5_run
    path = tmp_path / "case5.rrd"
    # WHEN it is logged into a recording with the blueprint
    r = rrlog.open_recorder("case5-adaptive", rrd=path, blueprint=viewer.blueprint(), on_exit=False)
    log_run(r, res, model)
    r.close()
    rows, _, recs = read_rows(path)
    # THEN the recording holds the blueprint, verifies, and every full-rate series has one row per step
    reader = RrdReader(str(path))
    assert [b.kind for b in reader.blueprints()] == ["blueprint"]
    assert [x.recording_id for x in recs] == ["case5-adaptive"]
    out = procs.run([RERUN, "rrd", "verify", str(path)])
    assert out.returncode == 0, out.stdout + out.stderr
    K = res.time_us.size
    assert K == 400
    for s in truth_series() + control_series():
        assert np.array_equal(rows[s.path].t_ns, res.time_us * 1000), s.path
    # and the values are the run's: true rotor speeds, applied commands, the NN estimate in FRD, the true Delta1
    lay = Layout(model.n_links)
    assert np.array_equal(scalars(rows[f"{rn.ROTORS_PLOT}/true"]), res.x[:, lay.omega])
    assert np.array_equal(scalars(rows[f"{rn.ROTORS_PLOT}/cmd"]), res.omega_c)
    assert np.allclose(scalars(rows[rn.delta_path("y", rn.NN)])[:, 0], -res.nn_delta[:, 1], rtol=0, atol=0)
    t = res.time_us * 1e-6
    assert np.allclose(scalars(rows[rn.delta_path("x", rn.TRUE)])[:, 0], 0.3 * np.cos(t), atol=1e-12)
    assert np.allclose(scalars(rows[rn.delta_path("y", rn.TRUE)])[:, 0], 0.2 * np.sin(t / 2), atol=1e-12)
    assert np.allclose(scalars(rows[rn.euler_path("pitch", "raw")])[:, 0], -np.degrees(res.euler_cmd[:, 1]))
    assert rows[rn.VEHICLE].t_ns.size == 25


def test_a_saved_trace_file_is_logged_like_the_run(tmp_path: Path, case5_run) -> None:
    from gcs.record import log_trace_file
    npz = case5_run.save(tmp_path / "t.npz")
    path = tmp_path / "t.rrd"
    r = rrlog.open_recorder("trace", rrd=path, on_exit=False)
    log_trace_file(r, str(npz), "5")
    r.close()
    rows, _, _ = read_rows(path)
    assert rows[rn.euler_path("roll", rn.TRUE)].t_ns.size == case5_run.time_us.size
