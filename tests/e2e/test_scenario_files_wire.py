"""Scenario files over the wire: `gcs case FILE --sample K` is `gcs run FILE --sample K` bit for bit; `gcs sitl
--scenario FILE` puts the file's plant half under a vehicle that ground tools command; bad files in one line."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mav

from gcs import sim
from gcs.client import Vehicle
from plant import scenario_file as sf
from plant.sim.trajectory import read_trajectory

GCS = str(Path(sys.executable).parent / "gcs")

SAMPLED = """format = 1
name = "wire"
description = "a random payload grabbed at a random time, a noisy Delta, both controllers"
duration = 3
seed = 21
controllers = ["baseline", "adaptive"]

[params.adaptive]
NN_GAMMA_W = {choice = [0.05, 0.1]}

[commands]
filtered = false
thrust = "hold"

[[commands.roll]]
kind = "sine"
amplitude_deg = 6
omega = 1

[[commands.q1]]
kind = "sine"
amplitude_deg = 30
omega = 0.5

[[delta.x]]
kind = "noise"
rms_nm = {uniform = [0.05, 0.3]}
cutoff_hz = 2

[payload]
mass = {uniform = [0.0, 0.5]}
held = [[{uniform = [0.5, 2]}, "inf"]]

[pass]
holds = true
"""


def test_case_file_over_the_wire_is_the_in_process_flight_bit_for_bit(tmp_path, procs):
    # GIVEN a file with distributions, and its draw 2
    p = tmp_path / "wire.toml"
    p.write_text(SAMPLED)
    out = tmp_path / "case.json"
    # WHEN `gcs case FILE --sample 2` flies it with two processes over UDP
    r = procs.run([GCS, "case", str(p), "--sample", "2", "--json", str(out), "--out", str(tmp_path / "o"),
                   *procs.port_flags()], timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    doc = json.loads(out.read_text())
    s = sf.load(p).sample(2)
    assert doc["file"]["sample"] == 2 and doc["file"]["content_hash"] == s.content_hash
    assert doc["file"]["sampled"] == s.sampled and len(s.sampled) == 4
    for run in doc["runs"]:
        ref = sim.run(p, run["controller"], sample=2)
        m = ref.metrics()
        tr = read_trajectory(run["trace"])
        # THEN every step's state is the in-process flight's (`gcs run FILE --sample 2`), bit for bit, and so are
        # the scores, held or lost (against the fcu's filtered command, replayed) and the pass criteria
        assert tr.x.shape == ref.x.shape and np.array_equal(tr.x, ref.x), run["controller"]
        for k in ("rms_deg", "rms_axis_deg", "joint_rms_deg", "max_err_norm_deg", "lost", "lost_why", "finite"):
            assert run[k] == m[k], k
        assert run["pass"] is True and run["plant"]["steps"] == 1200 and run["fcu"]["steps"] == 1200
        # AND both processes' summaries record the file and the draw they flew
        stem = Path(run["trace"]).with_suffix("")
        for side in ("plant", "fcu"):
            rec = json.loads(Path(f"{stem}_{side}.json").read_text())["scenario"]
            assert (rec["content_hash"], rec["sample"], rec["seed"]) == (s.content_hash, 2, 21), side
    assert "case wire sample 2 baseline: RMS" in r.stdout and "holds" in r.stdout


def test_case_refuses_a_bad_file_in_one_line_before_any_process(tmp_path, procs):
    p = tmp_path / "bad.toml"
    p.write_text('name = "x"\n[vehicle]\nmas_scale = 2\n')
    r = procs.run([GCS, "case", str(p), *procs.port_flags()], timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == (f'gcs case: {p}: vehicle.mas_scale: unknown key; did you mean "mass_scale"? '
                                "(known: mass_scale, inertia_scale, link_mass, link_length, rotor_time_constant_scale, "
                                "omega_max)")


def test_sitl_scenario_flies_the_files_plant_half_for_ground_tools(tmp_path, procs):
    # GIVEN a file whose plant half is unmistakable: a start at 30 m (not the default 10 m), a payload held from t = 0
    p = tmp_path / "high.toml"
    p.write_text('name = "high"\nduration = 5\n[initial]\naltitude = 30\n[payload]\nmass = 0.4\nheld = [[0, "inf"]]\n'
                 '[[commands.roll]]\nkind = "const"\ndeg = 20\n')
    # WHEN `gcs sitl --scenario FILE` starts a vehicle
    gcs, log = procs.gcs_cmd("sitl", "--scenario", str(p), "--speed", "2")
    with Vehicle("127.0.0.1", procs.api, 1, timeout=120.0) as v:
        # THEN the plant flies the file's vehicle: it reports 30 m, held there by the fcu's altitude hold
        pos = v.wait_for(lambda m: m.get_type() == "GLOBAL_POSITION_INT", timeout=30)
        assert pos is not None and abs(pos.relative_alt / 1000 - 30.0) < 0.5, pos
        # AND the fcu takes ground commands (it does not fly the file's command profile: no 20 deg roll)
        assert v.command(mav.MAV_CMD_DO_GRIPPER, 1.0, 0.0) == mav.MAV_RESULT_ACCEPTED, v.reason
        att = v.wait_for(lambda m: m.get_type() == "ATTITUDE", timeout=10)
        assert att is not None and abs(att.roll) < 0.05
    assert procs.term(gcs, timeout=30) == 0
    out = log.read_text()
    assert "gcs sitl: the plant flies scenario high" in out and "a 0.4 kg payload held by schedule" in out, out


def test_sitl_refuses_a_bad_file_in_one_line(tmp_path, procs):
    p = tmp_path / "bad.toml"
    p.write_text('name = "x"\n[payload]\nmass = 0.3\n')
    r = procs.run([GCS, "sitl", "--scenario", str(p), *procs.port_flags()], timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip() == (f"gcs sitl: {p}: payload: never held: give held = [[t0, t1], ...] (s) or "
                                "by_gripper = true")
