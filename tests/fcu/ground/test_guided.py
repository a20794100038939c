"""Guided commands decoded as PX4, MAVSDK and QGroundControl send them (`fcu.ground.guided`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcu import navigator as nav
from fcu.ground import guided as gd
from fcu.ground.contract import custom_mode
from plant.hil.contract import geodetic_from_world

NAN = math.nan
HERE = np.array([3.0, -4.0, 11.1])


def test_px4s_custom_modes_are_the_documented_numbers() -> None:
    # docs/spec/modes.md: STABILIZED 458752, POSCTL 196608, OFFBOARD 393216, AUTO.TAKEOFF 33816576,
    # AUTO.LOITER 50593792, AUTO.RTL 84148224, AUTO.LAND 100925440
    want = {nav.NAV_STAB: 458752, nav.NAV_POSCTL: 196608, nav.NAV_OFFBOARD: 393216, nav.NAV_TAKEOFF: 33816576,
            nav.NAV_LOITER: 50593792, nav.NAV_RTL: 84148224, nav.NAV_LAND: 100925440}
    for m, cm in want.items():
        assert custom_mode(*gd.PX4_OF_NAV[m]) == cm
    assert gd.mode_name(4, 3) == "AUTO.LOITER" and gd.mode_name(4, 4) == "AUTO.MISSION"
    assert gd.MODE_NAMES["hold"] == (4, 3) and gd.MODE_NAMES["position"] == (3, 0)


def test_takeoff_altitude_from_mavsdk_and_from_qgroundcontrol() -> None:
    # MAVSDK: every parameter NaN -> MIS_TAKEOFF_ALT
    assert gd.takeoff_altitude(NAN, NAN, 2.5, 1.1) == 2.5
    # QGroundControl: p1 = -1, p7 = requested 10 m + the current AMSL altitude (home at 1.1 m AMSL here)
    assert gd.takeoff_altitude(-1.0, 11.1, 2.5, 1.1) == pytest.approx(10.0)
    r = gd.takeoff_altitude(-1.0, 0.5, 2.5, 1.1)
    assert isinstance(r, gd.Refusal) and r.result == mav.MAV_RESULT_DENIED and "above home" in r.reason


def test_mavsdks_goto_location_becomes_the_world_point_it_names() -> None:
    # GIVEN the world point 40 m north, 30 m east of the origin (y = -30 in NWU) as MAVSDK sends it: COMMAND_INT,
    # GLOBAL_INT, degE7, z AMSL, p2 = CHANGE_MODE, p4 = yaw 90 deg clockwise (east)
    lat, lon, _ = geodetic_from_world(np.array([40.0, -30.0, 0.0]))
    t = gd.reposition(True, mav.MAV_FRAME_GLOBAL_INT, (-1.0, 1.0, 0.0, math.pi / 2), lat, lon, 20.0, HERE, 1.1,
                      1000.0)
    assert isinstance(t, gd.Target)
    np.testing.assert_allclose(t.p, [40.0, -30.0, 20.0], atol=0.01)     # degE7 is ~1 cm
    assert t.yaw == pytest.approx(-math.pi / 2) and t.change_mode
    # the relative-altitude frame puts z above home
    t = gd.reposition(True, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, (-1.0, 1.0, 0.0, NAN), lat, lon, 10.0, HERE, 1.1,
                      1000.0)
    assert isinstance(t, gd.Target) and t.p[2] == pytest.approx(11.1) and math.isnan(t.yaw)


def test_qgroundcontrols_pause_holds_where_it_is() -> None:
    # DO_REPOSITION as COMMAND_LONG: p1 = -1, p2 = CHANGE_MODE, every other parameter NaN
    t = gd.reposition(False, mav.MAV_FRAME_GLOBAL, (-1.0, 1.0, NAN, NAN), NAN, NAN, NAN, HERE, 1.1, 1000.0)
    assert isinstance(t, gd.Target)
    np.testing.assert_array_equal(t.p, HERE)


@pytest.mark.parametrize("lat, lon, frame, why", [
    (91.0, 0.0, mav.MAV_FRAME_GLOBAL, "out of range"),
    (37.46, NAN, mav.MAV_FRAME_GLOBAL, "both"),
    (38.46, 126.95, mav.MAV_FRAME_GLOBAL, "NAV_GOTO_MAX"),           # 111 km north
    (37.46, 126.95, mav.MAV_FRAME_LOCAL_NED, "frame"),
])
def test_bad_repositions_are_refused_with_the_reason(lat, lon, frame, why) -> None:
    r = gd.reposition(False, frame, (-1.0, 1.0, 0.0, NAN), lat, lon, 20.0, HERE, 1.1, 1000.0)
    assert isinstance(r, gd.Refusal) and why in r.reason


def test_mavsdks_offboard_type_masks() -> None:
    # set_position_ned 0x9F8: position and yaw; NED (1, 2, -3) is NWU (1, -2, 3); yaw 90 deg (east) is -pi/2
    s = gd.setpoint(0x9F8, (1.0, 2.0, -3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi / 2, 0.0)
    assert isinstance(s, gd.Setpoint)
    np.testing.assert_array_equal(s.p, [1.0, -2.0, 3.0])
    assert np.isnan(s.v).all() and np.isnan(s.a).all() and s.yaw == -math.pi / 2 and math.isnan(s.yaw_rate)
    # set_velocity_ned 0x9C7: velocity and yaw
    s = gd.setpoint(0x9C7, (0.0, 0.0, 0.0), (1.0, 0.5, -0.2), (0.0, 0.0, 0.0), 0.0, 0.0)
    assert isinstance(s, gd.Setpoint) and np.isnan(s.p).all()
    np.testing.assert_array_equal(s.v, [1.0, -0.5, 0.2])
    # position + velocity 0x9C0, acceleration 0xC3F (yaw rate)
    s = gd.setpoint(0x9C0, (1.0, 1.0, -1.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0)
    assert isinstance(s, gd.Setpoint) and np.isfinite(s.p).all() and np.isfinite(s.v).all()
    s = gd.setpoint(0x43F, (0.0,) * 3, (0.0,) * 3, (0.5, 0.0, 0.0), 0.0, 0.3)
    assert isinstance(s, gd.Setpoint) and s.a[0] == 0.5 and s.yaw_rate == -0.3


@pytest.mark.parametrize("mask, why", [(0x9F9, "together"), (0xDFF, "no position"),
                                       (0x9F8 | (1 << 9), "force")])
def test_type_masks_it_cannot_fly_are_refused(mask: int, why: str) -> None:
    r = gd.setpoint(mask, (1.0, 2.0, 3.0), (0.0,) * 3, (0.0,) * 3, 0.0, 0.0)
    assert isinstance(r, gd.Refusal) and why in r.reason


def test_manual_control_axes() -> None:
    s = gd.sticks(1000, -500, 500, 0)
    np.testing.assert_allclose(s, [1.0, -0.5, 0.5, 0.0])
    s = gd.sticks(0x7FFF, 0, 1500, -2000)
    assert math.isnan(s[0]) and s[2] == 1.0 and s[3] == -1.0


def test_landed_state_is_what_mavsdks_in_air_reads() -> None:
    assert gd.landed_state(False, False, nav.NAV_LOITER) == mav.MAV_LANDED_STATE_ON_GROUND
    assert gd.landed_state(True, True, nav.NAV_TAKEOFF) == mav.MAV_LANDED_STATE_ON_GROUND
    assert gd.landed_state(True, False, nav.NAV_TAKEOFF) == mav.MAV_LANDED_STATE_TAKEOFF
    assert gd.landed_state(True, False, nav.NAV_LAND) == mav.MAV_LANDED_STATE_LANDING
    assert gd.landed_state(True, False, nav.NAV_POSCTL) == mav.MAV_LANDED_STATE_IN_AIR
