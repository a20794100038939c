"""Tests of the robust attitude law (CTL_MODE 1, fcu.robust): the thesis' law untouched, the inversion of the whole
nominal AB model, the priority mixer, the composite estimate, determinism on the wire path, the safety envelope
around it, and the criteria it was built to meet on the named flights (against the thesis' baseline and NN flown
alongside).

Expectations come from the nominal AB model itself (`plant.kernels.ab_kernel`), the mixer's equations, the flights
of the thesis' law and hand-derived timings; never from the robust law's own diagnostics alone.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from fcu import controller as ctl
from fcu import kernels as K
from fcu import params as fp
from fcu import robust as R
from fcu import scenarios as fscen
from fcu.layouts import DIAG, GI, STATE, D, S
from gcs import sim
from plant import scenario_file as sf
from plant.frames import quat_from_euler
from plant.hil import contract as hil
from plant.hil.contract import MEAS
from plant.kernels import ab_kernel, gyro_torque, mixer
from plant.model import default_model
from plant.state import Layout, initial_state

MODEL = default_model()
DT = 0.0025
TOL_EXACT = 1e-12
TOL_ID = 1e-9                 # identities through a 6x6 Cholesky solve and a 3x3 inverse
ROBUST = {"CTL_MODE": 1.0}
TILT_LOST_DEG = 60.0          # a flight that tilts beyond this has lost control (bench/robust_eval.py's rule)
RP_MAX_DSTEP2_DEG = 10.0      # roll/pitch error bound while yaw saturates in stress-dstep2
WITHIN_2_3 = 1.01             # cases 2 and 3 (on the command filter's floor) within 1 % of the baseline
LAG = 1.4                     # a slower rotor than the fcu models: the plant's time constant / the fcu's


def meas_of(euler, w_B, q=None, q_dot=None, tau=None) -> np.ndarray:
    """A float64 measurement vector (no wire rounding) for the pure-core tests."""
    z2 = np.zeros(2)
    return MEAS.pack(2, quat=quat_from_euler(*euler), w_B=w_B, q=z2 if q is None else q,
                     q_dot=z2 if q_dot is None else q_dot, tau=z2 if tau is None else tau, p_W=[0.0, 0.0, 10.0])


def other_rb_values() -> dict[str, float]:
    """Every RB_* parameter away from its default: its maximum, or its minimum where the default is the maximum."""
    return {p.name: (p.max if p.default != p.max else p.min) for p in fp.PARAMS if p.name.startswith("RB_")}


def resolved(text: str, source: str) -> sf.Scenario:
    """The nominal flight of a scenario file given as TOML text (checked by the format and the fcu)."""
    f = sf.loads(text, source)
    fscen.check(f)
    return f.nominal()


def shipped_text(name: str) -> str:
    """A shipped scenario file's TOML text."""
    return sf.shipped(name).read_text()


# --- the thesis' law is untouched -------------------------------------------------------------------------------

def test_robust_parameters_do_not_touch_the_thesis_law():
    # GIVEN random states, measurements and targets, and the thesis' law (CTL_MODE 0, baseline and NN)
    rng = np.random.default_rng(3)
    rb = {p.name: p.max if p.unit != "bool" else 1.0 for p in fp.PARAMS if p.name.startswith("RB_")}
    for nn in (0.0, 1.0):
        g0 = fp.gains_from_params({"NN_ENABLE": nn})
        g1 = fp.gains_from_params({"NN_ENABLE": nn, **rb})
        s0 = s1 = ctl.initial_state()
        for _ in range(50):
            m = meas_of(rng.uniform(-0.3, 0.3, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 2),
                        rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2))
            t = ctl.Target(euler=rng.uniform(-0.3, 0.3, 3), q=rng.uniform(-1, 1, 2))
            # WHEN both step with every robust parameter at an extreme
            s0, o0, d0 = ctl.step(s0, g0, m, t)
            s1, o1, d1 = ctl.step(s1, g1, m, t)
            # THEN the outputs are the same bit for bit, and the robust state entries stay zero
            assert o0.omega_c.tobytes() == o1.omega_c.tobytes() and d0.x.tobytes() == d1.x.tobytes()
            assert s0.x.tobytes() == s1.x.tobytes()
            assert not np.any(s1.x[S.RB_INIT:S.INT_Q])


