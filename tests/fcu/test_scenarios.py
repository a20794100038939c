"""The fcu's interpreter of scenario files (fcu.scenarios): parameters, targets, what it refuses, ground steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcu import scenarios as fscen
from plant import scenario_file as sf
from plant import scenarios as pscen
from plant.frames import euler_from_quat, quat_from_euler
from plant.hil.contract import quat_from_mav

A6, A10 = math.radians(6.0), math.radians(10.0)


def test_every_shipped_name_has_both_halves():
    # GIVEN the names today's commands use WHEN each is read by both interpreters THEN both halves exist
    assert set(fscen.REPRODUCE_CASES) | set(fscen.STRESS_CASES) | {"demo"} <= set(fscen.NAMES)
    assert set(fscen.NAMES) | {"free"} == set(pscen.names()) == set(sf.shipped_names())
    for name in pscen.names():
        assert fscen.get(name).name == pscen.get(name).name == name
    assert not set(fscen.STRESS_CASES) & set(fscen.REPRODUCE_CASES)


@pytest.mark.parametrize(("name", "controller", "want"), [
    # Table 4.6's gamma (set for both, the baseline flies with the NN off), the thesis' trim thrust, no envelope
    ("4", "baseline", {"NN_ENABLE": 0.0, "CTL_MODE": 0.0, "ALT_HOLD": 0.0, "SAF_EN": 0.0, "NN_GAMMA_W": 0.08,
                       "NN_GAMMA_V": 0.08}),
    ("4", "adaptive", {"NN_ENABLE": 1.0, "CTL_MODE": 0.0, "ALT_HOLD": 0.0, "SAF_EN": 0.0, "NN_GAMMA_W": 0.08,
                       "NN_GAMMA_V": 0.08}),
    ("7", "adaptive", {"NN_ENABLE": 1.0, "CTL_MODE": 0.0, "ALT_HOLD": 0.0, "SAF_EN": 0.0, "NN_GAMMA_W": 0.2,
                       "NN_GAMMA_V": 0.2}),
    ("1", "baseline", {"NN_ENABLE": 0.0, "CTL_MODE": 0.0, "ALT_HOLD": 0.0, "SAF_EN": 0.0}),
    ("payload", "adaptive", {"NN_ENABLE": 1.0, "CTL_MODE": 0.0, "ALT_HOLD": 1.0, "SAF_EN": 0.0, "NN_GAMMA_W": 0.05,
                             "NN_GAMMA_V": 0.05}),
    ("demo", "adaptive", {"NN_ENABLE": 1.0, "CTL_MODE": 0.0, "ALT_HOLD": 1.0, "SAF_EN": 0.0}),
    ("free", "baseline", {"NN_ENABLE": 0.0, "CTL_MODE": 0.0, "ALT_HOLD": 1.0}),   # not scripted: the envelope on
])
def test_the_parameters_a_shipped_scenario_flies(name, controller, want):
    fs = fscen.get(name)
    assert fs.params(controller) == want
    assert fs.gamma(controller) == (want.get("NN_GAMMA_W") if controller == "adaptive" else None)
    # a controller the file does not list flies it too, with the file's common [params]; an unknown one is refused
    assert fscen.get("1").params("adaptive") == {**fscen.get("1").params("baseline"), "NN_ENABLE": 1.0}
    with pytest.raises(ValueError, match="unknown controller 'adaptve'; did you mean adaptive"):
        fscen.get("1").params("adaptve")


def test_phi1_targets_are_unfiltered_with_their_analytic_derivatives():
    # GIVEN case 5 (phi1 = 6 deg [sin t, cos t, sin t], joints 30/20 deg sin(0.5 t)) at a few times
    fs = fscen.get("5")
    for t_us in (0, 1_234_500, 7_502_500, 19_997_500):
        t = t_us * 1e-6
        tgt = fs.target(t_us)
        # THEN the target is the profile, its rate and acceleration, used as given (no filter), no thrust in it
        assert not tgt.filtered and tgt.thrust is None and not tgt.gripper
        assert np.allclose(tgt.euler, A6 * np.array([math.sin(t), math.cos(t), math.sin(t)]), rtol=0, atol=1e-15)
        assert np.allclose(tgt.euler_dot, A6 * np.array([math.cos(t), -math.sin(t), math.cos(t)]), atol=1e-15)
        assert np.allclose(tgt.euler_ddot, -tgt.euler, atol=1e-15)
        q_amp = np.radians([30.0, 20.0])
        assert np.allclose(tgt.q, q_amp * math.sin(0.5 * t), atol=1e-15)
        assert np.allclose(tgt.q_dot, 0.5 * q_amp * math.cos(0.5 * t), atol=1e-15)
        assert np.array_equal(fs.raw_command(t_us), tgt.euler) and np.array_equal(fs.joint_command(t_us), tgt.q)


def test_phi2_and_phi3_targets_go_through_the_filter():
    f2, f3 = fscen.get("2"), fscen.get("3")
    assert f2.filtered and f3.filtered
    for t_us, sign in ((0, 1.0), (7_997_500, 1.0), (8_000_000, -1.0), (15_000_000, -1.0), (16_000_000, 1.0)):
        assert np.array_equal(f2.target(t_us).euler, sign * np.array([A6, A6, 0.0]))
        assert f2.target(t_us).filtered
    assert np.array_equal(f3.target(12_345_000).euler, np.array([A10, A10, 0.0]))


def test_the_payload_case_commands_the_gripper_while_it_holds():
    fs = fscen.get("payload")
    assert [fs.target(t).gripper for t in (0, 4_997_500, 5_000_000, 14_997_500, 15_000_000)] == \
        [False, False, True, True, False]


def test_a_thrust_fraction_is_the_targets_thrust_and_leaves_alt_hold_alone():
    f = sf.loads('name = "t"\n[commands]\nthrust = 0.4\n[[commands.roll]]\nkind = "const"\ndeg = 5\n', "t.toml")
    fscen.check(f)
    fs = fscen.of(f.nominal())
    assert fs.target(0).thrust == 0.4 and "ALT_HOLD" not in fs.params("baseline")
    assert fs.params("baseline")["SAF_EN"] == 0.0 and np.isclose(fs.target(0).euler[0], math.radians(5))


def test_the_file_params_win_over_the_interpreters_own():
    f = sf.loads('name = "p"\ncontrollers = ["baseline", "adaptive"]\n[params]\nSAF_EN = 1\nSMC_EPS = 0.1\n'
                 '[params.adaptive]\nSMC_EPS = 0.2\n[[commands.roll]]\nkind = "const"\ndeg = 1\n', "p.toml")
    fscen.check(f)
    fs = fscen.of(f.nominal())
    assert fs.params("baseline") == {"NN_ENABLE": 0.0, "CTL_MODE": 0.0, "ALT_HOLD": 1.0, "SAF_EN": 1.0,
                                     "SMC_EPS": 0.1}
    assert fs.params("adaptive") == {"NN_ENABLE": 1.0, "CTL_MODE": 0.0, "ALT_HOLD": 1.0, "SAF_EN": 1.0,
                                     "SMC_EPS": 0.2}


def test_a_controller_is_one_registry_entry(monkeypatch):
    # GIVEN a fourth controller the fcu learns as one entry of the registry (its own selecting parameter)
    monkeypatch.setitem(fscen.REGISTRY, "other", fscen.Controller("other", "a test law",
                                                                  (("NN_ENABLE", 0.0), ("SMC_KS1_R", 2.0)), True))
    f = sf.loads('name = "r"\ncontrollers = ["other", "baseline"]\n[[commands.roll]]\nkind = "const"\ndeg = 1\n')
    # WHEN a file names it THEN the fcu checks and flies it with what its entry says, nothing else to edit
    fscen.check(f)
    fs = fscen.of(f.nominal())
    assert fs.controllers == ("other", "baseline")
    assert fs.params("other") == {"NN_ENABLE": 0.0, "SMC_KS1_R": 2.0, "ALT_HOLD": 1.0, "SAF_EN": 0.0}
    assert fs.gamma("other") is None
    assert fscen.describe("other") == "other (a test law)"
    # AND it flies a file that does not list it too, with the file's common [params] (any controller flies any file)
    assert fscen.of(sf.loads('name = "s"\ncontrollers = ["baseline"]\n').nominal()).params("other")["SMC_KS1_R"] == 2.0
    monkeypatch.setitem(fscen.REGISTRY, "other", fscen.Controller("other", "a test law", (("CTL_MODE", 1.0),), False))
    assert fscen.of(sf.loads('name = "s"\ncontrollers = ["baseline"]\n').nominal()).params("other")["CTL_MODE"] == 1.0


BAD = [
    ('controllers = ["baseline", "adaptve"]',
     'x.toml: controllers[1]: unknown controller "adaptve"; did you mean "adaptive"? (the fcu flies: baseline, '
     'adaptive, robust)'),
    ('[params]\nSMC_EPSS = 0.1', 'x.toml: params.SMC_EPSS: unknown parameter; did you mean "SMC_EPS"?'),
    ('[params]\nSMC_EPS = 100', 'x.toml: params.SMC_EPS: 100 is out of range [0.0001, 10]'),
    ('[params]\nNN_SEED = 1.5', 'x.toml: params.NN_SEED: a seed is an integer, got 1.5'),
    ('[params]\nSAF_EN = 0.5', 'x.toml: params.SAF_EN: a switch takes 0 or 1, got 0.5'),
    ('[params]\nALT_KP = {uniform = [1, 30]}',
     'x.toml: params.ALT_KP: uniform [1, 30] can draw 30, which the fcu refuses: 30 is out of range [0, 20] 1/s'),
    ('controllers = ["baseline", "adaptive"]\n[params.adaptive]\nNN_GAMMA_W = {choice = [0.05, -1]}',
     'x.toml: params.adaptive.NN_GAMMA_W: choice [0.05, -1] can draw -1'),
    ('[vehicle]\nlink_mass = [0.1, 0.1, 0.1]\nlink_length = [0.5, 0.5, 0.5]',
     "x.toml: vehicle.link_mass: the fcu flies the thesis' 2-link arm (its nominal model), this vehicle has 3 links"),
]


@pytest.mark.parametrize(("snippet", "message"), BAD, ids=[m[:60] for _, m in BAD])
def test_what_the_fcu_refuses_is_one_clear_line(snippet, message):
    f = sf.loads('name = "x"\n' + snippet, "x.toml")          # the format itself accepts it
    with pytest.raises(sf.ScenarioError) as e:
        fscen.check(f)
    assert message in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_load_reads_a_file_and_its_samples(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('name = "s"\nseed = 4\n[[commands.pitch]]\nkind = "step"\ndeg = {uniform = [1, 9]}\nat = 1\n')
    nominal, s3 = fscen.load(p), fscen.load(str(p), 3)
    assert nominal.scenario.sample is None and s3.scenario.sample == 3
    assert math.isclose(nominal.raw_command(2_000_000)[1], math.radians(5.0))
    assert s3.raw_command(2_000_000)[1] == math.radians(sf.load(p).sample(3).sampled["commands.pitch[0].deg"])
    assert fscen.load("5") is fscen.get("5")
    with pytest.raises(sf.ScenarioError, match="neither a shipped scenario nor a file"):
        fscen.load("no-such-case")


def test_ground_steps_replay_what_a_ground_tool_sends():
    # GIVEN ground steps, two of them at the same time (a wire schedule can land two commands on one step)
    steps = ((1.0, (10.0, 0.0, 0.0), None, None), (2.0, None, (30.0, 0.0), None), (2.0, None, None, True),
             (3.0, (0.0, 5.0, 30.0), None, False))
    fs = fscen.ground_steps("steps (test)", steps)
    # THEN the target at any time is the last of each command sent before it, as the fcu converts them
    assert fs.controllers == ("adaptive", "baseline") and fs.alt_hold and fs.filtered and fs.duration_s == math.inf
    for t_us, rpy, q_deg, grip in ((0, (0, 0, 0), (0, 0), False), (1_500_000, (10, 0, 0), (0, 0), False),
                                   (2_000_000, (10, 0, 0), (30, 0), True), (9_000_000, (0, 5, 30), (30, 0), False)):
        tgt = fs.target(t_us)
        want = euler_from_quat(quat_from_mav(quat_from_euler(*np.radians(rpy))))
        assert np.array_equal(tgt.euler, want) and np.array_equal(tgt.q, np.radians(q_deg))
        assert tgt.gripper == grip and tgt.filtered and np.array_equal(tgt.q_dot, np.zeros(2))
