"""Plant realism over the wire: the plant process and the in-process path fly the same numbers, bit for bit."""

from __future__ import annotations

import json

import numpy as np

from gcs import sim
from plant.process.cli import build_parser
from plant.realism.options import realism_from_args
from plant.sim.trajectory import read_trajectory

DURATION_S = 8.0
SEED = 7
#: Every part on: drag, a 2.3 m/s wind with moderate turbulence, sensor noise, a rotor fault and an ESC delay.
PLANT_REALISM = ["--realism", "on", "--seed", str(SEED), "--wind", "1", "-2", "0.5", "--turbulence", "moderate",
                 "--rotor-fault", "3", "4", "0.8", "--actuator-delay-ms", "5"]


def test_realism_on_over_the_wire_is_the_in_process_flight(procs, tmp_path):
    # GIVEN the demo profile (the fcu's copy, in simulated time) flown by the processes with every realism part on
    traj, ps = tmp_path / "traj.npy", tmp_path / "plant.json"
    plant, _ = procs.plant("--scenario", "demo", *PLANT_REALISM, "--duration", f"{DURATION_S:g}", "--speed", "max",
                           "--trajectory", str(traj), "--summary", str(ps))
    fcu, _ = procs.fcu("--scenario", "demo", "--controller", "adaptive", "--summary", str(tmp_path / "fcu.json"))
    # AND the same options in-process, built from the same flags by the plant's own function
    real = realism_from_args(build_parser().parse_args(["--scenario", "demo", *PLANT_REALISM]), "demo")
    ref = sim.run("demo", "adaptive", DURATION_S, realism=real, realism_seed=SEED)
    assert plant.wait(300) == 0
    assert procs.term(fcu) == 0
    # THEN every step's true state is the in-process one, bit for bit
    tr = read_trajectory(traj)
    assert tr.x.shape == ref.x.shape and np.array_equal(tr.x, ref.x)
    # AND the plant's summary reports the same realism, to the last digit of every figure
    p = json.loads(ps.read_text())
    assert p["realism"] == json.loads(json.dumps(ref.realism))
    r = p["realism"]
    assert r["enabled"] and r["seed"] == SEED and r["rotor_faults"][2]["eta"] == 0.8
    assert r["turbulence_W20_m_s"] > 7.0 and r["gust_rms_m_s"] > 0.5 and max(r["sensor_error_rms"]["gyro_deg_s"]) > 0.1
    # AND the flight differs from the clean one: the realism reached the vehicle
    assert not np.array_equal(tr.x, sim.run("demo", "adaptive", DURATION_S).x)