@pytest.mark.parametrize("scenario, controller", [("5", "adaptive"), ("stress-dstep", "baseline")])
def test_thesis_flights_are_bit_for_bit_whatever_the_robust_parameters(scenario, controller):
    # GIVEN a thesis flight at the defaults, and the same flight with every RB_* parameter elsewhere
    a = sim.run(scenario, controller, 20.0)
    b = sim.run(scenario, controller, 20.0, other_rb_values())
    # THEN the trajectory and the commands are the same to the bit (CTL_MODE 0 never reads them)
    assert a.x.tobytes() == b.x.tobytes() and a.omega_c.tobytes() == b.omega_c.tobytes()
    assert np.all(np.isfinite(a.x))


# --- the law on the nominal model -------------------------------------------------------------------------------

def test_hover_at_rest_commands_hover():
    # GIVEN hover: level, at rest, arm at q = 0, a level unfiltered target, trim thrust
    g = fp.gains_from_params({**ROBUST, "ALT_HOLD": 0})
    tgt = ctl.Target(euler=np.zeros(3), filtered=False)
    s, out, d = ctl.step(ctl.initial_state(), g, meas_of(np.zeros(3), np.zeros(3)), tgt)
    # THEN no moment is asked for and every rotor runs at the hover speed
    assert np.all(np.abs(d.u_baseline) <= TOL_EXACT)
    assert np.allclose(out.omega_c, MODEL.omega_hover, rtol=1e-12, atol=0.0)
    # AND the next step, at rest still, stays there (the rotor model started at hover, the residual is zero)
    s, out, d = ctl.step(s, g, meas_of(np.zeros(3), np.zeros(3)), tgt)
    assert np.allclose(out.omega_c, MODEL.omega_hover, rtol=1e-12, atol=0.0)
    assert np.all(np.abs(d.nn_delta) <= TOL_EXACT)


@pytest.mark.parametrize("seed", range(5))
def test_inner_law_inverts_the_whole_nominal_ab_model(seed):
    # GIVEN a random state of the nominal vehicle (arm swung, moving), no margin (c = 1), no lead, Delta_hat = 0
    rng = np.random.default_rng(seed)
    g = fp.gains_from_params({**ROBUST, "ALT_HOLD": 0, "RB_JSCL_X": 1, "RB_JSCL_Y": 1, "RB_JSCL_Z": 1,
                              "RB_LEAD": 0, "RB_KS2_X": 0.3, "RB_KS2_Y": 0.2, "RB_KS2_Z": 0.1})
    eul = rng.uniform(-0.2, 0.2, 3)
    w = rng.uniform(-0.5, 0.5, 3)
    q, qd, tau = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(-0.5, 0.5, 2)
    m = meas_of(eul, w, q, qd, tau)
    x = ctl.initial_state().x.copy()
    x[S.INT_E2:S.INT_E2 + 3] = rng.uniform(-0.05, 0.05, 3)
    tgt = ctl.Target(euler=eul + rng.uniform(-0.02, 0.02, 3), filtered=False, euler_dot=rng.uniform(-0.1, 0.1, 3))
    # WHEN one step runs and the nominal AB model is driven by the moment it asks for (u, delivered at once)
    _, out, d = ctl.step(ctl.ControllerState(x, 2), g, m, tgt)
    u = d.u_baseline
    ga = np.zeros(3)
    gyro_torque(MODEL.rotor, w, np.full(4, MODEL.omega_hover), ga)     # the rotor model starts at hover
    f0 = np.concatenate((u - ga, [0.0, 0.0, d.thrust]))
    a0, qdd, Is, bs = np.empty(6), np.empty(2), np.empty((6, 6)), np.empty(6)
    ab_kernel(MODEL.inertia6, MODEL.link_R0, MODEL.link_p, np.zeros((6, 6)), w, np.zeros(3), q, qd, tau, f0, a0,
              qdd, Is, bs)
    # THEN sigma2_dot = Omega_dot - Omega_c_dot + Lambda2 e2 is the reaching law -Kp2 sigma2 - Ks2 sat(sigma2) (R.4)
    s2 = d.sigma2
    sat = 2.0 / math.pi * np.arctan(s2 / g["RB_EPS"])
    s2dot = a0[:3] - d.Omega_c_dot + g.axes("RB_LAM2") * d.e2
    assert np.allclose(s2dot, -g.axes("RB_KP2") * s2 - g.axes("RB_KS2") * sat, atol=TOL_ID, rtol=0.0)


