"""A lossy HIL link keeps the trajectory; a 2 s outage is detected on both sides within 1 s and heals itself."""

from __future__ import annotations

import time

import numpy as np
from pymavlink.dialects.v20 import common as mav
from udp_relay import Impairment, UdpRelay
from watch import fly_until, statustext, summary, wait_line, wait_msg

from gcs import sim
from plant.sim.trajectory import read_trajectory

CASE, CONTROLLER = "5", "adaptive"
DETECT_S = 1.0                # both sides must say "stalled" within this of the outage (stall timeout 0.5 s)


def _same_prefix(traj, ref) -> int:
    tr = read_trajectory(traj)
    n = tr.x.shape[0]
    assert n > 0 and np.array_equal(tr.x, ref.x[:n]) and np.array_equal(tr.t_us, ref.time_us[:n])
    return n


def test_lossy_link_flies_the_clean_trajectory(procs, tmp_path):
    # GIVEN 30 % loss, 5 ms jitter, 5 % duplicates and 5 % reordering both ways, resend timeout 15 ms
    duration = 1.5
    ref = sim.run(CASE, CONTROLLER, duration_s=duration)
    imp = Impairment(loss=0.3, jitter_s=0.005, duplicate=0.05, reorder=0.05)
    traj = tmp_path / "traj.npy"
    with UdpRelay(procs.hil, up=imp, down=imp, seed=7) as relay:
        plant, _ = procs.plant("--scenario", CASE, "--duration", f"{duration:g}", "--speed", "max", "--resend-ms",
                               "15", "--trajectory", str(traj), "--summary", str(tmp_path / "plant.json"))
        fcu, _ = procs.fcu("--scenario", CASE, "--controller", CONTROLLER, "--summary", str(tmp_path / "fcu.json"),
                           plant_port=relay.port)
        assert plant.wait(300) == 0
        assert procs.term(fcu) == 0
        stats = relay.stats
    # THEN the trajectory is the clean one, bit for bit, and the link really was lossy
    assert _same_prefix(traj, ref) == ref.x.shape[0] == 600
    p, f = summary(tmp_path / "plant.json"), summary(tmp_path / "fcu.json")
    assert p["steps"] == f["steps"] == 600 and p["resends"] > 100 and f["repeats"] > 50
    assert stats.dropped > 300 and stats.duplicated > 20 and stats.reordered > 20
    assert p["stalls"] == 0 and f["stalls"] == 0
    print(f"lossy: relay {stats}; plant resends {p['resends']} stale {p['stale']}; fcu repeats {f['repeats']} "
          f"stale {f['stale']}")


def test_two_second_outage_detected_reported_and_healed(procs, tmp_path):
    traj = tmp_path / "traj.npy"
    ref = sim.run(CASE, CONTROLLER, duration_s=20.0)
    with UdpRelay(procs.hil) as relay:
        plant, plant_log = procs.plant("--scenario", CASE, "--speed", "1", "--resend-ms", "20", "--stall-ms", "500",
                                       "--trajectory", str(traj), "--summary", str(tmp_path / "plant.json"))
        fcu, _ = procs.fcu("--scenario", CASE, "--controller", CONTROLLER, "--stall-ms", "500", "--summary",
                           str(tmp_path / "fcu.json"), plant_port=relay.port)
        with procs.vehicle() as v:
            # GIVEN the pair flying, warmed up
            fly_until(v, 1.0)
            # WHEN the HIL link loses everything for 2 s
            relay.blackout(2.0)
            t0 = time.monotonic()
            # THEN the fcu says so within 1 s: CRITICAL STATUSTEXT and a CRITICAL heartbeat
            got = statustext(v, "plant lost", 3.0)
            assert got is not None and got[0].severity == mav.MAV_SEVERITY_CRITICAL
            fcu_s = got[1] - t0
            hb = wait_msg(v, lambda m: m.get_type() == "HEARTBEAT" and m.system_status == mav.MAV_STATE_CRITICAL,
                          1.0)
            assert hb is not None
            # AND the plant's status line says so within 1 s
            line = wait_line(plant_log, r"fcu silent for .* stalled at t=([0-9.]+) s", 3.0)
            assert line is not None
            plant_s = line[1] - t0
            assert wait_line(plant_log, r"STALLED", 1.0) is not None
            assert fcu_s < DETECT_S and plant_s < DETECT_S, (fcu_s, plant_s)
            # AND both resume by themselves when the link returns
            back = statustext(v, "plant back", 4.0)
            assert back is not None and back[1] - t0 >= 1.9
            assert wait_line(plant_log, r"fcu answering again", 2.0) is not None
            hb = wait_msg(v, lambda m: m.get_type() == "HEARTBEAT" and m.system_status == mav.MAV_STATE_ACTIVE, 2.0)
            assert hb is not None
            t_resume = float(line[0].group(1))
            fly_until(v, t_resume + 1.0)
        assert procs.term(plant) == 0
        assert procs.term(fcu) == 0
    p, f = summary(tmp_path / "plant.json"), summary(tmp_path / "fcu.json")
    # (one stall each for the outage; stopping the pair may add one: whoever goes on a moment sees the other go)
    assert 1 <= p["stalls"] <= 2 and 1 <= f["stalls"] <= 2 and f["resets"] == 0
    # AND not one step was lost: the trajectory through the outage is the clean one
    n = _same_prefix(traj, ref)
    assert n * 0.0025 > t_resume + 0.5
    print(f"outage: fcu said 'plant lost' after {fcu_s:.2f} s, plant after {plant_s:.2f} s; "
          f"resumed after {back[1] - t0:.2f} s")
