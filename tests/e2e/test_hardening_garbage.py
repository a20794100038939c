"""Garbage on every port while a case flies in lockstep: nothing crashes, no step lost, counted, same trajectory."""

from __future__ import annotations

import socket
import time

import numpy as np
from garbage import corpus, expected_counts
from watch import fly_until, summary

from gcs import sim
from plant.sim.trajectory import read_trajectory

N = 10_000                    # datagrams to each of the three ports
DURATION_S = 6.0              # simulated; flown at --speed 1 so the garbage lands mid-flight
CASE, CONTROLLER = "5", "adaptive"


def test_garbage_on_every_port_while_a_case_flies(procs, tmp_path):
    data = [d for _, d in corpus(N, seed=20170601)]
    link_counts, ground_counts, plant_refused = expected_counts(data)
    ref = sim.run(CASE, CONTROLLER, duration_s=DURATION_S)
    # GIVEN case 5 flying in lockstep at real time, warmed up
    traj = tmp_path / "traj.npy"
    plant, _ = procs.plant("--scenario", CASE, "--duration", f"{DURATION_S:g}", "--speed", "1", "--trajectory",
                           str(traj), "--summary", str(tmp_path / "plant.json"))
    fcu, _ = procs.fcu("--scenario", CASE, "--controller", CONTROLLER, "--summary", str(tmp_path / "fcu.json"))
    with procs.vehicle() as v:
        fly_until(v, 0.5)
    # WHEN 10,000 bad datagrams go to the plant's port and to each ground link, from one foreign socket
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.bind(("127.0.0.1", 0))
    tx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 16)
    ports = (procs.hil, procs.gcs, procs.api)
    t0 = time.monotonic()
    for i, d in enumerate(data):
        for p in ports:
            tx.sendto(d, ("127.0.0.1", p))
        if i % 16 == 15:
            time.sleep(0.002)
    sent_s = time.monotonic() - t0
    assert plant.poll() is None, f"the flight ended before the garbage did ({sent_s:.1f} s)"
    tx.close()
    assert plant.wait(120) == 0
    assert procs.term(fcu) == 0
    # THEN nothing crashed, no step was lost, and the trajectory is the undisturbed one, bit for bit
    p, f = summary(tmp_path / "plant.json"), summary(tmp_path / "fcu.json")
    steps = int(round(DURATION_S / 0.0025))
    assert p["steps"] == steps and f["steps"] == steps
    tr = read_trajectory(traj)
    assert tr.x.shape == ref.x.shape and np.array_equal(tr.x, ref.x)
    # AND every bad datagram was counted: the plant refused each (bad frames, or frames from a non-peer)
    assert p["rejected"] + p["bad_frames"] == plant_refused
    # AND each ground link parsed the corpus exactly as in-process, the contract refused the same messages
    for name in ("ground", "api"):
        c = f["ground_links"][name]
        assert c["datagrams_in"] >= N and c["bad_frames"] == link_counts["bad_frames"], (name, c, link_counts)
    for k in ("refused_commands", "refused_targets", "refused_params", "other_system", "ignored"):
        assert f["ground"][k] == 2 * ground_counts[k], (k, f["ground"], ground_counts)
    assert f["ground"]["errors"] == 0
    print(f"garbage: {3 * N} datagrams in {sent_s:.1f} s; plant refused {plant_refused}; per ground link "
          f"{link_counts['bad_frames']} bad frames; contract refusals {ground_counts}")