@pytest.mark.parametrize("seed", range(3))
def test_priority_mixer_keeps_roll_and_pitch(seed):
    # GIVEN random wrenches, many beyond what the rotors give in yaw (and some in roll/pitch)
    rng = np.random.default_rng(seed)
    b, d, wmax = MODEL.b, MODEL.d, MODEL.omega_max
    for _ in range(500):
        T = rng.uniform(10.0, 100.0)
        mx, my = rng.uniform(-8, 8, 2)
        mz = rng.uniform(-1.5, 1.5)
        for boost in (0.0, 0.3):
            om = np.empty(4)
            dT = R.priority_mixer(MODEL.rotor, mx, my, mz, T, boost, om)
            wr = np.empty(4)
            mixer(MODEL.rotor, om, wr)
            # THEN every rotor is within [0, omega_max]
            assert np.all(om >= 0.0) and np.all(om <= wmax * (1 + 1e-12))
            lim = 2 * d * b * min(T / (4 * b), wmax ** 2 - T / (4 * b))
            # roll and pitch are delivered whenever they fit alone, whatever yaw asked for
            for k, mk in ((0, mx), (1, my)):
                want = max(-lim, min(lim, mk))
                assert math.isclose(wr[k], want, rel_tol=1e-9, abs_tol=1e-9)
            # the thrust is the one asked for plus the boost, the boost bounded and only for yaw
            assert math.isclose(wr[3], T + dT, rel_tol=1e-9) and 0.0 <= dT <= boost * T * (1 + 1e-12)
            # yaw never exceeds the demand and keeps its sign
            assert abs(wr[2]) <= abs(mz) + 1e-9 and wr[2] * mz >= -1e-12
            if boost == 0.0:
                assert dT == 0.0


#: An unknown constant moment on the body, N m (thesis body frame), as a scenario file's [delta].
CONST_MOMENT_NM = (0.5, -0.4, 0.05)
CONST_DELTA = "".join(f'\n[[delta.{a}]]\nkind = "const"\nnm = {v!r}\n' for a, v in zip("xyz", CONST_MOMENT_NM,
                                                                                        strict=True))


def test_composite_estimate_learns_a_constant_moment():
    # GIVEN case 1's file with an unknown constant moment on the body added, flown 6 s
    sc = resolved(shipped_text("1") + CONST_DELTA, "<case 1 + constant moment>")
    r = sim.run(sc, "robust", 6.0)
    # THEN Delta_hat converges to it (the arm's motion is in beta*part), and the attitude error stays small
    late = r.time_us * 1e-6 > 4.0
    assert np.allclose(r.nn_delta[late].mean(axis=0), CONST_MOMENT_NM, atol=0.02)
    assert np.degrees(np.max(np.linalg.norm(r.err[late], axis=1))) < 0.2


def test_the_nn_plays_no_part_in_the_robust_law():
    # GIVEN case 5 flown by the robust law, with NN_ENABLE off (the controller's default) and on
    a = sim.run("5", "robust", 20.0)
    b = sim.run("5", "robust", 20.0, {"NN_ENABLE": 1.0})
    # THEN the trajectory is the same to the bit, and the NN never flew
    assert a.x.tobytes() == b.x.tobytes()
    assert not np.any(b.W_norm) and b.counts["fallback_steps"] == 0


# --- the wire path, switching, the vectors ------------------------------------------------------------------------

