"""Tests of the NN supervisor: its rule on hand-built signals, the latch, and the stress cases flown in-process."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcu import controller as ctl
from fcu import kernels as K
from fcu import params as fp
from fcu import scenarios as fscen
from fcu.layouts import DIAG, D, S
from gcs import sim
from plant import scenarios as pscen
from plant.frames import quat_from_euler
from plant.hil.contract import MEAS

DT = ctl.DT
MAX_ERR_DEG = 30.0           # the switch-off must come before the attitude error reaches this
W_M = V_M = 10.0             # the Assumption-4 bounds of docs/spec/control.md
TOL_BOUND = 1e-12


def gains(**over: float) -> fp.Gains:
    return fp.gains_from_params({"NN_ENABLE": 1.0, **over})


def run_supervise(g: fp.Gains, sigma2_of_k, e1: np.ndarray | None = None, steps: int = 400,
                  x: np.ndarray | None = None, gap: float = 0.0) -> tuple[list[int], list[float]]:
    """Reasons and growth rates of `K.supervise` over a sequence of sigma2 (sigma1 zero), on one state vector."""
    x = ctl.initial_state().x.copy() if x is None else x
    e1 = np.zeros(3) if e1 is None else e1
    reasons, rates = [], []
    diag = np.zeros(DIAG.size())
    for k in range(steps):
        reasons.append(K.supervise(g.packed, DT, x, e1, np.zeros(3), sigma2_of_k(k), diag, gap))
        rates.append(diag[D.SUP_RATE])
    return reasons, rates


def meas(euler, w_B) -> np.ndarray:
    return MEAS.pack(2, quat=quat_from_euler(*euler), w_B=w_B, p_W=[0.0, 0.0, 10.0])


# --- the rule on hand-built signals --------------------------------------------------------------------------

@pytest.mark.parametrize("lam", [0.5, 3.0, 10.0])
def test_growth_rate_estimate_of_an_exponential(lam):
    # GIVEN V3m = 1/2 |sigma2|^2 = 50 e^(lam t), growing at exactly lam (1/s); V_min out of the way
    g = gains(NN_SUP_V_MIN=1e6)
    tau = g["NN_SUP_TAU"]
    _, rates = run_supervise(g, lambda k: 10.0 * math.exp(0.5 * lam * k * DT) * np.array([1.0, 0.0, 0.0]))
    # THEN the estimate is the lag of the exact low-pass behind a ramp of slope lam, over tau (hand derivation:
    # the lag d_k = ln V3m_k - L_k obeys d_0 = 0, d_{k+1} = (1 - a) d_k + lam dt with a = 1 - e^(-dt/tau), so
    # d_k = (lam dt / a) (1 - (1 - a)^k)), settling at lam dt / (a tau) ~ lam (1 + dt / (2 tau))
    a = 1.0 - math.exp(-DT / tau)
    want = [lam * DT / a * (1.0 - (1.0 - a) ** k) / tau for k in range(len(rates))]
    assert rates[0] == 0.0
    assert np.allclose(rates, want, rtol=1e-9, atol=1e-9)
    assert rates[-1] == pytest.approx(lam * (1.0 + DT / (2.0 * tau)), rel=1e-3)


def test_growth_trips_only_above_the_floor_and_the_rate():
    g = gains()
    V_min, rate = g["NN_SUP_V_MIN"], g["NN_SUP_RATE"]
    e = np.array([1.0, 0.0, 0.0])
    big = math.sqrt(2.0 * 4.0 * V_min)       # |sigma2| with V3m = 4 V_min
    # GIVEN a large V3m growing faster than NN_SUP_RATE: THEN it trips, as growth
    r, _ = run_supervise(g, lambda k: big * math.exp(0.5 * 2.0 * rate * k * DT) * e, steps=200)
    assert K.FB_GROWTH in r and set(r) <= {K.FB_NONE, K.FB_GROWTH}
    # GIVEN a large V3m that is constant, or growing slower than the rate: THEN it never trips
    r, _ = run_supervise(g, lambda k: big * e, steps=400)
    assert set(r) == {K.FB_NONE}
    r, _ = run_supervise(g, lambda k: big * math.exp(0.5 * 0.5 * rate * k * DT) * e, steps=400)
    assert set(r) == {K.FB_NONE}
    # GIVEN a fast growth that stays below the floor (V3m < V_min): THEN it never trips (normal transients)
    small = math.sqrt(2.0 * 0.01 * V_min)
    r, _ = run_supervise(g, lambda k: small * math.exp(0.5 * 20.0 * k * DT) * e, steps=40)   # to 0.07 V_min
    assert set(r) == {K.FB_NONE}
    # GIVEN the supervisor switched off (NN_SUP_EN = 0): THEN nothing trips it
    r, _ = run_supervise(gains(NN_SUP_EN=0.0), lambda k: big * math.exp(0.5 * 2.0 * rate * k * DT) * e,
                         steps=200)
    assert set(r) == {K.FB_NONE}


def test_a_pending_command_step_raises_the_floors():
    g = gains()
    V_min, rate, v_step = g["NN_SUP_V_MIN"], g["NN_SUP_RATE"], g["NN_SUP_V_STEP"]
    e = np.array([1.0, 0.0, 0.0])
    big = math.sqrt(2.0 * 4.0 * V_min)       # |sigma2| with V3m = 4 V_min, growing at twice the rate
    grow = lambda k: big * math.exp(0.5 * 2.0 * rate * k * DT) * e   # noqa: E731
    # GIVEN that growth with no step pending: THEN it trips, as growth
    r, _ = run_supervise(g, grow, steps=200)
    assert K.FB_GROWTH in r
    # GIVEN the same growth while a step of gap rad is still in the filter, with V_min + v_step gap above what
    # V3m reaches in these 200 steps (4 V_min e^(2 rate 0.5 s) = 4 e^2 V_min < 30 V_min): THEN no trip
    gap = 30.0 * V_min / v_step
    r, _ = run_supervise(g, grow, steps=200, gap=gap)
    assert set(r) == {K.FB_NONE}
    # GIVEN |e1| above e_max but within e_max + gap: THEN the backstop waits; above e_max + gap it trips
    e_max = g["NN_SUP_E_MAX"]
    r, _ = run_supervise(g, lambda k: np.zeros(3), e1=np.array([0.0, e_max + 0.5 * gap, 0.0]), steps=5, gap=gap)
    assert set(r) == {K.FB_NONE}
    r, _ = run_supervise(g, lambda k: np.zeros(3), e1=np.array([0.0, e_max + 1.01 * gap, 0.0]), steps=5, gap=gap)
    assert set(r) == {K.FB_ATTITUDE}


def test_weights_at_the_bound_trip_only_while_the_error_grows():
    g = gains()
    x = ctl.initial_state().x.copy()
    x[S.W] = 0.96 * g["NN_WMAX"]                   # ||W||_F at 96 % of W_M (> NN_SUP_WFRAC)
    e = np.array([0.0, 1.0, 0.0])
    # GIVEN weights at the bound and a small, shrinking sigma2: THEN no trip
    r, _ = run_supervise(g, lambda k: 0.5 * math.exp(-k * DT) * e, steps=100, x=x.copy())
    assert set(r) == {K.FB_NONE}
    # GIVEN weights at the bound and a small but growing sigma2: THEN it trips, as "at bound"
    r, _ = run_supervise(g, lambda k: 0.5 * math.exp(k * DT) * e, steps=100, x=x.copy())
    assert K.FB_BOUND in r and set(r) <= {K.FB_NONE, K.FB_BOUND}


def test_attitude_backstop():
    g = gains()
    e_max = g["NN_SUP_E_MAX"]
    # GIVEN |e1| just below / just above NN_SUP_E_MAX (15 deg), sigma2 quiet
    below, _ = run_supervise(g, lambda k: np.zeros(3), e1=np.array([0.0, 0.999 * e_max, 0.0]), steps=5)
    above, _ = run_supervise(g, lambda k: np.zeros(3), e1=np.array([0.0, 0.0, 1.001 * e_max]), steps=5)
    # THEN only the second trips, as attitude; the default is 15 deg, half the 30 deg limit
    assert set(below) == {K.FB_NONE} and set(above) == {K.FB_ATTITUDE}
    assert math.degrees(e_max) == pytest.approx(15.0, rel=1e-6)


# --- the latch through the typed API -------------------------------------------------------------------------

def test_switch_off_is_the_baseline_latched_until_toggle_or_reset():
    # GIVEN two controllers fed the same measurements: adaptive with a 3 deg attitude backstop (the growth rule
    # out of the way: this made-up sequence grows sigma1's integral), and baseline
    g_nn = gains(NN_SUP_E_MAX=math.radians(3.0), NN_SUP_V_MIN=1e6)
    g_b = fp.gains_from_params({"NN_ENABLE": 0.0})
    a, b = ctl.Controller(g_nn), ctl.Controller(g_b)
    tgt = ctl.Target(euler=np.zeros(3), filtered=False)
    seq = [meas(np.radians([0.0, 0.05 * k, 0.0]), [0.0, 0.02 * k, 0.0]) for k in range(100)]  # pitch grows
    # WHEN both fly the sequence, then the error vanishes again
    trip_k = None
    for k, m in enumerate(seq):
        oa, da = a.step(m, tgt)
        ob, _ = b.step(m, tgt)
        if da.fallback_tripped:
            assert trip_k is None
            trip_k = k
        if trip_k is not None:
            # THEN from the tripping step on the output is exactly the baseline's (its integrals continued)
            assert np.array_equal(oa.omega_c, ob.omega_c) and np.array_equal(oa.tau_c, ob.tau_c)
            assert da.fallback and not da.nn_active and np.array_equal(da.nn_delta, np.zeros(3))
        else:
            assert not da.fallback and da.fallback_reason == K.FB_NONE
    # AND it tripped once 3 deg was passed (step 61: 3.05 deg), as the backstop, with a STATUSTEXT
    assert trip_k == 61
    assert a.state.fallback and a.state.fallback_reason == K.FB_ATTITUDE
    assert da.fallback_text == ctl.FALLBACK_REASONS[K.FB_ATTITUDE] and 0 < len(da.fallback_text) <= 50
    _, d = a.step(meas(np.zeros(3), np.zeros(3)), tgt)
    assert d.fallback and d.fallback_reason == K.FB_ATTITUDE and not d.fallback_tripped   # latched
    # AND toggling NN_ENABLE clears it and restarts the NN from the initial weights
    a.gains = fp.gains_from_params({**g_nn.values, "NN_ENABLE": 0.0})
    _, d = a.step(meas(np.zeros(3), np.zeros(3)), tgt)
    assert not d.fallback and d.fallback_reason == K.FB_NONE
    a.gains = g_nn
    _, d = a.step(meas(np.zeros(3), np.zeros(3)), tgt)
    assert d.nn_active and np.allclose(a.state.V, g_nn.V0, atol=1e-3) and np.abs(a.state.W).max() < 1e-2
    # AND a reset clears it too
    for m in seq:
        a.step(m, tgt)
    assert a.state.fallback
    a.reset()
    assert not a.state.fallback and a.state.fallback_reason == K.FB_NONE


def test_params_and_reasons():
    # The supervisor's parameters are in the table, after the older ones (their indices unchanged)
    names = [p.name for p in fp.PARAMS]
    sup = [n for n in names if n.startswith("NN_SUP_")]
    assert sup == ["NN_SUP_EN", "NN_SUP_V_MIN", "NN_SUP_RATE", "NN_SUP_TAU", "NN_SUP_WFRAC", "NN_SUP_E_MAX",
                   "NN_SUP_V_STEP"]
    i = names.index("NN_SAT_FREEZE")                          # appended: every older index unchanged
    j = names.index("CTL_MODE")                               # the robust law's, appended after the envelope's
    assert names[i - 1] == "NN_SUP_V_STEP" and all(n.startswith("SAF_") for n in names[i + 1:j])
    assert all(n.startswith("RB_") for n in names[j + 1:])
    assert names.index("NN_SUP_EN") > names.index("ALT_ACC_MAX")
    assert set(ctl.FALLBACK_REASONS) == {K.FB_NONE, K.FB_NONFINITE, K.FB_GROWTH, K.FB_BOUND, K.FB_ATTITUDE}
    assert all(len(t) <= 50 for t in ctl.FALLBACK_REASONS.values())


# --- the stress cases, flown in-process ----------------------------------------------------------------------

def err_deg(r: sim.RunResult) -> np.ndarray:
    return np.degrees(np.linalg.norm(r.err, axis=1))


def assert_bounded_weights_and_finite(r: sim.RunResult) -> None:
    assert np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.omega_c)) and np.all(np.isfinite(r.tau_c))
    assert r.W_norm.max() <= W_M * (1 + TOL_BOUND) and r.V_norm.max() <= V_M * (1 + TOL_BOUND)
    assert r.counts["nonfinite_steps"] == 0


def test_stress_scenarios_are_named_on_both_sides():
    assert set(fscen.STRESS_CASES) <= set(pscen.names()) and set(fscen.STRESS_CASES) <= set(fscen.NAMES)
    assert not set(fscen.STRESS_CASES) & set(fscen.REPRODUCE_CASES)


def test_payload_from_t0_unsupervised_nn_loses_stability():
    # GIVEN the 0.3 kg payload held from t = 0 and the thesis' NN law without the supervisor
    r = sim.run("stress-payload0", "adaptive", 3.0, params={"NN_SUP_EN": 0.0})
    # THEN the attitude error passes 30 deg within 3 s (the problem the supervisor is for)
    assert err_deg(r).max() > MAX_ERR_DEG


def test_payload_from_t0_supervisor_falls_back_and_the_baseline_recovers():
    # GIVEN the 0.3 kg payload held from t = 0, the arm moving, the NN on with the supervisor (defaults)
    r = sim.run("stress-payload0", "adaptive", 20.0)
    e = err_deg(r)
    k = r.fallback_step
    # THEN it switches the NN off, as sigma growth, before the error reaches 30 deg (measured: 0.54 s, 7.9 deg)
    assert k is not None and r.fallback_reason[k] == K.FB_GROWTH
    assert e[:k + 1].max() < MAX_ERR_DEG and r.time_us[k] < 1_000_000
    # AND it stays off (latched), the weights bounded, everything finite
    assert np.all(r.fallback_reason[k:] == K.FB_GROWTH) and r.counts["fallback_steps"] == r.time_us.size - k
    assert_bounded_weights_and_finite(r)
    # AND the baseline then keeps the error bounded: below 30 deg throughout, within 1 deg over the last 5 s
    assert e[k:].max() < MAX_ERR_DEG and e[-2000:].max() < 1.0


def test_ten_times_delta2_falls_back_before_30_deg():
    # GIVEN 10 Delta2 = [10 sin t, 0, 0] N m (near the vehicle's roll authority, about 10.4 N m)
    r = sim.run("stress-10xd2", "adaptive", 2.0)
    e = err_deg(r)
    k = r.fallback_step
    # THEN the NN is switched off, as sigma growth, before the error reaches 30 deg (measured: 0.27 s, 4 deg)
    assert k is not None and r.fallback_reason[k] == K.FB_GROWTH and e[:k + 1].max() < MAX_ERR_DEG
    assert_bounded_weights_and_finite(r)
    # AND the baseline cannot hold this either (a fact, not a goal): flown alone it also passes 30 deg
    b = sim.run("stress-10xd2", "baseline", 2.0)
    assert err_deg(b).max() > MAX_ERR_DEG


def test_step_in_delta_that_the_nn_handles_is_no_false_alarm():
    # GIVEN Delta1 plus a [1, -1, 0.2] N m step at 5 s: the baseline alone passes 30 deg
    b = sim.run("stress-dstep", "baseline", 10.0)
    assert err_deg(b).max() > MAX_ERR_DEG
    # WHEN the NN flies it, supervised
    r = sim.run("stress-dstep", "adaptive", 10.0)
    # THEN the NN copes (within the 6 deg initial step) and the supervisor leaves it on
    assert r.fallback_step is None and r.counts["fallback_steps"] == 0
    assert err_deg(r).max() < 6.5
    assert_bounded_weights_and_finite(r)


def test_step_in_delta_beyond_both_falls_back_before_30_deg():
    # GIVEN Delta1 plus a [2, -2, 0.4] N m step at 5 s
    r = sim.run("stress-dstep2", "adaptive", 6.0)
    e = err_deg(r)
    k = r.fallback_step
    # THEN the NN is switched off shortly after the step, before 30 deg (measured: 5.09 s, 2.8 deg)
    assert k is not None and 5_000_000 <= r.time_us[k] < 5_500_000 and e[:k + 1].max() < MAX_ERR_DEG
    assert r.fallback_reason[k] == K.FB_GROWTH
    assert_bounded_weights_and_finite(r)
