"""Scenario files (plant.scenario_file): every key parsed, distributions, errors, and the shipped files to the bit."""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from plant import scenario_file as sf

ROOT = Path(__file__).resolve().parents[2]
STEPS = 8000                                   # 20 s at 400 Hz
DT_US = 2500


def hexes(values) -> tuple[str, ...]:
    """Bit patterns of floats (float.hex tells -0.0 from 0.0)."""
    return tuple(float(v).hex() for v in values)


def bits(rows) -> np.ndarray:
    """The 64-bit patterns of a table of floats (equal patterns: equal to the last bit, sign of zero included)."""
    return np.asarray(rows, dtype=np.float64).view(np.int64)


def times() -> list[float]:
    """The control steps' times both as the brief writes them (k * 2500e-6) and as the code computes them."""
    return [k * 2500e-6 for k in range(STEPS)] + [(k * DT_US) * 1e-6 for k in range(STEPS)]


# == a file that uses every key ===================================================================================

EVERYTHING = """
format = 1
name = "everything"
description = "every key of format 1"
duration = 12.5
seed = 42
controllers = ["adaptive", "baseline", "robust"]

[params]
SMC_EPS = 0.1
NN_KAPPA = {uniform = [0.05, 0.2]}

[params.adaptive]
NN_GAMMA_W = 0.08
SMC_EPS = 0.2

[params.robust]
SMC_TAU_F = {normal = [0.5, 0.1], min = 0.1, max = 1.0}

[vehicle]
mass_scale = 1.1
inertia_scale = [1.0, {uniform = [0.9, 1.1]}, 1.2]
link_mass = [0.2, 0.15]
link_length = [0.4, 0.3]
rotor_time_constant_scale = 2
omega_max = 1500

[initial]
altitude = 5
euler_deg = [1, -2, 3]
rates = [0.1, 0, -0.1]
joints_deg = [10, -5]
on_ground = false

[commands]
frame = "mavlink"
filtered = false
thrust = {choice = [0.4, "hold", "trim"]}

[[commands.roll]]
kind = "const"
deg = 2

[[commands.roll]]
kind = "step"
deg = 3
at = 1

[[commands.pitch]]
kind = "ramp"
deg_per_s = 2
from = 1
to = 3

[[commands.pitch]]
kind = "sine"
amplitude_deg = 1
omega = 2
phase = 0.5

[[commands.yaw]]
kind = "cosine"
amplitude_deg = 4
omega = "1/3"
phase = 0.1

[[commands.yaw]]
kind = "square"
amplitude_deg = 5
period = 4
duty = 0.25

[[commands.q1]]
kind = "sine"
amplitude_deg = 30
omega = 0.5

[[commands.q2]]
kind = "ramp"
deg_per_s = 1

[[commands.gripper]]
at = 2
hold = true

[[commands.gripper]]
at = 4
hold = false

[[delta.x]]
kind = "const"
nm = 0.1

[[delta.x]]
kind = "step"
nm = 0.2
at = 3

[[delta.y]]
kind = "sine"
amplitude_nm = 0.3
omega = 2
phase = 1

[[delta.z]]
kind = "cosine"
amplitude_nm = 0.1
omega = "2/3"

[[delta.z]]
kind = "noise"
rms_nm = 0.05
cutoff_hz = 2
terms = 8

[payload]
mass = {uniform = [0.2, 0.4], nominal = 0.3}
offset = [0.01, 0, -0.02]
inertia = [1e-4, 1e-4, 2e-4]
held = [[1, 2], [3, "inf"]]

[realism]
enabled = true

[realism.drag]
enabled = true
c_lin = 0.1
c_quad = 0.01
rotor_drag = 1e-4

[realism.wind]
enabled = true
steady_ned = [1, -2, 0]
turbulence = "light"
w20 = 5

[realism.noise]
enabled = false
scale = 2

[[realism.faults.rotor]]
rotor = 2
at = 5
efficiency = 0.5
delay_steps = 3

[score]
against = "filtered"
window = [1, 12]

[pass]
rms_deg_max = 2
max_err_deg_max = 10
no_fallback = true
holds = true

[pass.adaptive]
rms_deg_max = 1

[reference]
baseline = 0.79
adaptive = 0.5
"""

SETPOINTS = """
name = "ground"
seed = 3
controllers = ["baseline", "adaptive"]

[initial]
on_ground = true

[commands]
frame = "thesis"

[[commands.setpoints]]
at = 1
rpy_deg = [10, {normal = [0, 2], min = -5, max = 5}, 0]
note = "roll"

[[commands.setpoints]]
at = 2
joints_deg = [30, 0]
gripper = true

[[commands.setpoints]]
at = 3
gripper = false

[payload]
mass = 0.3
by_gripper = true

[realism]
enabled = false

[realism.wind]
turbulence = {choice = ["moderate", "severe"]}

[[realism.faults.rotor]]
rotor = {choice = [1, 3]}
delay_steps = {choice = [0, 2]}
"""