@pytest.mark.parametrize("armed", [True, False])
def test_robust_wire_step_is_step_on_core_vector_then_encode_controls(armed):
    # GIVEN random wire measurements and targets over many steps, the robust law flying
    lay = Layout(MODEL.n_links)
    rng = np.random.default_rng(11)
    gains = fp.gains_from_params(ROBUST)
    s_ref = s_wire = ctl.initial_state(MODEL.n_links)
    for k in range(300):
        x = initial_state(MODEL)
        x[lay.p_W] = rng.uniform(-30, 30, 3) + [0, 0, 40]
        x[lay.v_W] = rng.uniform(-5, 5, 3)
        qt = rng.standard_normal(4) * [4, 1, 1, 1]
        x[lay.quat] = qt / np.linalg.norm(qt)
        x[lay.w_B] = rng.uniform(-2, 2, 3)
        x[lay.q] = rng.uniform(-1, 1, 2)
        m = hil.measure(x, k * 2500, MODEL.n_links)
        tgt = ctl.Target(euler=rng.uniform(-0.5, 0.5, 3), thrust=None if k % 2 else float(rng.uniform(0, 1)),
                         q=rng.uniform(-1, 1, 2), gripper=bool(k % 3 == 0))
        # WHEN the fused wire step and the pure step on the core vector (then the contract's encoding) run
        s_wire, out, diag, controls, core = ctl.wire_step(s_wire, gains, m, tgt, armed)
        s_ref, out_r, diag_r = ctl.step(s_ref, gains, m.core_vector(), tgt, armed=armed)
        enc = (hil.controls(out_r.omega_c, out_r.tau_c, tgt.gripper) if armed
               else hil.controls(np.zeros(4), np.zeros(2), tgt.gripper))
        # THEN they agree bit for bit, and nothing is non-finite
        assert core.tobytes() == m.core_vector().tobytes()
        assert s_wire.x.tobytes() == s_ref.x.tobytes() and diag.x.tobytes() == diag_r.x.tobytes()
        assert out.omega_c.tobytes() == out_r.omega_c.tobytes() and out.tau_c.tobytes() == out_r.tau_c.tobytes()
        assert controls.tobytes() == enc.tobytes(), k
        assert np.all(np.isfinite(s_wire.x)) and np.all(np.isfinite(out.omega_c))


def test_the_law_restarts_afresh_after_the_thesis_law_or_disarmed():
    # GIVEN the robust law flown a while on a moving vehicle (its rotor model, filter and Delta_hat away from zero)
    rng = np.random.default_rng(5)
    gr, g0 = fp.gains_from_params(ROBUST), fp.gains_from_params()
    tgt = ctl.Target(euler=np.array([0.1, -0.05, 0.2]), filtered=False)
    s = ctl.initial_state()
    for _ in range(40):
        s, _, _ = ctl.step(s, gr, meas_of(rng.uniform(-0.2, 0.2, 3), rng.uniform(-1, 1, 3)), tgt)
    assert s.rb_init and np.any(s.rb_delta_hat)
    m = meas_of(np.array([0.05, 0.02, -0.1]), np.array([0.3, -0.2, 0.1]))
    for how in ("thesis law", "disarmed"):
        # WHEN one step is flown by the thesis' law, or by the robust law disarmed
        s1, _, _ = ctl.step(s, g0, m, tgt) if how == "thesis law" else ctl.step(s, gr, m, tgt, armed=False)
        # THEN the robust law is marked for a restart, and its next step is the one from its state cleared
        assert not s1.rb_init, how
        x = s1.x.copy()
        x[S.RB_INIT:S.INT_Q] = 0.0
        _, o1, d1 = ctl.step(s1, gr, m, tgt)
        _, o2, d2 = ctl.step(ctl.ControllerState(x, 2), gr, m, tgt)
        assert o1.omega_c.tobytes() == o2.omega_c.tobytes() and d1.x.tobytes() == d2.x.tobytes(), how


def test_layouts_give_the_law_fixed_offsets():
    # The law's state sits before the per-joint integral (fixed offsets), its parameters after the envelope's
    names = [p.name for p in fp.PARAMS]
    assert GI.CTL_MODE == names.index("SAF_CRASH_VMAX") + 1 and GI.RB_AW == GI.SIZE - 1
    assert all(n.startswith("RB_") for n in names[GI.CTL_MODE + 1:]) and len(names) - GI.CTL_MODE - 1 == 33
    assert S.RB_INIT < S.RB_DELTA_HAT < S.INT_Q == S.SIZE and S.SIZE_N == 1
    st = ctl.initial_state(2)
    assert st.x.size == STATE.size(2) and st.int_q.shape == (2,) and st.rb_omega_hat.shape == (4,)
    assert st.rb_init is False
    assert DIAG.shape("rb_J") == (3,) and D.RB_BOOST == DIAG.offset("rb_boost")
    assert fp.gains_from_params(ROBUST).packed[GI.CTL_MODE] == 1.0 and fp.gains_from_params().packed[GI.CTL_MODE] == 0
    with pytest.raises(ValueError, match="integer"):
        fp.gains_from_params({"CTL_MODE": 0.5})


