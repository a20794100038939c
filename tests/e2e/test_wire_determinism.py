"""Determinism: the plant process's trajectory for `gcs case 5` equals the in-process path, at any speed."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gcs import sim
from plant.sim.trajectory import read_trajectory

GCS = str(Path(sys.executable).parent / "gcs")


@pytest.fixture(scope="module")
def reference():
    return {c: sim.run("5", c) for c in ("baseline", "adaptive")}


@pytest.mark.parametrize("speed", ["max", "4"])
def test_case5_over_the_wire_is_the_in_process_trajectory(tmp_path, procs, reference, speed):
    # GIVEN case 5 flown by two processes over UDP at this speed
    out = tmp_path / "case5.json"
    r = procs.run([GCS, "case", "5", "--speed", speed, "--json", str(out), "--out", str(tmp_path),
                   *procs.port_flags()], timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    doc = json.loads(out.read_text())
    for run in doc["runs"]:
        ref = reference[run["controller"]]
        tr = read_trajectory(run["trace"])
        # THEN every step's state is the in-process one, bit for bit, so the RMS agrees to the last digit
        assert tr.x.shape == ref.x.shape and np.array_equal(tr.x, ref.x)
        assert run["rms_deg"] == ref.metrics()["rms_deg"]
        # AND two processes did the flying
        assert run["plant"]["steps"] == 8000 and run["fcu"]["steps"] == 8000
        assert run["transport"]["plant_pid"] != run["transport"]["fcu_pid"]
