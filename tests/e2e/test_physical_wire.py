"""Over the wire: a forced disarm in flight, the fall, an arming on the ground and a reset (`gcs sitl`'s pair, real
processes) give a physical trajectory, and the plant process's states are the in-process plant core's, bit for bit.

The plant records every step (state and the controls it applied); replaying those controls through
`plant.sim.lockstep.PlantCore` in-process (built as the plant process builds it) must give the same states (a
reset step: the start state again), and
the trajectory passes `physical.check_physical` (stops, energy with the motors off, no chatter at rest).
"""

from __future__ import annotations

import time

import numpy as np
from physical import check_physical
from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import FORCE_DISARM
from plant.model import default_model
from plant.process import cli as pcli
from plant.sim.lockstep import PlantCore
from plant.sim.trajectory import read_trajectory


def _sim_s(v) -> float:
    return v.wait_for(lambda m: m.get_type() == "ATTITUDE", 5.0).time_boot_ms * 1e-3


def _wait_sim(v, seconds: float) -> None:
    t0 = _sim_s(v)
    end = time.monotonic() + 60.0
    while _sim_s(v) < t0 + seconds:
        assert time.monotonic() < end, "simulated time stalled"


def test_forced_disarm_fall_arm_reset_over_the_wire_is_physical_and_the_in_process_plant(procs, tmp_path):
    traj = tmp_path / "traj.npy"
    # realism off: wind and drag would do work on a vehicle with its motors off (the energy check needs none)
    plant_args = ["--realism", "off"]
    pair = procs.pair(plant_args=[*plant_args, "--trajectory", str(traj), "--status-s", "0"],
                      fcu_args=["--status-s", "0"])
    try:
        v = procs.vehicle(timeout=60.0)
        # GIVEN the vehicle hovering with the arm out WHEN it is disarmed by force, falls, lies 4 s, is armed
        assert v.command(mav.MAV_CMD_DO_SET_ACTUATOR, 0.5, -0.33, float("nan"), float("nan"), float("nan"),
                         float("nan"), 0) == mav.MAV_RESULT_ACCEPTED
        _wait_sim(v, 1.5)
        assert v.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM) == mav.MAV_RESULT_ACCEPTED
        _wait_sim(v, 5.0)
        armed = v.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0)
        _wait_sim(v, 1.0)
        # AND reset (forced)
        assert v.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, 0, 0, 0, FORCE_DISARM) == \
            mav.MAV_RESULT_ACCEPTED
        _wait_sim(v, 1.0)
        v.close()
    finally:
        pair.stop()
    tr = read_trajectory(traj)
    model = default_model()
    X = tr.x
    controls = tr.controls
    assert len(X) > 3000
    # THEN the plant process's states are the in-process plant core's for the same controls, bit for bit
    x0 = X[0]
    args = pcli.build_parser().parse_args(plant_args)    # the pair's plant: its scenario, realism and seed
    sc, _ = pcli._scenario(args)
    core = PlantCore(sc.model(), x0, sc, realism=pcli.realism_from_args(args, pcli.GROUND_TOOL_SCENARIO),
                     seed=args.seed)
    resets: list[int] = []
    contact = np.zeros(len(X) - 1, dtype=bool)
    for k in range(len(X) - 1):
        assert core.x.tobytes() == X[k].tobytes(), f"step {k} differs"
        core.measurement()                               # as the process does: the sensors' next sample
        if k > 0 and X[k + 1].tobytes() == x0.tobytes():
            resets.append(k + 1)                         # the reset step: the start state again, time runs on
            core.reset_to_start()
        else:
            core.advance(controls[k])
        contact[k] = core.contact
    assert core.x.tobytes() == X[-1].tobytes() and len(resets) == 1
    # AND the trajectory is physical (the motors are on while any rotor or joint command is not zero)
    on = np.any(controls[:-1, :6] != 0.0, axis=1)
    f = check_physical(model, X, on, contact, resets)
    assert f["q_max_deg"] <= 150.0 + 1e-6
    # AND the arming on the ground had an answer (refused with a reason, or accepted standing on its gear)
    assert armed in (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED)
