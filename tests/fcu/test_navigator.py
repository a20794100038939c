"""The flight modes (`fcu.navigator`) flying a point-mass vehicle through the position loop: take-off, Hold in
the wind, go-to, return and land, sticks and offboard, against the limits the modes promise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcu import hover, landing, smoothing
from fcu import navigator as nav
from fcu import position as pos
from fcu.navigator import NI, NO, NS
from fcu.position import PE, PO

G0 = 9.81
DT = 0.0025
H_TRUE = 0.55                                  # the vehicle's true hover thrust (the estimator starts at 0.5)


class PointMass:
    """A point mass whose thrust vector follows the command through a first-order lag (the attitude loop, 50 ms),
    a = g T / h - g e_z + push, resting on the ground z >= 0; with the modes, the position loop, the hover-thrust
    estimator and the land detector in the order a control step runs them."""

    def __init__(self, p=(0.0, 0.0, 0.0), armed: bool = True, **nav_gains: float) -> None:
        self.p, self.v, self.a = np.array(p, float), np.zeros(3), np.zeros(3)
        self.thr = np.array([0.0, 0.0, 0.0 if p[2] <= 0.0 else H_TRUE])
        self.G, self.PG, self.lim = nav.gains(**nav_gains), pos.gains(), smoothing.limits()
        self.HG, self.LG = hover.gains(), landing.gains()
        self.st = nav.start(np.zeros(3))
        self.axes = smoothing.start_at(self.p)
        self.inp = np.zeros(NI.SIZE)
        self.inp[NI.STICKS:NI.STICKS + 4] = math.nan
        self.inp[NI.OB_P:NI.OB_YAW + 1] = math.nan
        self.out = np.zeros(NO.SIZE)
        self.ps, self.ps_out, self.po = np.zeros(pos.PS.SIZE), np.zeros(pos.PS.SIZE), np.zeros(PO.SIZE)
        self.hv = hover.start(0.5)
        self.ld = landing.start(landed=p[2] <= 0.0)
        self.armed, self.landed, self.push, self.t = armed, p[2] <= 0.0, np.zeros(3), 0.0
        self.touchdown_vz: float | None = None

    def step(self) -> None:
        inp = self.inp
        inp[NI.P:NI.P + 3], inp[NI.V:NI.V + 3], inp[NI.YAW] = self.p, self.v, 0.0
        inp[NI.LANDED], inp[NI.ARMED] = float(self.landed), float(self.armed)
        nav.navigate(self.G, self.lim, self.st, self.axes, inp, DT, self.out)
        if self.out[NO.DISARM] > 0.5:
            self.armed = False
        cmd = np.zeros(3)
        if self.armed and self.out[NO.POSITION] > 0.5:
            est = pos.POS_ESTIMATE.pack(p=self.p, v=self.v, a=self.a, hover=self.hv[hover.HV.H])
            assert pos.position_step(self.PG, self.out[NO.SP:NO.SP + pos.PSP.SIZE], est, self.ps, self.ps_out, DT,
                                     self.po)
            self.ps, self.ps_out = self.ps_out, self.ps
            if self.out[NO.HOLD_INTEGRAL] > 0.5:
                self.ps[:] = 0.0
            cmd = self.po[PO.THRUST:PO.THRUST + 3].copy()
            if not self.landed:
                hover.hover_update(self.HG, self.hv, self.thr[2], self.a[2], DT)
        self.thr += (cmd - self.thr) * (DT / 0.05)
        a = G0 * self.thr / H_TRUE - np.array([0.0, 0.0, G0]) + self.push
        v, p = self.v + a * DT, self.p + (self.v + a * DT) * DT
        if p[2] <= 0.0:                                            # the ground: stops, never pulls
            if self.p[2] > 0.0 and self.touchdown_vz is None:
                self.touchdown_vz = float(v[2])
            p[2], v[:], a[:] = 0.0, 0.0, 0.0
        self.a, self.v, self.p = a, v, p
        coll = float(np.linalg.norm(cmd))
        state = landing.land_update(self.LG, self.ld, self.armed, coll, self.hv[hover.HV.H], self.v, np.zeros(3), DT)
        self.landed = state == landing.ON_GROUND
        self.t += DT

    def fly(self, seconds: float, until=None) -> list[np.ndarray]:
        hist = []
        for _ in range(int(round(seconds / DT))):
            self.step()
            hist.append(np.concatenate([[self.t], self.p, self.v, self.out[NO.SP:NO.SP + 3], [self.st[NS.MODE]],
                                        self.out[NO.SP + pos.PSP.V:NO.SP + pos.PSP.V + 3]]))
            if until is not None and until(self):
                break
        return hist

    @property
    def mode(self) -> int:
        return int(self.st[NS.MODE])


def test_a_take_off_climbs_to_the_take_off_altitude_and_holds_there() -> None:
    # GIVEN an armed vehicle on the ground, MIS_TAKEOFF_ALT 10 m, switched to AUTO.TAKEOFF
    v = PointMass(takeoff_alt=10.0)
    nav.set_mode(v.st, nav.NAV_TAKEOFF)
    h = np.array(v.fly(20.0))
    z = h[:, 3]
    # THEN it is within 0.2 m of 10 m within 11 s: the setpoint climbs at MPC_TKO_SPEED (1.5 m/s) and slows for
    # the last metres as PX4's jerk-limited approach does (10.3 s here); it overshoots at most 0.3 m, ends in Hold
    first = h[np.argmax(np.abs(z - 10.0) <= 0.2), 0]
    assert first <= 11.0
    assert z.max() <= 10.3
    assert v.mode == nav.NAV_LOITER
    assert np.nanmax(h[:, 13]) <= 1.5 + 1e-9
    assert abs(z[-1] - 10.0) < 0.05 and np.hypot(h[-1, 1], h[-1, 2]) < 0.01


def test_hold_stays_put_in_a_steady_wind() -> None:
    # GIVEN a vehicle holding at 10 m, then a steady push of 1 m/s^2 (about a 5 m/s wind on this vehicle)
    v = PointMass(p=(0.0, 0.0, 10.0))
    nav.set_mode(v.st, nav.NAV_LOITER)
    v.fly(2.0)
    v.push[:] = (0.5, 1.0, 0.0)
    h = np.array(v.fly(60.0))
    # THEN the velocity integral takes the push: the last 30 s stay within 0.05 m of the hold point
    err = np.hypot(h[-12000:, 1], h[-12000:, 2])
    assert err.max() < 0.05
    assert np.hypot(h[:, 1], h[:, 2]).max() < 1.0


def test_a_50_m_goto_arrives_without_overshoot_and_returns_and_lands_and_disarms() -> None:
    # GIVEN a vehicle in Hold at 10 m, asked to reposition 40 m north and 30 m west (a DO_REPOSITION)
    v = PointMass(p=(0.0, 0.0, 10.0), rtl_return_alt=15.0)
    nav.set_mode(v.st, nav.NAV_LOITER)
    v.fly(1.0)
    target = np.array([40.0, 30.0, 10.0])
    nav.set_target(v.st, target, 0.0)
    nav.set_mode(v.st, nav.NAV_LOITER)
    h = np.array(v.fly(40.0))
    sp_at = h[np.argmax(np.linalg.norm(h[:, 7:10] - target, axis=1) < 1e-6), 0]
    # THEN 3 s after the smoothed setpoint reaches the target, the vehicle is within 0.5 m of it
    k = np.searchsorted(h[:, 0], sp_at + 3.0)
    assert np.linalg.norm(h[k, 1:4] - target) < 0.5
    u = target[:2] / np.linalg.norm(target[:2])
    assert (h[:, 1:3] @ u).max() <= np.linalg.norm(target[:2]) + 1.0          # overshoot past it at most 1 m
    # WHEN it returns to launch (RTL_RETURN_ALT 15 m for the test)
    nav.set_mode(v.st, nav.NAV_RTL)
    h = np.array(v.fly(120.0, until=lambda s: not s.armed))
    # THEN it climbs to 15 m first, flies home at that altitude, lands at home gently and disarms itself
    assert h[:, 3].max() == pytest.approx(15.0, abs=0.4)
    far = np.hypot(h[:, 1], h[:, 2]) > 5.0
    assert h[far & (h[:, 0] > h[0, 0] + 10.0), 3].min() > 14.0              # the return leg is flown high
    assert not v.armed and v.landed
    assert np.hypot(v.p[0], v.p[1]) < 0.5
    assert v.touchdown_vz is not None and abs(v.touchdown_vz) <= 0.7 + 0.05
    assert v.st[NS.T_LANDED] == pytest.approx(2.0, abs=2 * DT)              # COM_DISARM_LAND after touchdown


def test_land_descends_faster_high_up_and_at_land_speed_near_the_ground() -> None:
    v = PointMass(p=(3.0, 4.0, 20.0))
    nav.set_mode(v.st, nav.NAV_LAND)
    h = np.array(v.fly(60.0, until=lambda s: not s.armed))
    high, low = h[:, 3] > 12.0, (h[:, 3] < 8.0) & (h[:, 3] > 0.5)
    assert np.median(h[high, 6][100:]) == pytest.approx(-1.5, abs=0.1)
    assert np.median(h[low, 6]) == pytest.approx(-0.7, abs=0.05)
    assert np.hypot(v.p[0] - 3.0, v.p[1] - 4.0) < 0.05 and not v.armed


def test_position_mode_sticks_fly_a_velocity_and_centred_sticks_hold() -> None:
    # GIVEN POSCTL at 10 m, the stick pushed fully forward for 5 s (heading north), then centred
    v = PointMass(p=(0.0, 0.0, 10.0))
    nav.set_mode(v.st, nav.NAV_POSCTL)
    v.inp[NI.STICKS:NI.STICKS + 4] = (1.0, 0.0, 0.5, 0.0)
    h1 = np.array(v.fly(5.0))
    v.inp[NI.STICKS:NI.STICKS + 4] = (0.0, 0.0, 0.5, 0.0)
    h2 = np.array(v.fly(20.0))
    # THEN it flies north at up to MPC_VEL_MANUAL (10 m/s) with the slew of MPC_ACC_HOR_MAX, keeps its altitude
    assert h1[-1, 4] == pytest.approx(10.0, abs=0.6)
    assert np.abs(h1[:, 5]).max() < 0.05 and np.abs(h1[:, 3] - 10.0).max() < 0.3
    # AND once centred it stops and holds where it stopped: within 5 cm over the last 10 s (the velocity integral
    # of the stop unwinds slowly), still over the last 5 s
    assert np.abs(h2[-4000:, 1] - h2[-1, 1]).max() < 0.05
    assert np.abs(h2[-2000:, 1] - h2[-1, 1]).max() < 0.01
    assert np.abs(h2[-1, 4]) < 0.01


def test_altitude_mode_holds_height_while_tilting_and_climbs_on_throttle() -> None:
    v = PointMass(p=(0.0, 0.0, 10.0))
    nav.set_mode(v.st, nav.NAV_ALTCTL)
    v.inp[NI.STICKS:NI.STICKS + 4] = (0.5, 0.0, 0.5, 0.0)          # half forward stick, centred throttle
    h = np.array(v.fly(4.0))
    assert np.abs(h[:, 3] - 10.0).max() < 0.2                       # altitude held while it accelerates
    assert h[-1, 4] > 5.0
    v.inp[NI.STICKS:NI.STICKS + 4] = (0.0, 0.0, 1.0, 0.0)          # full throttle: MPC_Z_VEL_MAX_UP
    h = np.array(v.fly(4.0))
    assert h[-1, 6] == pytest.approx(3.0, abs=0.1)


def test_offboard_follows_position_then_velocity_setpoints() -> None:
    v = PointMass(p=(0.0, 0.0, 5.0))
    nav.set_mode(v.st, nav.NAV_OFFBOARD)
    v.inp[NI.OB_P:NI.OB_P + 3] = (2.0, -1.0, 6.0)
    v.fly(15.0)
    np.testing.assert_allclose(v.p, [2.0, -1.0, 6.0], atol=0.05)
    v.inp[NI.OB_P:NI.OB_P + 3] = math.nan
    v.inp[NI.OB_V:NI.OB_V + 3] = (1.0, 0.5, 0.0)
    v.fly(10.0)
    np.testing.assert_allclose(v.v, [1.0, 0.5, 0.0], atol=0.02)


def test_disarmed_or_stabilized_ask_nothing_of_the_position_loop() -> None:
    v = PointMass(p=(0.0, 0.0, 10.0), armed=False)
    nav.set_mode(v.st, nav.NAV_LOITER)
    v.fly(0.1)
    assert v.out[NO.POSITION] == 0.0
    v = PointMass(p=(0.0, 0.0, 10.0))
    v.fly(0.1)
    assert v.out[NO.POSITION] == 0.0 and v.mode == nav.NAV_STAB
    assert PE.SIZE == 10