def test_robust_flies_every_named_scenario_without_the_envelope():
    for name in fscen.NAMES:
        sc = fscen.get(name)
        p = sc.params("robust")
        assert p["CTL_MODE"] == 1.0 and p["NN_ENABLE"] == 0.0 and p["SAF_EN"] == 0.0, name
        assert p["ALT_HOLD"] == (1.0 if sc.alt_hold else 0.0), name
    # any controller flies any file: one the file does not list with the file's common [params]
    assert fscen.get("1").params("adaptive")["NN_ENABLE"] == 1.0
    # the one place a controller is selected: the thesis' two fly CTL_MODE 0, robust 1 (the NN off)
    assert fscen.controller_params("robust") == {"NN_ENABLE": 0.0, "CTL_MODE": 1.0}
    assert fscen.controller_params("adaptive") == {"NN_ENABLE": 1.0, "CTL_MODE": 0.0}
    assert "robust" in fscen.CONTROLLERS and fscen.DEFAULT_CONTROLLER == "robust"
    assert not any("robust" in fscen.get(name).controllers for name in fscen.NAMES)


# --- the safety envelope applies to the robust law ----------------------------------------------------------------

def ground_flight(rpy_deg: tuple[float, float, float], at_s: float = 1.0, duration_s: float = 6.0
                  ) -> sf.Scenario:
    """One ground-target step as a scenario file: level hover, then `rpy_deg` (as a ground tool sends it: NED/FRD)
    from at_s, through the command filter, altitude held; the plant half "free"'s (a 0.3 kg payload by the
    gripper, which stays open: nothing unknown)."""
    text = f"""format = 1
name = "robust-safety"
duration = {duration_s!r}
controllers = ["adaptive", "baseline"]

[commands]
frame = "mavlink"
filtered = true
thrust = "hold"

[[commands.setpoints]]
at = {at_s!r}
rpy_deg = [{", ".join(repr(float(v)) for v in rpy_deg)}]

[payload]
mass = 0.3
by_gripper = true
"""
    return resolved(text, f"<ground step {rpy_deg}>")


def tilt_deg(quat: np.ndarray) -> np.ndarray:
    """Tilt of [w,x,y,z] quaternions (rows): the angle of the body z axis from the vertical, deg."""
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2), -1.0, 1.0)))


def test_the_tilt_limit_flies_a_pitch_89_target_at_35_deg():
    # GIVEN the envelope at its defaults WHEN the robust law is sent a pitch 89 deg target (altitude hold)
    r = sim.run(ground_flight((0.0, 89.0, 0.0)), "robust", params={"SAF_EN": 1.0})
    lay = Layout(2)
    tilt = tilt_deg(r.x[:, lay.quat])
    # THEN it flies it at the 35 deg limit (SAF_TILT_MAX) and keeps its height, motors never cut
    assert 33.0 < tilt[-400:].mean() < 37.0 and tilt.max() < 40.0
    assert r.x[:, lay.p_W][:, 2].min() > 9.5 and not np.any(np.all(r.omega_c == 0.0, axis=1))


def test_failure_detector_cuts_the_robust_law_0_3_s_after_the_tilt_passes_60_deg():
    # GIVEN a vehicle held at a tilt of 70 deg, armed, the envelope on, a level target
    gains = fp.gains_from_params({**ROBUST, "SAF_EN": 1.0})
    x = initial_state(MODEL)
    lay = Layout(2)
    x[lay.quat] = quat_from_euler(math.radians(70.0), 0.0, 0.0)
    m = hil.measure(x, 0, 2).core_vector()
    s = ctl.initial_state(2)
    tgt = ctl.Target(euler=np.zeros(3), filtered=False)
    cuts, outs = [], []
    for _ in range(200):
        s, o, d = ctl.step(s, gains, m, tgt)
        cuts.append(d.cut)
        outs.append(np.concatenate((o.omega_c, o.tau_c)))
    # THEN PX4's rule trips on the 120th step (0.3 s at 400 Hz) and every output is zero from then on
    assert cuts.index(K.CUT_TILT) + 1 == 120 and all(c == K.CUT_TILT for c in cuts[119:])
    assert np.all(np.array(outs[119:]) == 0.0) and np.all(np.array(outs[:119])[:, :4] > 0.0)


