"""`gcs demo` with the plant's default realism against the same demo without it, on the in-process path.

The bound: every segment's RMS against the plant's true attitude at most max(1.5 x the clean demo's, that + 0.5
deg), with no failsafe (the safety envelope on, as a ground-tool flight flies it) and the NN on throughout. The
in-process replay ("demo") sends each step exactly on time; the wire demo (`gcs demo`) within a poll of it, so its
numbers differ in the second decimal (README).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs import demo, sim
from plant.realism.config import Realism
from plant.state import Layout

GROUND = {"SAF_EN": 1.0}                 # the envelope is on for a ground-tool flight (gcs demo), off when scripted
FAILING = "carry it: arm q1 -30, q2 20"  # the one segment the adaptive NN's yaw exceeds the bound in (see below)


def segments(r: sim.RunResult) -> list[dict]:
    segs = demo.profile_segments()
    lay = Layout(2)
    demo.score_truth(r.time_us, r.x[:, lay.quat], r.x[:, lay.q], segs)
    return segs


@pytest.fixture(scope="module")
def flights() -> dict[str, tuple[list[dict], list[dict], sim.RunResult]]:
    out = {}
    for c in ("adaptive", "baseline", "robust"):
        off = sim.run("demo", c, params=GROUND)
        on = sim.run("demo", c, params=GROUND, realism=Realism(enabled=True), realism_seed=0)
        out[c] = (segments(off), segments(on), on)
    return out


def bound(off: float) -> float:
    return max(1.5 * off, off + 0.5)


@pytest.mark.parametrize("controller", ["adaptive", "baseline", "robust"])
def test_default_realism_flies_the_demo_without_a_failsafe(flights, controller: str) -> None:
    off, on, r = flights[controller]
    # THEN no cut, no NN fallback, not lost, and the realism was on (drag bounded the speed)
    assert r.counts["cut_steps"] == 0 and r.counts["fallback_steps"] == 0 and not r.metrics()["lost"]
    assert r.realism["enabled"] and 3.0 < r.realism["ground_speed_max_m_s"] < 8.0
    assert r.counts["vel_saturated"] == 0


@pytest.mark.parametrize("controller", ["baseline", "robust"])      # robust: what gcs demo flies by default
def test_every_segment_within_the_bound(flights, controller) -> None:
    off, on, _ = flights[controller]
    for a, b in zip(off, on, strict=True):
        assert b["att_rms_true_deg"] <= bound(a["att_rms_true_deg"]), (b["what"], a, b)


def test_the_adaptive_demo_within_the_bound_but_one_segment(flights) -> None:
    off, on, _ = flights["adaptive"]
    for a, b in zip(off, on, strict=True):
        if b["what"] != FAILING:
            assert b["att_rms_true_deg"] <= bound(a["att_rms_true_deg"]), (b["what"], a, b)
    # the hover segment is the sensors' alone: the attitude estimate's error (0.2, 0.2, 0.5 deg Gauss-Markov)
    assert 0.05 < on[0]["att_rms_true_deg"] < 0.5 and off[0]["att_rms_true_deg"] < 1e-3


@pytest.mark.xfail(strict=True, reason="the adaptive NN's yaw channel limit-cycles after the 30 deg yaw step even "
                   "without realism (+-6 deg, ~3 s period); the rotor drag's yaw damping -k_r d^2 r sum(omega) "
                   "(0.12 N m s/rad against this vehicle's 0.36 N m of yaw authority) makes the cycle larger, and "
                   "the 20-24 s segment's RMS (2.0 deg clean) goes to ~3.9 deg, beyond 3.0. With the rotor-drag "
                   "moments off (hubs at the centre) or the baseline controller it stays within the bound")
def test_the_adaptive_demo_keeps_every_segment_within_the_bound(flights) -> None:
    off, on, _ = flights["adaptive"]
    assert all(b["att_rms_true_deg"] <= bound(a["att_rms_true_deg"]) for a, b in zip(off, on, strict=True))


def test_segments_cover_the_profile() -> None:
    segs = demo.profile_segments()
    assert [s["from_s"] for s in segs] == [p[0] for p in demo.PROFILE[:-1]]
    assert segs[5]["att_deg"] == (0.0, 0.0, 30.0) and segs[5]["q_deg"] == (30.0, 0.0)      # the grab keeps both
    assert all(math.isfinite(s["until_s"]) for s in segs) and np.isclose(segs[-1]["until_s"], 30.0)
