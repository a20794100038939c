"""Realism in the plant's step: off is the thesis' plant to the bit; drag, wind, faults and noise as flown.

Golden values never come from the code under test: the terminal speed at a held tilt is the root of the force
balance written out by hand (A v^2 + B v = T sin(phi), `tests/plant/realism/test_drag.py`'s derivation), the drift
in a steady wind is the wind itself, a rotor fault's thrust and moment are the thesis' mixer (Eqs. 2.41-2.44) with
rotor i's share scaled by eta_i fed to the independent AB call `plant.dynamics.ab_forward`, and the noise the fcu
receives is the generator's series (`plant.realism.config.sensor_errors`) to float32 rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fcu import scenarios as fscen
from gcs import sim
from plant import dynamics, kernels
from plant import scenarios as pscen
from plant.frames import R_from_quat
from plant.hil.contract import MEAS, controls
from plant.realism import config as RC
from plant.realism import faults, noise, wind
from plant.realism.drag import DragParams
from plant.sim.lockstep import PlantCore
from plant.state import Layout, initial_state

SEED = 20170601
FLOAT32_RATE_TOL = 1e-6          # rad/s: float32 rounding of a body rate below 10 rad/s is < 5e-7


def fly_steps(monkeypatch: pytest.MonkeyPatch, steps: tuple, duration_s: float, realism: RC.Realism,
              controller: str = "baseline", seed: int = 0) -> sim.RunResult:
    """Fly a table of ground steps in-process (altitude held; plant half: free) with these realism options."""
    fs = fscen.ground_steps("realism-test", steps)
    return sim.run(fs, controller, duration_s, plant_scenario=pscen.get("free"), realism=realism,
                   realism_seed=seed)


def test_off_is_the_thesis_plant_to_the_bit(model, rng) -> None:
    # GIVEN random controls flown by PlantCore with realism off (default, and on with every part off) and by the
    # validated physics API
    n = model.n_links
    x0 = initial_state(model)
    plant = dynamics.Plant(model, None, True)
    cores = [PlantCore(model, x0, pscen.get("1")),
             PlantCore(model, x0, pscen.get("1"), realism=RC.Realism(enabled=True, drag=False, wind=False,
                                                                   noise=False))]
    x = x0.copy()
    for k in range(300):
        wc = model.omega_hover * (1.0 + 0.05 * rng.standard_normal(4))
        tc = rng.uniform(-1, 1, n)
        c = controls(wc, tc, False)
        meas = [core.measurement() for core in cores]
        for m in meas[1:]:
            assert all(np.array_equal(a, b) for a, b in zip(m[1:5], meas[0][1:5], strict=True))
        for core in cores:
            core.advance(c)
        x = plant.step(x, c[:4].astype(float) * 1600.0, c[4:4 + n].astype(float) * 5.0, k * 2500).x
        # THEN every step's state is the thesis plant's, bit for bit, and no error reached the measurement
        for core in cores:
            assert np.array_equal(core.x, x), k
        assert np.all(cores[1].sensor_error == 0.0) and np.all(cores[1].wind_ned == 0.0)


def analytic_terminal_speed(p: DragParams, phi: float, T: float, sum_omega: float) -> float:
    """Horizontal speed at which drag balances T sin(phi) for a roll phi held with thrust T (hand derivation).

    Body FLU, roll phi, world velocity v along the roll's side: v_B = (0, v cos phi, -v sin phi); rotor drag
    K = k_r sum(omega) in the rotor plane, body drag c_q |v| per axis: A v^2 + B v = T sin(phi) with
    B = K cos^2, A = c_qy cos^2 + c_qz sin^2 (c_lin = 0 by default: checked).
    """
    assert p.c_lin == (0.0, 0.0, 0.0)
    c, s = math.cos(phi), math.sin(phi)
    K = p.k_rotor * sum_omega
    A = 0.5 * p.rho * (p.cd_area[1] * c * c + p.cd_area[2] * s * s)
    B = K * c * c
    return (-B + math.sqrt(B * B + 4 * A * T * abs(s))) / (2 * A)


def test_terminal_velocity_at_a_held_tilt(monkeypatch, model) -> None:
    # GIVEN the vehicle held at roll +10 deg (a ground tool's target, altitude held) with drag on, no wind or noise
    r = fly_steps(monkeypatch, ((1.0, (10.0, 0.0, 0.0), None, None),), 45.0,
                  RC.Realism(enabled=True, wind=False, noise=False))
    lay = Layout(model.n_links)
    last = slice(-1600, None)                  # the last 4 s, averaged: the hanging arm sways the body a little
    v = r.x[last, lay.v_W].mean(axis=0)
    # THEN it settles at the speed where drag balances the tilted thrust (the world speed drifts east = -y NWU)
    phi = float(r.euler[last, 0].mean())
    omega = r.x[last, lay.omega]
    T = model.b * float(np.mean(np.sum(omega * omega, axis=1)))
    v_t = analytic_terminal_speed(DragParams(), phi, T, float(omega.sum(axis=1).mean()))
    assert -v[1] == pytest.approx(v_t, rel=1e-3), (v, v_t)
    assert abs(v[0]) < 1e-3 * v_t and abs(v[2]) < 0.01
    assert math.degrees(phi) == pytest.approx(10.0, abs=0.1)      # the tilt was held
    assert 4.0 < v_t < 7.0                                        # ~5.3 m/s: bounded, where the thesis' plant has none
    # AND without drag the same flight is still accelerating at the end (~g tan(phi))
    r0 = fly_steps(monkeypatch, ((1.0, (10.0, 0.0, 0.0), None, None),), 10.0, RC.Realism())
    a = (r0.x[-1, lay.v_W][1] - r0.x[-401, lay.v_W][1]) / 1.0
    assert -a == pytest.approx(9.81 * math.tan(math.radians(10.0)), rel=0.05)


def test_steady_wind_drift(monkeypatch, model) -> None:
    # GIVEN a level hold in a steady wind of 3 m/s north, 2 m/s east (NED), no turbulence, no noise, drag on
    w_ned = (3.0, 2.0, 0.0)
    real = RC.Realism(enabled=True, noise=False, wind_params=wind.WindParams(steady_ned=w_ned, W20=0.0))
    r = fly_steps(monkeypatch, ((0.5, (0.0, 0.0, 0.0), None, None),), 40.0, real)
    lay = Layout(model.n_links)
    v_nwu = r.x[:, lay.v_W]
    # THEN the vehicle goes with the wind: its world velocity tends to the wind's (NWU: x north, y west)
    assert v_nwu[-1] == pytest.approx([3.0, -2.0, 0.0], abs=2e-3)
    # ... monotonically in speed relative to the air, at the rotor drag's rate (K / m, K = k_r sum(omega))
    rel = np.linalg.norm(v_nwu[:, :2] - [3.0, -2.0], axis=1)
    far = rel > 0.05                           # (near the end the hanging arm's sway is of the order of mm/s)
    assert np.all(np.diff(rel[far][::40]) < 0.0)
    K = DragParams().k_rotor * float(r.x[-1, lay.omega].sum())
    t = r.time_us * 1e-6
    i, j = np.searchsorted(t, [8.0, 12.0])
    assert math.log(rel[i] / rel[j]) / (t[j] - t[i]) == pytest.approx(K / model.m_total, rel=0.1)
    # AND the plant saw the wind it was given, steady (no turbulence)
    assert np.all(r.wind_ned == np.array(w_ned))


@pytest.mark.parametrize("rotor, eta", [(1, 0.7), (2, 0.5), (3, 0.0), (4, 0.9)])
def test_rotor_fault_thrust_drop_and_moment_are_the_mixers(model, rotor: int, eta: float) -> None:
    # GIVEN hover (all rotors at omega_h) and a loss of efficiency of one rotor from t = 0
    x = initial_state(model)
    rp = RC.pack(RC.Realism(enabled=True, drag=False, wind=False, noise=False,
                            faults=(faults.RotorFault(rotor, 0.0, eta=eta),)))
    e = np.ones(4)
    e[rotor - 1] = eta
    lay = Layout(model.n_links)
    xdot = np.empty_like(x)
    kernels.deriv_kernel(model.inertia6, model.link_R0, model.link_p, np.zeros((6, 6)), model.rotor, model.arm_act,
                         model.g, x, x[lay.omega], np.zeros(2), np.zeros(3), rp, np.zeros(3), e, xdot)
    # THEN the body's accelerations are those of the thesis' mixer with rotor i's share times eta_i (Eqs. 2.41-2.44)
    b, d, kd, wh = model.b, model.d, model.K_d, model.omega_hover
    s = e * wh * wh
    T = b * s.sum()
    M = np.array([d * b * (s[3] - s[1]), d * b * (s[2] - s[0]), kd * (s[0] - s[1] + s[2] - s[3])])
    ref = dynamics.ab_forward(model, x[lay.quat], x[lay.w_B], x[lay.q], x[lay.q_dot], x[lay.tau],
                              np.concatenate([M, [0.0, 0.0, T]]))
    assert xdot[lay.w_B] == pytest.approx(ref.w_dot, rel=1e-12, abs=1e-12)
    assert xdot[lay.v_W] == pytest.approx(R_from_quat(x[lay.quat]) @ ref.a_lin, rel=1e-12, abs=1e-12)
    # AND the thrust drop is (1 - eta) b omega_h^2: the vertical acceleration at hover, -(1 - eta) b w^2 / m_total
    # (the arm at rest moves with the base: no coupling in z)
    assert xdot[lay.v_W][2] == pytest.approx(-(1 - eta) * b * wh * wh / model.m_total, rel=1e-9)
    # AND the moment's sign: rotor 1 (front) weak pitches the nose down (+My about y left), rotor 2 (right) weak
    # rolls right (+Mx about x forward lifts the left side)
    if rotor == 1:
        assert xdot[lay.w_B][1] > 0.0
    if rotor == 2:
        assert xdot[lay.w_B][0] > 0.0


def test_a_rotor_fault_is_flown_through_by_the_adaptive_controller(monkeypatch, model) -> None:
    # GIVEN a level hover with rotor 1 (front) at 70 % efficiency from 2 s: a pitch moment step of
    # d b (1 - eta) w_h^2 = 1.05 N m (3.5 x the thesis' largest Delta)
    real = RC.Realism(enabled=True, drag=False, wind=False, noise=False, faults=(faults.RotorFault(1, 2.0, eta=0.7),))
    steps = ((0.5, (0.0, 0.0, 0.0), None, None),)
    r = fly_steps(monkeypatch, steps, 12.0, real, controller="adaptive")
    lay = Layout(model.n_links)
    om = r.x[-1, lay.omega]
    # THEN the adaptive controller holds level, and in the steady state the weak rotor turns 1/sqrt(eta) faster than
    # its opposite one, so that their thrusts balance (My = d b (w3^2 - eta w1^2) = 0)
    assert np.degrees(np.abs(r.err)).max() < 5.0 and np.degrees(np.abs(r.err[-400:])).max() < 0.2
    assert om[0] / om[2] == pytest.approx(1.0 / math.sqrt(0.7), rel=1e-3)
    # AND before the fault the rotors turned alike
    k = int(1.9e6 / 2500)
    assert r.x[k, lay.omega][0] / r.x[k, lay.omega][2] == pytest.approx(1.0, abs=1e-3)
    # AND the sliding-mode control alone loses the vehicle (what the NN is for, Sec. 3.3)
    assert fly_steps(monkeypatch, steps, 12.0, real).metrics()["lost"]


def test_noise_arrives_in_what_the_controller_uses(model) -> None:
    # GIVEN the plant's core with sensor noise on (drag and wind off), and the generator's own series for its seed
    real = RC.Realism(enabled=True, drag=False, wind=False)
    core = PlantCore(model, initial_state(model), pscen.get("free"), realism=real, seed=SEED)
    p = RC.pack(real)
    s = RC.initial_state(SEED, p, model.omega_hover)
    e = np.empty(noise.N_CH)
    lay = Layout(model.n_links)
    hover = controls(np.full(4, model.omega_hover), np.zeros(2), False)
    gyro, att, alt, vz = [], [], [], []
    for k in range(2000):
        RC.sensor_errors(p, SEED, s, k * 2500, s, e)
        x = core.x
        v = core.measurement().core_vector()               # exactly what fcu.kernels.wire_kernel reads
        # THEN the errors in the fcu's input are the generator's, to the wire's rounding
        assert np.array_equal(core.sensor_error, e)
        gyro.append(v[MEAS.slice("w_B", 2)] - x[lay.w_B] - e[noise.GYRO:noise.GYRO + 3])
        qt, qm = x[lay.quat], v[MEAS.slice("quat", 2)]
        rot = (Rotation.from_quat(np.roll(qt, -1)).inv() * Rotation.from_quat(np.roll(qm, -1))).as_rotvec()
        att.append(rot - e[noise.ATT:noise.ATT + 3])                 # q_meas = q (x) exp(e_att), a body rotation
        alt.append(v[MEAS.slice("p_W", 2)][2] - x[lay.p_W][2] - e[noise.BARO])
        vz.append(v[MEAS.slice("v_W", 2)][2] - x[lay.v_W][2] - e[noise.VEL_UP])
        core.advance(hover)
    assert np.abs(gyro).max() < FLOAT32_RATE_TOL
    assert np.abs(att).max() < 1e-6                   # rad: float32 quaternion
    assert np.abs(alt).max() <= 0.0005 + 1e-9         # m: the wire's mm
    assert np.abs(vz).max() <= 0.005 + 1e-9           # m/s: the wire's cm/s
    # AND the truth never saw them: the same commands fly the same trajectory as with noise off
    clean = PlantCore(model, initial_state(model), pscen.get("free"))
    for _ in range(2000):
        clean.measurement()
        clean.advance(hover)
    assert np.array_equal(clean.x, core.x)


def test_noise_changes_the_flight_not_the_truth_logging(monkeypatch, model) -> None:
    # GIVEN the same hover flown with sensor noise and without
    steps = ((0.5, (0.0, 0.0, 0.0), None, None),)
    clean = fly_steps(monkeypatch, steps, 5.0, RC.Realism())
    noisy = fly_steps(monkeypatch, steps, 5.0, RC.Realism(enabled=True, drag=False, wind=False), seed=3)
    lay = Layout(model.n_links)
    d = noisy.w_B_meas - noisy.x[:, lay.w_B]
    # THEN the controller received rates off by the gyro's white noise (N / sqrt(dt)) and bias, and flew on them:
    # its rotor commands differ, and the truth moved (a few tenths of a degree: the attitude estimate's error)
    sigma_w = noise.NoiseParams().gyro_noise_density / math.sqrt(0.0025)
    assert np.std(np.diff(d, axis=0), axis=0) / math.sqrt(2.0) == pytest.approx([sigma_w] * 3, rel=0.1)
    assert np.array_equal(clean.w_B_meas, clean.x[:, lay.w_B].astype(np.float32).astype(float))
    assert not np.array_equal(clean.omega_c, noisy.omega_c)
    assert 0.02 < np.degrees(np.abs(noisy.err[-400:])).max() < 2.0
    assert noisy.realism["enabled"] and noisy.realism["seed"] == 3 and not clean.realism["enabled"]


def test_in_process_runs_are_deterministic_from_the_seed(monkeypatch) -> None:
    steps = ((0.5, (5.0, 0.0, 0.0), None, None),)
    real = RC.Realism(enabled=True, faults=(faults.RotorFault(2, 1.0, eta=0.9, delay_steps=2, delay_from=0.0),))
    a = fly_steps(monkeypatch, steps, 2.0, real, seed=11)
    b = fly_steps(monkeypatch, steps, 2.0, real, seed=11)
    c = fly_steps(monkeypatch, steps, 2.0, real, seed=12)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.wind_ned, b.wind_ned) and a.realism == b.realism
    assert not np.array_equal(a.x, c.x)


def test_reset_refills_the_delay_and_runs_the_sensors_on(model) -> None:
    real = RC.Realism(enabled=True, faults=(faults.RotorFault(1, 0.0, delay_steps=3),))
    core = PlantCore(model, initial_state(model), pscen.get("free"), realism=real)
    for _ in range(5):
        core.measurement()
        core.advance(controls(np.full(4, 500.0), np.zeros(2), False))
    e_before = core.sensor_error.copy()
    core.reset_to_start()
    assert np.array_equal(core.x, core.x0) and core.t_us == 6 * 2500
    buf = core.rs[RC.S_FAULTS + faults.S_BUF:RC.S_FAULTS + faults.S_BUF + faults.K]
    assert np.all(buf == model.omega_hover)
    core.measurement()
    assert not np.array_equal(core.sensor_error, e_before)