# --- the criteria on the named flights ----------------------------------------------------------------------------

#: The goals' flights beyond the shipped scenarios, the files bench/robust_eval.py flies (bench/flights/): the
#: 0.5 kg payload held from t = 0 on payload.toml's commands (phi1, altitude hold, the gripper saying hold over
#: [5, 15) s, passed through), and Delta1 + a step of [2, -2, 0] N m at 5 s on stress-dstep.toml's (phi1, trim).
FLIGHTS = Path(__file__).resolve().parents[2] / "bench" / "flights"
FILES = {k: (FLIGHTS / f"{k}.toml").read_text() for k in ("pay05-0", "dstep-2")}


@functools.cache
def flight(key: str, controller: str, lag: float = 1.0) -> sim.RunResult:
    """A goal's flight, for its file's duration (20 s, the demo 30 s): a shipped scenario or one of FILES, with
    the plant's rotor time constant `lag` times the fcu's (vehicle.rotor_time_constant_scale; the fcu's stays)."""
    if key not in FILES and lag == 1.0:
        return sim.run(key, controller)
    text = FILES.get(key) or shipped_text(key)
    if lag != 1.0:
        text += f"\n[vehicle]\nrotor_time_constant_scale = {lag!r}\n"
    return sim.run(resolved(text, f"<{key} at {lag:g} tau>"), controller)


def rms(key: str, controller: str, lag: float = 1.0) -> float:
    return float(flight(key, controller, lag).metrics()["rms_deg"])


def held(r: sim.RunResult) -> bool:
    """The flight kept control: finite, never on the ground, never tilted beyond TILT_LOST_DEG."""
    lay = Layout(r.q_cmd.shape[1])
    return bool(np.all(np.isfinite(r.x)) and r.counts["contact_steps"] == 0
                and tilt_deg(r.x[:, lay.quat]).max() < TILT_LOST_DEG)


@pytest.mark.parametrize("key", ["1", "4", "5", "6", "7", "payload", "stress-payload0", "stress-dstep", "demo",
                                 "pay05-0"])
def test_goal_1a_beats_the_baseline(key):
    assert held(flight(key, "robust")) and rms(key, "robust") < rms(key, "baseline")


@pytest.mark.parametrize("key", ["2", "3"])
def test_goal_1b_on_the_command_filters_floor_within_1_percent_of_the_baseline(key):
    assert rms(key, "robust") <= WITHIN_2_3 * rms(key, "baseline")


@pytest.mark.parametrize("key", ["4", "5", "7"])
def test_goal_2_at_least_as_good_as_the_thesis_nn(key):
    assert rms(key, "robust") <= rms(key, "adaptive")


def test_goal_3_the_demos_yaw_settles_after_its_steps():
    # the yaw's peak-to-peak over 14-24 s of the demo (the payload grasped at 18 s, steps at 15 and 20 s)
    def p2p(r: sim.RunResult) -> float:
        t = r.time_us * 1e-6
        y = np.degrees(r.euler[(t >= 14.0) & (t < 24.0), 2])
        return float(y.max() - y.min())
    assert p2p(flight("demo", "robust")) <= p2p(flight("demo", "baseline"))


def test_goal_4_a_step_moment_is_held_and_roll_pitch_kept_while_yaw_saturates():
    # GIVEN Delta1 + [2, -2, 0] N m from 5 s (both thesis laws lose it), and stress-dstep2 (yaw beyond the rotors)
    a, b = flight("dstep-2", "robust"), flight("stress-dstep2", "robust")
    # THEN both are held, and in stress-dstep2 roll and pitch stay within 10 deg of the command
    assert held(a) and held(b)
    assert np.degrees(np.max(np.abs(b.err[:, :2]))) <= RP_MAX_DSTEP2_DEG


@pytest.mark.parametrize("key", ["4", "5", "payload", "stress-payload0", "demo"])
def test_goal_5_better_than_the_baseline_with_a_slower_rotor(key):
    assert held(flight(key, "robust", LAG)) and rms(key, "robust", LAG) < rms(key, "baseline", LAG)
