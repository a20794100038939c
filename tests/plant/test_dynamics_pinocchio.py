"""The AB recursion against Pinocchio's ABA (an independent rigid-body library) and its conservation laws."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pinref
from scipy.integrate import solve_ivp

from plant import dynamics
from plant.frames import R_from_quat, quat_from_euler
from plant.model import Model
from plant.payload import Payload
from plant.state import Layout

TOL_ABA = 1e-9            # docs/spec/dynamics.md's acceptance; a correct recursion lands near 1e-12
N_RANDOM = 240


def _random_case(model: Model, rng: np.random.Generator, with_payload: bool):
    euler = rng.uniform(-np.radians(80), np.radians(80), 3)
    return dict(
        quat=quat_from_euler(*euler),
        w_B=rng.uniform(-5, 5, 3), v_B=rng.uniform(-5, 5, 3),
        q=rng.uniform(-np.pi, np.pi, model.n_links), q_dot=rng.uniform(-5, 5, model.n_links),
        tau=rng.uniform(-3, 3, model.n_links), f0=rng.uniform(-20, 20, 6),
        payload=Payload(float(rng.uniform(0.05, 1.0)), offset=tuple(rng.uniform(-0.05, 0.05, 3)),
                        inertia=tuple(rng.uniform(0, 1e-3, 3))) if with_payload else None,
    )


def _pin_accelerations(model: Model, c: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    I6p = c["payload"].spatial_inertia(model) if c["payload"] else None
    pm, pd = pinref.build(model, I6p)
    qpin = pinref.config(c["quat"], c["q"])
    v = np.concatenate([c["v_B"], c["w_B"], c["q_dot"]])
    fext = [pin.Force.Zero() for _ in range(pm.njoints)]
    fext[1] = pin.Force(c["f0"][3:], c["f0"][:3])           # pin orders [linear; angular]
    ddq = pin.aba(pm, pd, qpin, v, np.concatenate([np.zeros(6), c["tau"]]), fext)
    a_classical = ddq[:3] + np.cross(c["w_B"], c["v_B"])    # pin's spatial -> classical acceleration
    return ddq[3:6], a_classical, ddq[6:]


def test_ab_matches_pinocchio_on_random_states(model: Model, rng: np.random.Generator) -> None:
    # GIVEN 240 seeded random states, inputs and payloads (half of them with a payload)
    worst = 0.0
    for k in range(N_RANDOM):
        c = _random_case(model, rng, with_payload=bool(k % 2))
        # WHEN both compute the forward dynamics
        r = dynamics.ab_forward(model, c["quat"], c["w_B"], c["q"], c["q_dot"], c["tau"], c["f0"], c["payload"])
        w_dot, a_lin, qdd = _pin_accelerations(model, c)
        worst = max(worst, np.max(np.abs(r.w_dot - w_dot)), np.max(np.abs(r.a_lin - a_lin)),
                    np.max(np.abs(r.q_ddot - qdd)))
    # THEN every acceleration agrees
    assert worst <= TOL_ABA, f"max |difference| {worst:.3e}"


def test_ab_matches_pinocchio_for_a_longer_arm(rng: np.random.Generator) -> None:
    # GIVEN a 4-link arm (the recursion is written for N links)
    m4 = Model.build(link_mass=[0.1, 0.2, 0.15, 0.05], link_length=[0.3, 0.4, 0.2, 0.25])
    for _ in range(40):
        c = _random_case(m4, rng, with_payload=True)
        r = dynamics.ab_forward(m4, c["quat"], c["w_B"], c["q"], c["q_dot"], c["tau"], c["f0"], c["payload"])
        w_dot, a_lin, qdd = _pin_accelerations(m4, c)
        assert np.max(np.abs(np.concatenate([r.w_dot - w_dot, r.a_lin - a_lin, r.q_ddot - qdd]))) <= TOL_ABA


def _pin_energy_momentum(model: Model, pm, pd, x: np.ndarray) -> tuple[float, np.ndarray]:
    lay = Layout(model.n_links)
    quat = x[lay.quat]
    R = R_from_quat(quat)
    qpin = pinref.config(quat, x[lay.q], x[lay.p_W])
    v = np.concatenate([R.T @ x[lay.v_W], x[lay.w_B], x[lay.q_dot]])
    energy = pin.computeKineticEnergy(pm, pd, qpin, v) + pin.computePotentialEnergy(pm, pd, qpin)
    h = pin.computeCentroidalMomentum(pm, pd, qpin, v)       # about the centre of mass, world axes
    lin = h.linear
    ang = h.angular                                          # angular momentum about the centre of mass
    return float(energy), np.concatenate([lin, ang])


def _free_run(model: Model, rng: np.random.Generator, seconds: float, dt_us: int, rate: float = 2.0):
    lay = Layout(model.n_links)
    x = np.zeros(lay.size)
    x[lay.p_W] = [0.0, 0.0, 100.0]
    x[lay.quat] = quat_from_euler(*rng.uniform(-0.5, 0.5, 3))
    x[lay.v_W] = rng.uniform(-1, 1, 3)
    x[lay.w_B] = rng.uniform(-rate, rate, 3)
    x[lay.q] = rng.uniform(-1, 1, model.n_links)
    x[lay.q_dot] = rng.uniform(-rate, rate, model.n_links)
    xs = [x]
    zero4, zeron = np.zeros(4), np.zeros(model.n_links)
    for k in range(int(round(seconds / (dt_us * 1e-6)))):
        x = dynamics.step(model, x, zero4, zeron, k * dt_us, dt_us, ground=False).x
        xs.append(x)
    return xs


def test_energy_is_conserved_with_gravity(rng: np.random.Generator) -> None:
    # GIVEN random body and joint rates up to 2 rad/s, gravity on, zero inputs, no ground, no joint stops (the free
    # dynamics: a stop is an inelastic impact)
    model = Model.build(q_stop=math.inf)
    pm, pd = pinref.build(model)
    drift = {}
    for dt_us in (2500, 1250):
        xs = _free_run(model, np.random.default_rng(7), 5.0, dt_us)
        e0, _ = _pin_energy_momentum(model, pm, pd, xs[0])
        # WHEN we fly 5 s; THEN Pinocchio's energy of our states stays put
        drift[dt_us] = max(abs(_pin_energy_momentum(model, pm, pd, x)[0] - e0) for x in xs[::20])
        norms = [abs(np.linalg.norm(x[Layout(2).quat]) - 1.0) for x in xs]
        assert max(norms) <= 1e-12
    assert drift[2500] <= 1e-6, f"energy drift {drift[2500]:.3e} J"
    # AND halving dt cuts the drift about 16x (RK4 is 4th order)
    ratio = drift[2500] / drift[1250]
    assert 8.0 <= ratio <= 32.0, f"drift ratio {ratio:.1f}"


def test_momentum_is_conserved_without_gravity(rng: np.random.Generator) -> None:
    # GIVEN zero gravity and zero inputs
    m0 = Model.build(g=0.0)
    pm, pd = pinref.build(m0)
    pm.gravity = pin.Motion.Zero()
    xs = _free_run(m0, rng, 5.0, 2500)
    _, h0 = _pin_energy_momentum(m0, pm, pd, xs[0])
    # THEN linear momentum and the angular momentum about the centre of mass stay constant
    worst = max(np.max(np.abs(_pin_energy_momentum(m0, pm, pd, x)[1] - h0)) for x in xs[::10])
    assert worst <= 1e-8, f"momentum drift {worst:.3e}"


def test_rk4_agrees_with_dop853(rng: np.random.Generator) -> None:
    # GIVEN a tumbling vehicle with rotors spinning and the arm driven (free dynamics: no joint stops)
    model = Model.build(q_stop=math.inf)
    lay = Layout(model.n_links)
    x0 = np.zeros(lay.size)
    x0[lay.p_W] = [0, 0, 50.0]
    x0[lay.quat] = quat_from_euler(0.2, -0.1, 0.4)
    x0[lay.w_B] = [1.0, -0.5, 0.8]
    x0[lay.q_dot] = [1.0, -1.5]
    x0[lay.omega] = [900.0, 950.0, 930.0, 910.0]
    wc = np.array([1000.0, 900.0, 950.0, 920.0])
    tc = np.array([0.5, -0.2])

    def f(_t, x):
        y = x.copy()
        y[lay.quat] /= np.linalg.norm(y[lay.quat])
        return dynamics.derivative(model, y, wc, tc)

    T = 1.0
    ref = solve_ivp(f, (0, T), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    errs = {}
    for dt_us in (2500, 1250):
        x = x0.copy()
        for k in range(int(round(T / (dt_us * 1e-6)))):
            x = dynamics.step(model, x, wc, tc, k * dt_us, dt_us, ground=False).x
        errs[dt_us] = np.max(np.abs(x - ref) / np.maximum(1.0, np.abs(ref)))
    # THEN the RK4 error is small and shrinks as dt^4
    assert errs[2500] < 1e-6, errs
    assert 8.0 <= errs[2500] / errs[1250] <= 32.0, errs