def test_every_key_is_parsed_and_resolved():
    # GIVEN a file that writes every key of format 1
    f = sf.loads(EVERYTHING, "everything.toml")
    # WHEN it is resolved to its nominal flight
    s = f.nominal()
    # THEN every value arrives where the format says
    assert (s.name, s.description, s.duration, s.seed, s.sample) == ("everything", "every key of format 1", 12.5,
                                                                      42, None)
    assert s.controllers == ("adaptive", "baseline", "robust")
    assert s.params_for("baseline") == {"SMC_EPS": 0.1, "NN_KAPPA": 0.125}
    assert s.params_for("adaptive") == {"SMC_EPS": 0.2, "NN_KAPPA": 0.125, "NN_GAMMA_W": 0.08}
    assert s.params_for("robust") == {"SMC_EPS": 0.1, "NN_KAPPA": 0.125, "SMC_TAU_F": 0.5}
    assert s.vehicle == sf.Vehicle(1.1, (1.0, 1.0, 1.2), (0.2, 0.15), (0.4, 0.3), 2.0, 1500.0)
    assert not s.vehicle.is_thesis and s.vehicle.n_links == 2
    assert s.initial == sf.Initial(5.0, (1.0, -2.0, 3.0), (0.1, 0.0, -0.1), (10.0, -5.0), False)
    assert s.initial.euler == (math.radians(1), math.radians(-2), math.radians(3))
    assert s.initial.joints == (math.radians(10), math.radians(-5))
    c = s.commands
    assert (c.frame, c.filtered, c.thrust, c.mode, c.scripted) == ("mavlink", False, 0.4, "channels", True)
    assert c.roll.terms == (sf.Const(math.radians(2)), sf.Step(math.radians(3), 1.0))
    assert c.pitch.terms == (sf.Ramp(math.radians(2), 1.0, 3.0), sf.Sine(math.radians(1), 2.0, 0.5))
    assert c.yaw.terms == (sf.Cosine(math.radians(4), 1.0 / 3.0, 0.1, 1.0, 3.0),
                           sf.Square(math.radians(5), 4.0, 0.25))
    assert c.q[0].terms == (sf.Sine(math.radians(30), 0.5),) and c.q[1].terms == (sf.Ramp(math.radians(1), 0.0),)
    assert c.gripper == ((2.0, True), (4.0, False)) and c.setpoints == ()
    d = s.delta
    assert d.x.terms == (sf.Const(0.1), sf.Step(0.2, 3.0)) and d.y.terms == (sf.Sine(0.3, 2.0, 1.0),)
    assert d.z.terms[0] == sf.Cosine(0.1, 2.0 / 3.0, 0.0, 2.0, 3.0)
    noise = d.z.terms[1]
    assert isinstance(noise, sf.Noise) and (noise.rms, noise.cutoff_hz, len(noise.components)) == (0.05, 2.0, 8)
    assert s.payload == sf.Payload(0.3, (0.01, 0.0, -0.02), (1e-4, 1e-4, 2e-4), ((1.0, 2.0), (3.0, math.inf)), False)
    r = s.realism
    assert r.enabled and r.drag == sf.Drag(True, 0.1, 0.01, 1e-4)
    assert r.wind == sf.Wind(True, (1.0, -2.0, 0.0), "light", 5.0)
    assert r.noise == sf.SensorNoise(False, 2.0) and r.faults == (sf.RotorFault(2, 5.0, 0.5, 3),)
    assert (r.active("drag"), r.active("wind"), r.active("noise"), r.active("faults")) == (True, True, False, True)
    assert s.score == sf.Score("filtered", (1.0, 12.0))
    assert s.criteria.for_controller("baseline") == sf.Criteria(2.0, 10.0, True, True)
    assert s.criteria.for_controller("adaptive") == sf.Criteria(1.0, 10.0, True, True)
    assert dict(s.reference) == {"baseline": 0.79, "adaptive": 0.5}
    assert s.meta() == {"name": "everything", "content_hash": hashlib.sha256(EVERYTHING.encode()).hexdigest(),
                        "sample": None, "seed": 42, "format_version": 1}
    assert set(f.distributions) == {"params.NN_KAPPA", "params.robust.SMC_TAU_F", "vehicle.inertia_scale[1]",
                                    "commands.thrust", "payload.mass"}
    assert s.sampled == {"params.NN_KAPPA": 0.125, "params.robust.SMC_TAU_F": 0.5, "vehicle.inertia_scale[1]": 1.0,
                         "commands.thrust": 0.4, "payload.mass": 0.3}
    assert f.tree["vehicle"]["omega_max"] == 1500 and f.format_version == 1


def test_the_setpoint_file_resolves_setpoints_gripper_payload_and_choices():
    s = sf.loads(SETPOINTS).nominal()
    c = s.commands
    assert c.mode == "setpoints" and c.filtered and c.thrust == "hold"
    assert [sp.at for sp in c.setpoints] == [1.0, 2.0, 3.0] and c.setpoints[0].note == "roll"
    assert c.setpoints[0].euler == (math.radians(10), 0.0, 0.0)
    assert s.initial.on_ground and s.payload.by_gripper and not s.payload.held_at(2.5)
    assert s.payload.held_at(2.5, gripper=True)
    # GIVEN the setpoints WHEN evaluated THEN each replaces what it names and the rest stays
    assert c.euler_command(0.5) == ((0.0, 0.0, 0.0),) * 3 and c.joint_command(0.5) == ((0.0, 0.0), (0.0, 0.0))
    assert c.euler_command(2.5)[0] == (math.radians(10), 0.0, 0.0)
    assert c.joint_command(2.5) == ((math.radians(30), 0.0), (0.0, 0.0))
    assert [c.gripper_command(t) for t in (0.0, 1.5, 2.0, 2.9, 3.0, 9.0)] == [False, False, True, True, False, False]
    assert s.realism.wind == sf.Wind(True, (0.0, 0.0, 0.0), "moderate", 15.4)      # w20 by the level
    assert not s.realism.active("wind") and s.realism.faults == (sf.RotorFault(1, 0.0, 1.0, 0),)


def test_defaults_of_a_minimal_file():
    s = sf.loads('name = "x"').nominal()
    assert (s.duration, s.seed, s.controllers, s.params, s.controller_params) == (20.0, 0, ("baseline",), (), ())
    assert s.vehicle == sf.Vehicle() and s.vehicle.is_thesis
    assert s.vehicle.link_mass == (0.1, 0.1) and s.vehicle.link_length == (0.5, 0.5) and s.vehicle.omega_max == 1600
    assert s.initial == sf.Initial() and s.initial.is_default and s.initial.altitude == 10.0
    assert s.commands == sf.Commands() and not s.commands.scripted and s.commands.thrust == "hold"
    assert s.commands.euler_command(3.0) == ((0.0, 0.0, 0.0),) * 3
    assert s.delta.empty and s.delta.value(1.0) == (0.0, 0.0, 0.0) and s.payload is None
    assert s.realism == sf.Realism() and s.score == sf.Score("raw", (0.0, math.inf))
    assert s.criteria.for_controller("baseline").empty and s.reference == () and s.sampled == {}
    with pytest.raises(sf.ScenarioError, match="flown with baseline, not 'adaptive'"):
        s.params_for("adaptive")


def test_the_resolved_tree_is_frozen_and_plain():
    s = sf.loads(EVERYTHING).sample(3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.duration = 1.0                                            # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.vehicle.mass_scale = 2.0                                  # type: ignore[misc]

    def plain(x) -> None:
        if dataclasses.is_dataclass(x):
            for f in dataclasses.fields(x):
                plain(getattr(x, f.name))
        elif isinstance(x, (tuple, list)):
            for v in x:
                plain(v)
        elif isinstance(x, dict):
            for v in x.values():
                plain(v)
        else:
            assert x is None or type(x) in (float, int, str, bool), (type(x), x)
    plain(s)


# == evaluators =====================================================================================================

def test_term_values_and_analytic_derivatives():
    A, w, ph = 0.3, 1.7, 0.4
    sine, cosine = sf.Sine(A, w, ph), sf.Cosine(A, w, ph)
    h = 1e-6
    for t in np.linspace(0.0, 10.0, 23):
        for term in (sine, cosine):
            fd = (term.value(t + h) - term.value(t - h)) / (2 * h)
            fdd = (term.rate(t + h) - term.rate(t - h)) / (2 * h)
            assert term.rate(t) == pytest.approx(fd, abs=1e-8) and term.accel(t) == pytest.approx(fdd, abs=1e-8)
    third = sf.Sine(1.0, 1.0 / 3.0, 0.0, 1.0, 3.0)
    assert all(third.value(t) == math.sin(t / 3.0) for t in times()[:2000])
    ramp = sf.Signal((sf.Ramp(2.0, 1.0, 3.0),))
    assert [ramp.value(t) for t in (0.0, 1.0, 2.0, 3.0, 9.0)] == [0.0, 0.0, 2.0, 4.0, 4.0]
    assert [ramp.rate(t) for t in (0.5, 1.0, 2.9, 3.0)] == [0.0, 2.0, 2.0, 0.0]
    sq = sf.Signal((sf.Square(1.0, 4.0, 0.25),))
    assert [sq.value(t) for t in (0.0, 0.99, 1.0, 3.99, 4.0, 5.0)] == [1.0, 1.0, -1.0, -1.0, 1.0, -1.0]
    assert sq.rate(0.5) == 0.0 and sq.accel(0.5) == 0.0
    st = sf.Signal((sf.Const(0.5), sf.Step(1.0, 2.0)))
    assert (st.value(1.9), st.value(2.0), st.rate(2.0)) == (0.5, 1.5, 0.0)


def test_one_pass_evaluation_is_the_three_calls_to_the_bit():
    # GIVEN a signal of every kind of term, with random parameters (seeded), and a single-term one
    rng = np.random.default_rng(13)
    for _ in range(20):
        a, w, ph = rng.uniform(-1, 1), rng.uniform(0.1, 5), rng.uniform(-3, 3)
        terms = (sf.Const(a), sf.Step(a, 2.0), sf.Ramp(a, 1.0, 4.0), sf.Sine(a, w, ph), sf.Cosine(a, w, ph),
                 sf.Sine(a, 1.0 / 3.0, ph, 1.0, 3.0), sf.Square(a, 3.0, 0.3), sf.Noise(0.1, 1.0, ((a, w, ph),)))
        for sig in (sf.Signal(terms), sf.Signal(terms[3:4]), sf.Signal(terms[1:2]), sf.Signal()):
            for t in rng.uniform(0, 10, 25).tolist() + [0.0, 2.0]:
                # WHEN evaluated in one pass THEN value, rate and acceleration are the separate calls' bits
                assert hexes(sig.all3(t)) == hexes((sig.value(t), sig.rate(t), sig.accel(t)))


def test_mavlink_frame_channels_are_the_thesis_frame_with_pitch_and_yaw_negated():
    text = 'name = "m"\n[commands]\nframe = "%s"\n' + "".join(
        f'[[commands.{ch}]]\nkind = "sine"\namplitude_deg = {a}\nomega = {w}\n' for ch, a, w in
        (("roll", 5, 1), ("pitch", 3, 2), ("yaw", 7, 0.5)))
    th = sf.loads(text % "thesis").nominal().commands
    mv = sf.loads(text % "mavlink").nominal().commands
    for t in (0.0, 0.3, 1.7, 4.2):
        for a, b in zip(th.euler_command(t), mv.euler_command(t), strict=True):
            assert b == (a[0], -a[1], -a[2])
    empty = sf.loads('name = "m"\n[commands]\nframe = "mavlink"').nominal().commands
    assert hexes(empty.euler_command(1.0)[0]) == hexes((0.0, 0.0, 0.0))          # +0.0, not -0.0


def test_mavlink_setpoints_convert_as_the_fcu_converts_a_ground_target():
    from scipy.spatial.transform import Rotation

    from plant.frames import euler_from_quat, quat_from_euler
    from plant.hil import contract as hil
    rng = np.random.default_rng(5)
    for rpy in [(10.0, 0.0, 0.0), (0.0, 10.0, 0.0), (5.0, 0.0, 30.0)] + [tuple(x) for x in
                                                                          rng.uniform(-80, 80, (50, 3))]:
        # GIVEN a ground tool's roll, pitch, yaw (deg, NED/FRD) WHEN converted for the thesis' frame
        got = sf.mavlink_rpy_to_thesis(rpy)
        # THEN it is the fcu's ground target to the bit (fcu.ground.core.Ground.target on that quaternion)
        want = euler_from_quat(hil.quat_from_mav(quat_from_euler(*np.radians(rpy))))
        assert hexes(got) == hexes(want)
        # AND the rotation itself, independently: R_thesis = F R_ned F with F = diag(1, -1, -1) (NED <-> NWU, FRD <->
        # FLU), its 3-2-1 angles
        F = np.diag([1.0, -1.0, -1.0])
        R = F @ Rotation.from_euler("ZYX", np.radians(rpy[::-1])).as_matrix() @ F
        assert np.allclose(got, Rotation.from_matrix(R).as_euler("ZYX")[::-1], atol=1e-12, rtol=0)


def test_noise_is_deterministic_band_limited_and_of_the_stated_rms():
    text = ('name = "n"\nseed = 9\n[[delta.x]]\nkind = "noise"\nrms_nm = 0.2\ncutoff_hz = 1.5\nterms = 64\n'
            '[[delta.y]]\nkind = "noise"\nrms_nm = 0.2\ncutoff_hz = 1.5\nterms = 64\n')
    f = sf.loads(text)
    a, b, nom = f.sample(4).delta, f.sample(4).delta, f.nominal().delta
    assert a == b and a != f.sample(5).delta and nom == f.nominal().delta and nom != a
    assert a.x != a.y                                                # each term its own stream (key path)
    comps = a.x.terms[0].components
    assert all(0.0 <= w < 2 * math.pi * 1.5 and 0.0 <= p < 2 * math.pi for _, w, p in comps)
    ts = np.arange(0.0, 2000.0, 0.13)
    rms = math.sqrt(np.mean([a.x.value(t) ** 2 for t in ts]))
    assert rms == pytest.approx(0.2, rel=0.1)
    assert a(1.25).tolist() == list(a.value(1.25))


# == distributions ====================================================================================================

DISTS = """
name = "d"
seed = 11

[vehicle]
mass_scale = {uniform = [0.8, 1.2]}
inertia_scale = [{normal = [1.0, 0.1], min = 0.7, max = 1.3}, 1, {normal = [1.0, 0.5], min = 0.9, max = 1.05}]

[payload]
mass = {choice = [0.1, 0.2, 0.3]}
held = [[{uniform = [4, 6]}, 15]]

[params]
SMC_EPS = {uniform = [0.01, 0.1], nominal = 0.05}

[commands]
thrust = {choice = ["hold", "trim"], nominal = "trim"}
"""


def test_nominal_values_default_to_midpoint_mean_first_choice_unless_given():
    s = sf.loads(DISTS).nominal()
    assert s.vehicle.mass_scale == 1.0 and s.vehicle.inertia_scale == (1.0, 1.0, 1.0)
    assert s.payload.mass == 0.1 and s.payload.held == ((5.0, 15.0),)
    assert s.params_for("baseline") == {"SMC_EPS": 0.05} and s.commands.thrust == "trim"


def test_samples_are_in_their_support_reproducible_and_differ_between_indices():
    f = sf.loads(DISTS)
    draws = [f.sample(k).sampled for k in range(200)]
    assert draws[7] == f.sample(7).sampled
    assert len({d["vehicle.mass_scale"] for d in draws}) == 200
    for d in draws:
        assert 0.8 <= d["vehicle.mass_scale"] < 1.2 and 0.7 <= d["vehicle.inertia_scale[0]"] <= 1.3
        assert 0.9 <= d["vehicle.inertia_scale[2]"] <= 1.05 and d["payload.mass"] in (0.1, 0.2, 0.3)
        assert 4.0 <= d["payload.held[0][0]"] < 6.0 and d["commands.thrust"] in ("hold", "trim")
    assert {d["payload.mass"] for d in draws} == {0.1, 0.2, 0.3}
    assert any(d["vehicle.inertia_scale[2]"] == 1.05 for d in draws)          # the clipping acts
    # the contract: the draw is default_rng([seed, k, stable_hash(path)]), with a hash fixed for good
    assert sf.stable_hash("vehicle.mass_scale") == int.from_bytes(
        hashlib.sha256(b"vehicle.mass_scale").digest()[:8], "little")
    assert draws[3]["vehicle.mass_scale"] == float(
        np.random.default_rng([11, 3, sf.stable_hash("vehicle.mass_scale")]).uniform(0.8, 1.2))
    s = f.sample(3)
    assert s.sample == 3 and s.meta()["sample"] == 3 and s.vehicle.mass_scale == draws[3]["vehicle.mass_scale"]


def test_a_draw_depends_only_on_seed_sample_and_its_own_key_path():
    f = sf.loads(DISTS)
    # GIVEN the same file with an unrelated distributed key added and the tables in another order
    other = sf.loads(DISTS.replace('[commands]', '[initial]\naltitude = {uniform = [5, 50]}\n\n[commands]')
                     .replace("[params]\nSMC_EPS", "[params]\nNN_KAPPA = {normal = [0.1, 0.01]}\nSMC_EPS"))
    assert set(other.distributions) - set(f.distributions) == {"initial.altitude", "params.NN_KAPPA"}
    for k in range(20):
        a, b = f.sample(k).sampled, other.sample(k).sampled
        assert all(b[p] == v for p, v in a.items())
    # a different seed gives different flights
    reseeded = sf.loads(DISTS.replace("seed = 11", "seed = 12"))
    assert reseeded.sample(0).sampled["vehicle.mass_scale"] != f.sample(0).sampled["vehicle.mass_scale"]


def test_sample_k_is_the_same_flight_in_another_process(procs):
    code = ("import json, sys; from plant import scenario_file as sf; "
            "f = sf.loads(sys.stdin.read()); "
            "print(json.dumps({k: f.sample(k).sampled for k in (0, 1, 99)}))")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONHASHSEED": "123"}
    r = procs.run([sys.executable, "-c", code], input=DISTS, env=env, cwd=ROOT, timeout=60)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    f = sf.loads(DISTS)
    assert json.loads(out) == {str(k): f.sample(k).sampled for k in (0, 1, 99)}


@pytest.mark.parametrize("k", [-1, 1.0, True, "3", 2 ** 63])
def test_a_bad_sample_index_is_refused(k):
    with pytest.raises(sf.ScenarioError, match="sample index"):
        sf.loads(DISTS).sample(k)


# == errors ===========================================================================================================

HELD = "\nheld = [[0, 1]]"
BAD: list[tuple[str, str]] = [
    # unknown keys, with a suggestion when one is close
    ('duraton = 5', 'duraton: unknown key; did you mean "duration"?'),
    ('[vehicle]\nmas_scale = 1', 'vehicle.mas_scale: unknown key; did you mean "mass_scale"? (known: mass_scale,'),
    ('[initial]\nzzz = 1', 'initial.zzz: unknown key (known: altitude,'),
    ('[commands]\nthrust_mode = "hold"', 'commands.thrust_mode: unknown key; did you mean "thrust"?'),
    ('[[commands.roll]]\nkind = "const"\ndeg = 1\nat = 2', 'commands.roll[0].at: unknown key (known: kind, deg)'),
    ('[[commands.roll]]\nkind = "sine"\namplitude = 1\nomega = 1',
     'commands.roll[0].amplitude: unknown key; did you mean "amplitude_deg"?'),
    ('[delta]\nw = []', 'delta.w: unknown key'),
    ('[pass]\nrms_max = 1', 'pass.rms_max: unknown key; did you mean "rms_deg_max"?'),
    ('[realism]\nenabled = true\n[realism.wind]\nspeed = 3', 'realism.wind.speed: unknown key'),
    ('[reference]\nbaselin = 1', 'reference.baselin: controller "baselin" is not flown; did you mean "baseline"? '
                                  '(controllers = ["baseline"])'),
    ('[controllers]\nfly = ["baseline"]', 'controllers: expected a non-empty list of controller names, e.g. '
                                          '["baseline", "adaptive"], got {fly = ["baseline"]}'),
    # wrong type
    ('[payload]\nmass = "heavy"' + HELD, 'x.toml: payload.mass: expected a number of kg >= 0 or a distribution, '
                                         'got "heavy"'),
    ('duration = "long"', 'duration: expected a number of s > 0 or "inf", got "long"'),
    ('[vehicle]\nmass_scale = true', 'vehicle.mass_scale: expected a number > 0 or a distribution, got true'),
    ('[commands]\nfiltered = 1', 'commands.filtered: expected true or false, got 1'),
    ('name = 3', 'name: expected a string, got 3'),
    ('vehicle = 3', 'vehicle: expected a table ([vehicle]), got 3'),
    ('[commands.roll]\nkind = "const"\ndeg = 1',
     'commands.roll: expected an array of tables ([[commands.roll]]), got a table'),
    ('[realism]\nenabled = true\n[[realism.faults.rotor]]\nrotor = 1.5\nefficiency = 1',
     'realism.faults.rotor[0].rotor: expected an integer in [1, 4] or a {choice = [...]}, got 1.5'),
    ('[vehicle]\ninertia_scale = [1, 2]',
     'vehicle.inertia_scale: expected 3 numbers (x, y, z factors > 0), got [1, 2]'),
    # out of range
    ('[initial]\naltitude = 0.5', 'initial.altitude: expected a number of m >= 1.1 or a distribution, got 0.5'),
    ('[vehicle]\ninertia_scale = [1, -1, 1]', 'vehicle.inertia_scale[1]: expected a number > 0'),
    ('duration = nan', 'duration: expected a number of s > 0 or "inf", got nan'),
    ('[initial]\naltitude = inf', 'initial.altitude: expected a number of m >= 1.1'),
    ('[initial]\neuler_deg = [0, 90, 0]', 'initial.euler_deg[1]: expected a number of deg in (-90, 90)'),
    ('[commands]\nthrust = 1.5', 'commands.thrust: expected a number in [0, 1]'),
    ('[realism]\nenabled = true\n[[realism.faults.rotor]]\nrotor = 5\nefficiency = 1', 'expected an integer in [1, 4]'),
    ('seed = -1', 'seed: expected an integer >= 0, got -1'),
    ('[[commands.yaw]]\nkind = "square"\namplitude_deg = 1\nperiod = 2\nduty = 1',
     'commands.yaw[0].duty: expected a number in (0, 1)'),
    ('[[delta.z]]\nkind = "noise"\nrms_nm = 1\ncutoff_hz = 2\nterms = 0', 'delta.z[0].terms: expected an integer in'),
    ('[score]\nwindow = [0, 30]', 'score.window: t1 = 30 is beyond the flight\'s duration 20 s'),
    # enumerations and names
    ('format = 2', 'format: this reader knows format 1, got 2'),
    ('description = "no name"', 'name: missing'),
    ('name = "a b"', 'name: expected letters, digits'),
    ('controllers = ["Adaptive"]', 'controllers[0]: expected a controller\'s name (lower case letters, digits, _ and '
                                   '-, e.g. "adaptive"), got "Adaptive"'),
    ('controllers = ["baseline", "baseline"]', 'controllers: a controller is named twice'),
    ('controllers = []', 'controllers: expected a non-empty list'),
    ('[[commands.roll]]\nkind = "const"\ndeg = 1\n[[commands.roll]]\nkind = "sinus"\namplitude_deg = 1',
     'x.toml: commands.roll[1].kind: unknown term "sinus"; expected one of const, step, ramp, sine, cosine, square'),
    ('[[delta.x]]\nkind = "ramp"\nnm = 1', 'delta.x[0].kind: unknown term "ramp"; expected one of const, step, sine, '
                                           'cosine, noise'),
    ('[[commands.roll]]\ndeg = 1', 'commands.roll[0].kind: missing; expected one of const,'),
    ('[[commands.roll]]\nkind = "sine"\namplitude_deg = 1', 'commands.roll[0].omega: missing: a sine term needs '
                                                             'amplitude_deg, omega'),
    ('[[commands.roll]]\nkind = "sine"\namplitude_deg = 1\nomega = "fast"',
     'commands.roll[0].omega: expected a number of rad/s > 0, a fraction "p/q" or a distribution, got "fast"'),
    ('[[commands.roll]]\nkind = "sine"\namplitude_deg = 1\nomega = "1/0"', 'a fraction "p/q"'),
    ('[commands]\nframe = "ned"', 'commands.frame: expected one of "thesis", "mavlink", got "ned"'),
    ('[commands]\nthrust = "hld"', 'commands.thrust: expected "hold", "trim", a number in [0, 1] or a distribution, '
                                   'got "hld"; did you mean "hold"?'),
    ('[score]\nagainst = "filterd"', 'score.against: expected one of "raw", "filtered", got "filterd"; did you mean '
                                     '"filtered"?'),
    ('[realism]\nenabled = true\n[realism.wind]\nturbulence = "moderat"', 'did you mean "moderate"?'),
    # params
    ('[params]\nnn_gamma_w = 0.1', 'params.nn_gamma_w: a parameter name is UPPERCASE letters, digits and _, at most '
                                   '16 characters; did you mean "NN_GAMMA_W"?'),
    ('[params]\nA_VERY_LONG_PARAM_NAME = 1', 'params.A_VERY_LONG_PARAM_NAME: a parameter name is UPPERCASE'),
    ('[params]\nNN_ENABLE = 1', 'params.NN_ENABLE: not set here: controllers (the controller flown sets it)'),
    ('[params]\nALT_HOLD = 0', 'params.ALT_HOLD: not set here: commands.thrust says it'),
    ('[params.adaptive]\nNN_GAMMA_W = 0.1', 'params.adaptive: controller "adaptive" is not flown'),
    ('controllers = ["baseline", "adaptive"]\n[params.adaptve]\nNN_GAMMA_W = 0.1',
     'params.adaptve: controller "adaptve" is not flown; did you mean "adaptive"? (controllers = ["baseline", '
     '"adaptive"])'),
    ('[params]\nMy-table = {gain = 1}', 'params.My-table: not a flown controller (controllers = ["baseline"])'),
    ('[params]\nSMC_EPS = "big"', 'params.SMC_EPS: expected a number or a distribution, got "big"'),
    ('[pass.adaptive]\nrms_deg_max = 1', 'pass.adaptive: controller "adaptive" is not flown'),
    ('[reference]\nadaptive = 1', 'reference.adaptive: controller "adaptive" is not flown'),
    # distributions
    ('[payload]\nmass = {uniform = [0.5, 0.2]}' + HELD, 'payload.mass.uniform: expected a < b, got [0.5, 0.2]'),
    ('[payload]\nmass = {uniform = [-0.1, 0.2]}' + HELD,
     "payload.mass.uniform: bound -0.1 is outside the key's range: expected a number of kg >= 0"),
    ('[payload]\nmass = {normal = [0.3, 0.1]}' + HELD,
     'payload.mass: a normal on a key with a range needs min within it (expected a number of kg >= 0)'),
    ('[payload]\nmass = {normal = [0.3, 0.1], min = -1}' + HELD, 'payload.mass.min: expected a number of kg >= 0'),
    ('[params]\nX = {normal = [1, -1]}', 'params.X.normal: sigma must be >= 0, got -1'),
    ('[params]\nX = {normal = [5, 1], min = 0, max = 2}', 'params.X.normal: mean 5 is outside [min, max] = [0, 2]'),
    ('[params]\nX = {uniform = [0, 1], nominal = 2}', "params.X.nominal: 2 is outside the distribution's [0, 1]"),
    ('[params]\nX = {choice = [1, 2], nominal = 3}', 'params.X.nominal: 3 is not one of the choices [1, 2]'),
    ('[params]\nX = {uniform = [0, 1], choice = [1]}',
     'params.X: a distribution has exactly one of uniform, normal, choice; got uniform and choice'),
    ('[params]\nX = {nominal = 1}', 'params.X: a distribution has exactly one of uniform, normal, choice'),
    ('[params]\nX = {unifrom = [0, 1]}', 'params.X.unifrom: unknown key in a distribution; did you mean "uniform"? '
                                          '(a distribution is {uniform = [a, b]},'),
    ('[params]\nX = {uniform = [0, 1], min = 0}', 'params.X.min: only a normal distribution takes min / max'),
    ('[params]\nX = {uniform = [0]}', 'params.X.uniform: expected [a, b] (two finite numbers), got [0]'),
    ('[params]\nX = {choice = []}', 'params.X.choice: expected a non-empty list of choices, got []'),
    ('[payload]\nmass = {choice = [0.1, -1]}' + HELD, 'payload.mass.choice[1]: expected a number of kg >= 0, got -1'),
    ('[realism]\nenabled = true\n[[realism.faults.rotor]]\nrotor = {uniform = [1, 4]}\nefficiency = 1',
     'realism.faults.rotor[0].rotor.uniform: an integer key takes only a {choice = [...]} distribution'),
    ('[realism]\nenabled = true\n[realism.wind]\nturbulence = {uniform = [0, 1]}',
     'realism.wind.turbulence.uniform: a string key takes only a {choice = [...]} distribution'),
    ('seed = {uniform = [0, 1]}', 'seed: expected an integer >= 0, got {uniform = [0, 1]} (this key cannot be a '
                                  'distribution)'),
    ('[[commands.roll]]\nkind = "ramp"\ndeg_per_s = 1\nfrom = {uniform = [0, 5]}\nto = 3',
     'commands.roll[0]: expected from < to for every draw, got uniform [0, 5] and 3'),
    # mutually exclusive, missing, cross-key
    ('[[commands.setpoints]]\nat = 1\nrpy_deg = [1, 0, 0]\n[[commands.roll]]\nkind = "const"\ndeg = 1',
     'commands.roll: commands.setpoints and per-channel terms are mutually exclusive'),
    ('[[commands.setpoints]]\nat = 1\ngripper = true\n[[commands.gripper]]\nat = 1\nhold = true',
     'commands.gripper: commands.setpoints and per-channel terms are mutually exclusive'),
    ('[payload]\nmass = 0.3\nby_gripper = true' + HELD,
     'payload.held: payload.held and payload.by_gripper = true are mutually exclusive'),
    ('[payload]\nmass = 0.3', 'payload: never held: give held = [[t0, t1], ...] (s) or by_gripper = true'),
    ('[payload]\nheld = [[0, 1]]', 'payload.mass: missing'),
    ('[payload]\nmass = 0.3\nheld = [[15, 5]]', 'payload.held[0]: expected t0 < t1, got 15 and 5'),
    ('[payload]\nmass = 0.3\nheld = [[0, 5], [4, 8]]', 'payload.held[1]: expected intervals in increasing order'),
    ('[payload]\nmass = 0.3\nheld = [[0, "never"]]', 'payload.held[0][1]: expected a number of s >= 0 or "inf"'),
    ('[[commands.gripper]]\nat = 3\nhold = true\n[[commands.gripper]]\nat = 2\nhold = false',
     'commands.gripper[1].at: expected times in increasing order, got 3 and 2'),
    ('[[commands.gripper]]\nat = 3', 'commands.gripper[0].hold: missing'),
    ('[[commands.setpoints]]\nat = 1\nnote = "nothing"', 'commands.setpoints[0]: a setpoint sets at least one of'),
    ('[[commands.setpoints]]\nrpy_deg = [0, 0, 0]', 'commands.setpoints[0].at: missing'),
    ('[[commands.setpoints]]\nat = 2\ngripper = true\n[[commands.setpoints]]\nat = 2\ngripper = false',
     'commands.setpoints[1].at: expected times in increasing order'),
    ('[[commands.setpoints]]\nat = 2\njoints_deg = [1, 2, 3]', 'commands.setpoints[0].joints_deg: expected 2 numbers'),
    ('[[commands.q3]]\nkind = "const"\ndeg = 1',
     'commands.q3: the arm has 2 links (vehicle.link_mass): channels q1, q2'),
    ('[vehicle]\nlink_mass = [0.1, 0.1, 0.1]', 'vehicle.link_length: missing: vehicle.link_mass has 3 links'),
    ('[vehicle]\nlink_mass = [0.1, 0.1, 0.1]\nlink_length = [0.5, 0.5]', 'vehicle.link_length: expected 3 numbers'),
    ('[initial]\non_ground = true\naltitude = 5', 'initial.altitude: not used with on_ground = true'),
    ('[initial]\njoints_deg = [0]', 'initial.joints_deg: expected 2 numbers (deg, one per link), got [0]'),
    ('[realism.drag]\nc_lin = 0.1', 'realism.enabled: missing: [realism.drag] is given'),
    ('[realism]\nenabled = true\n[[realism.faults.rotor]]\nrotor = 1', 'realism.faults.rotor[0]: a rotor fault sets '
                                                                        'efficiency and/or delay_steps'),
    ('[score]\nwindow = [5, 5]', 'score.window: expected t0 < t1, got 5 and 5'),
    ('[commands]\nthrust = {choice = ["hover", 0.3]}', 'commands.thrust.choice[0]: expected "hold", "trim" or a '
                                                      'number in [0, 1], got "hover"'),
    # events after the end never act
    ('[[commands.setpoints]]\nat = 25\ngripper = true', 'commands.setpoints[0].at: 25 s is at or after the end of '
                                                       'the flight (duration = 20 s): it would never act'),
    ('duration = 4\n[[delta.y]]\nkind = "step"\nnm = 1\nat = {uniform = [3, 5]}',
     'delta.y[0].at: uniform [3, 5] s is at or after the end of the flight (duration = 4 s)'),
    ('[[commands.q2]]\nkind = "ramp"\ndeg_per_s = 1\nfrom = 20', 'commands.q2[0].from: 20 s is at or after the end'),
    ('[payload]\nmass = 1\nheld = [[30, "inf"]]', 'payload.held[0][0]: 30 s is at or after the end'),
    ('[realism]\nenabled = true\n[[realism.faults.rotor]]\nrotor = 1\nat = 21\nefficiency = 0',
     'realism.faults.rotor[0].at: 21 s is at or after the end'),
]


@pytest.mark.parametrize(("snippet", "message"), BAD, ids=[m[:50] for _, m in BAD])
def test_every_problem_is_one_clear_line(snippet: str, message: str):
    text = snippet if snippet.startswith(("name", "description")) else 'name = "x"\n' + snippet
    with pytest.raises(sf.ScenarioError) as e:
        sf.loads(text, "x.toml")
    msg = str(e.value)
    assert message in msg and "\n" not in msg and msg.startswith("x.toml: ")
    assert isinstance(e.value, ValueError)


def test_a_toml_syntax_error_is_one_line_with_line_and_column():
    with pytest.raises(sf.ScenarioError) as e:
        sf.loads('name = "x"\n\nduration = = 3\n', "x.toml")
    msg = str(e.value)
    assert msg.startswith("x.toml: TOML syntax error: ") and "line 3" in msg and "column" in msg and "\n" not in msg


def test_load_names_the_file_and_hashes_its_bytes(tmp_path: Path):
    p = tmp_path / "payload.toml"
    p.write_bytes(b'name = "p"\n[payload]\nmass = "heavy"\nheld = [[0, 1]]\n')
    with pytest.raises(sf.ScenarioError, match=r'^.*payload\.toml: payload\.mass: expected a number of kg >= 0 or a '
                                               r'distribution, got "heavy"$'):
        sf.load(p)
    data = 'name = "p"  # ü\n'.encode()
    p.write_bytes(data)
    f = sf.load(p)
    assert f.content_hash == hashlib.sha256(data).hexdigest() and f.source == str(p)
    assert f.nominal().meta()["content_hash"] == f.content_hash
    p.write_bytes(b'name = "\xff"\n')
    with pytest.raises(sf.ScenarioError, match="not UTF-8"):
        sf.load(p)
    with pytest.raises(sf.ScenarioError, match="cannot read"):
        sf.load(tmp_path / "missing.toml")


# == shipped files ===================================================================================================

def test_shipped_names_resolve_to_files_that_load():
    names = sf.shipped_names()
    assert names == ("1", "2", "3", "4", "5", "6", "7", "payload", "stress-10xd2", "stress-dstep", "stress-dstep2",
                     "stress-payload0", "demo", "free")
    assert sf.shipped("5").name == "case5.toml" and sf.shipped("case5") == sf.shipped("5")
    assert sorted(p.name for p in sf.SCENARIO_DIR.glob("*.toml")) == sorted(sf.shipped(n).name for n in names)
    for n in names:
        f = sf.load(sf.resolve(n))
        assert f.name == n and f.distributions == {} and f.nominal().criteria.for_controller("baseline").empty


def test_resolve_takes_a_path_and_refuses_anything_else(tmp_path: Path):
    p = tmp_path / "mine.toml"
    p.write_text('name = "mine"\n')
    assert sf.resolve(p) == p and sf.resolve(str(p)) == p
    with pytest.raises(sf.ScenarioError, match=r"^paylod: neither a shipped scenario nor a file; shipped scenarios: "
                                               r"1, 2, 3, 4, 5, 6, 7, payload, .*, demo, free$"):
        sf.resolve("paylod")
    with pytest.raises(sf.ScenarioError, match="no such file"):
        sf.resolve(tmp_path / "nope.toml")
    with pytest.raises(sf.ScenarioError, match='did you mean "payload"'):
        sf.shipped("paylod")


# What the thesis (Tables 4.4-4.6) and docs/spec/control.md say each shipped scenario is, written out by hand:
# controllers, profile, thrust, gamma_w = gamma_v, Delta, payload, the thesis' RMS (Tables 4.7, 4.8), duration.
D1, D2 = "delta1", "delta2"
SHIPPED = {
    "1": (("baseline",), "phi1", "trim", None, None, None, {"baseline": 0.7907}, 20.0),
    "2": (("baseline",), "phi2", "trim", None, None, None, {"baseline": 4.2580}, 20.0),
    "3": (("baseline",), "phi3", "trim", None, None, None, {"baseline": 1.4980}, 20.0),
    "4": (("baseline", "adaptive"), "phi1", "trim", 0.08, D2, None, {"baseline": 3.3648, "adaptive": 0.8721}, 20.0),
    "5": (("baseline", "adaptive"), "phi1", "trim", 0.05, D1, None, {"baseline": 2.0551, "adaptive": 0.8149}, 20.0),
    "6": (("baseline", "adaptive"), "phi2", "trim", 0.07, D1, None, {"baseline": 5.1627, "adaptive": 4.0739}, 20.0),
    "7": (("baseline", "adaptive"), "phi3", "trim", 0.2, D1, None, {"baseline": 2.7159, "adaptive": 1.6394}, 20.0),
    "payload": (("baseline", "adaptive"), "phi1", "hold", 0.05, None, ((5.0, 15.0),), {}, 20.0),
    "stress-10xd2": (("baseline", "adaptive"), "phi1", "trim", 0.08, "10 delta2", None, {}, 20.0),
    "stress-dstep": (("baseline", "adaptive"), "phi1", "trim", 0.05, "delta1 + step1", None, {}, 20.0),
    "stress-dstep2": (("baseline", "adaptive"), "phi1", "trim", 0.05, "delta1 + step2", None, {}, 20.0),
    "stress-payload0": (("baseline", "adaptive"), "phi1", "hold", 0.05, None, ((0.0, math.inf),), {}, 20.0),
    "demo": (("adaptive", "baseline"), "ground", "hold", None, None, "gripper", {}, 30.0),
    "free": (("baseline", "adaptive"), None, "hold", None, None, "gripper", {}, math.inf),
}
PAYLOAD_KG = 0.3


def test_shipped_files_say_what_the_thesis_cases_are():
    for name, (ctls, profile, thrust, gamma, delta, held, ref, duration) in SHIPPED.items():
        s = sf.load(sf.shipped(name)).nominal()
        assert (s.controllers, s.commands.thrust, dict(s.reference), s.duration) == (ctls, thrust, ref, duration), name
        assert s.commands.filtered == (profile not in ("phi1",)), name
        assert s.commands.scripted == (profile is not None), name
        for c in ctls:
            want = {} if gamma is None else {"NN_GAMMA_W": gamma, "NN_GAMMA_V": gamma}
            assert s.params_for(c) == want, (name, c)
        assert s.delta.empty == (delta is None), name
        if held is None:
            assert s.payload is None, name
        else:
            assert s.payload.mass == PAYLOAD_KG and s.payload.offset == s.payload.inertia == (0.0, 0.0, 0.0)
            assert s.payload.by_gripper == (held == "gripper") and s.payload.held == (() if held == "gripper" else held)
        assert s.vehicle.is_thesis and s.initial.is_default and s.realism == sf.Realism() and s.sampled == {}


# Today's command profiles as the thesis writes them (Eq. 4.3) and docs/spec/control.md's joint commands: the reference
# the shipped files are checked against to the bit (the code that flew them before the files, copied here).
A1, A2, A3 = math.radians(6.0), math.radians(6.0), math.radians(10.0)
Q1_AMP, Q2_AMP, Q_RATE = math.radians(30.0), math.radians(20.0), 0.5


def euler_command(profile: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if profile == "phi1":
        s_, c_ = math.sin(t), math.cos(t)
        return A1 * np.array([s_, c_, s_]), A1 * np.array([c_, -s_, c_]), A1 * np.array([-s_, -c_, -s_])
    if profile == "phi2":
        sign = 1.0 if (t % 16.0) < 8.0 else -1.0
        return sign * A2 * np.array([1.0, 1.0, 0.0]), np.zeros(3), np.zeros(3)
    return A3 * np.array([1.0, 1.0, 0.0]), np.zeros(3), np.zeros(3)


def joint_command(t: float) -> tuple[np.ndarray, np.ndarray]:
    s_, c_ = math.sin(Q_RATE * t), math.cos(Q_RATE * t)
    return np.array([Q1_AMP * s_, Q2_AMP * s_]), Q_RATE * np.array([Q1_AMP * c_, Q2_AMP * c_])


@pytest.mark.parametrize("case", [n for n, v in SHIPPED.items() if v[1] in ("phi1", "phi2", "phi3")])
def test_shipped_commands_are_the_thesis_profiles_to_the_bit(case: str):
    # GIVEN a shipped file's command channels WHEN evaluated at every control step (both ways of writing t)
    profile = SHIPPED[case][1]
    c = sf.load(sf.shipped(case)).nominal().commands
    ts = times()
    want = bits([np.concatenate(euler_command(profile, t) + joint_command(t)) for t in ts])
    got = bits([sum(c.euler_command(t), ()) + sum(c.joint_command(t), ()) for t in ts])
    # THEN values, rates and accelerations are the profile's to the last bit, signs of zero included (phi2's yaw
    # is -0.0 in its negative half-period)
    assert np.array_equal(want, got)
    if profile == "phi2":
        assert np.signbit(got[:, 2].view(np.float64)).sum() == 2 * 3200
    qdd = np.array([[s_.accel(t) for s_ in c.q] for t in ts])                   # accel: -omega^2 q
    assert np.allclose(qdd, -0.25 * want[:, 9:11].view(np.float64), rtol=0, atol=1e-15)
    assert not any(c.gripper_command(t) for t in ts) or case == "payload"


def delta1(t: float) -> np.ndarray:
    """Delta1 of Eq. (4.4), N m."""
    return np.array([0.3 * math.cos(t), -0.2 * math.sin(t / 2.0), 0.05 * math.sin(t / 3.0)])


def delta2(t: float) -> np.ndarray:
    """Delta2 of Eq. (4.4), N m."""
    return np.array([math.sin(t), 0.0, 0.0])


def stepped(step: tuple[float, float, float]):
    return lambda t: delta1(t) + np.asarray(step) if t >= 5.0 else delta1(t)


def test_shipped_delta_is_the_thesis_delta_to_the_bit_at_rk4_sub_times():
    want = {"4": delta2, "5": delta1, "6": delta1, "7": delta1, "stress-10xd2": lambda t: 10.0 * delta2(t),
            "stress-dstep": stepped((1.0, -1.0, 0.2)), "stress-dstep2": stepped((2.0, -2.0, 0.4))}
    # t_us, t_us + dt/2, t_us + dt of every step, as plant.Plant evaluates it; and k * 2500e-6
    ts = [(k * (DT_US // 2)) * 1e-6 for k in range(2 * STEPS + 1)] + times()[:STEPS]
    for name, ref in want.items():
        d = sf.load(sf.shipped(name)).nominal().delta
        assert np.array_equal(bits([ref(t) for t in ts]), bits([d.value(t) for t in ts])), name
        assert hexes(ref(7.3)) == hexes(d(7.3)) and isinstance(d(7.3), np.ndarray)
    from plant.payload import delta1 as plant_delta1
    from plant.payload import delta2 as plant_delta2
    assert all(hexes(plant_delta1(t)) == hexes(delta1(t)) and hexes(plant_delta2(t)) == hexes(delta2(t))
               for t in ts[:100])


#: The `gcs demo` profile as the README and gcs/demo.py describe it (ground steps: sim time, roll pitch yaw deg as a
#: ground tool sends them, joints deg, gripper; None keeps what is in force), 30 s long.
DEMO_STEPS = (
    (1.0, (0.0, 0.0, 0.0), None, None),
    (3.0, (10.0, 0.0, 0.0), None, None),
    (7.0, (0.0, 10.0, 0.0), None, None),
    (11.0, (0.0, 0.0, 30.0), None, None),
    (15.0, (0.0, 0.0, 30.0), (30.0, 0.0), None),
    (18.0, None, (30.0, 0.0), True),
    (20.0, (5.0, 0.0, 30.0), (-30.0, 20.0), None),
    (24.0, (0.0, 0.0, 0.0), (0.0, 0.0), False),
)


def test_shipped_demo_is_the_gcs_demo_profile_to_the_bit():
    from plant.frames import euler_from_quat, quat_from_euler
    from plant.hil import contract as hil

    c = sf.load(sf.shipped("demo")).nominal().commands
    assert c.frame == "mavlink" and c.mode == "setpoints" and c.filtered
    assert tuple((sp.at, sp.rpy_deg, sp.joints_deg, sp.gripper) for sp in c.setpoints) == DEMO_STEPS
    ts = [(k * DT_US) * 1e-6 for k in range(30 * 400 + 400)]
    for t in ts[::7]:
        # the targets in force: level, arm at 0, gripper open before the first step; each step replaces what it names
        euler, q, grip = np.zeros(3), np.zeros(2), False
        for t_s, rpy, joints, g in DEMO_STEPS:
            if t < t_s:
                break
            if rpy is not None:          # a ground tool's attitude, as the fcu converts it
                euler = euler_from_quat(hil.quat_from_mav(quat_from_euler(*np.radians(rpy))))
            if joints is not None:
                q = np.radians(joints)
            if g is not None:
                grip = g
        assert hexes(c.euler_command(t)[0]) == hexes(euler) and hexes(c.joint_command(t)[0]) == hexes(q)
        assert c.gripper_command(t) == grip
        assert c.euler_command(t)[1:] == ((0.0,) * 3,) * 2 and c.joint_command(t)[1] == (0.0, 0.0)


def test_shipped_payload_schedules_and_gripper_are_the_cases():
    for name in ("payload", "stress-payload0"):
        s = sf.load(sf.shipped(name)).nominal()
        a, b = SHIPPED[name][5][0]
        for t in times()[STEPS:] + [1e6]:
            assert s.payload.held_at(t) == (a <= t < b)
            # the payload case's gripper says hold while it is held; stress-payload0 never commands it
            assert s.commands.gripper_command(t) == (name == "payload" and a <= t < b)


# == documentation and layering =======================================================================================

def _all_keys() -> set[str]:
    keys = set()
    for name in dir(sf):
        if name.endswith("_KEYS") and isinstance(getattr(sf, name), tuple):
            keys |= set(getattr(sf, name))
    for kinds in (sf.COMMAND_TERMS, sf.DELTA_TERMS):
        keys |= set(kinds) | {k for v in kinds.values() for k in v}
    return keys | {"q1", "q2", "kind"}


def test_every_key_is_documented_in_format_md_and_the_module_docstring():
    md = (sf.SCENARIO_DIR / "FORMAT.md").read_text()
    doc = sf.__doc__ or ""
    missing_md = sorted(k for k in _all_keys() if f"`{k}`" not in md and k not in md)
    missing_doc = sorted(k for k in _all_keys() if k not in doc)
    assert not missing_md and not missing_doc, (missing_md, missing_doc)
    for k in ("held", "by_gripper", "rms_deg_max", "turbulence", "rotor_time_constant_scale",
              "[[commands.setpoints]]", "[[realism.faults.rotor]]", "[params.<controller>]"):
        assert f"`{k}`" in md


def test_the_module_is_pure_data_in_the_lowest_layer(procs):
    tree = ast.parse((ROOT / "plant" / "scenario_file.py").read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert not imported & {"fcu", "gcs", "numba", "pymavlink", "rerun"}
    code = "import sys, plant.scenario_file; print(sorted({m.split('.')[0] for m in sys.modules}))"
    r = procs.run([sys.executable, "-c", code], cwd=ROOT, timeout=60, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert not set(ast.literal_eval(out)) & {"fcu", "gcs", "numba", "pymavlink", "rerun"}
