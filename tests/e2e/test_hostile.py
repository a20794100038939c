"""Well-formed MAVLink 2 with hostile values, against a real fcu: each defect of the hostile-input review, fixed.

Every test talks to plant + fcu processes over loopback (one pair for the module, its ports free ports); each
would fail on the code before the fix (named in its docstring).
"""

from __future__ import annotations

import math
import struct
import threading
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcu.ground import reports
from gcs.client import Vehicle, quat_ned

OTHER_COMPONENTS = (2, 25, 100, 154, 190, 200, 250, 255)
ACK_S = 1.0                         # wall: the longest an answer may take on a loaded 2-core machine
SILENCE_S = 0.4                     # wall: how long we listen to be sure nothing answers


@pytest.fixture(scope="module")
def pair(module_procs):
    p = module_procs.pair(plant_args=["--status-s", "0"], fcu_args=["--status-s", "0"])
    yield p
    p.stop()


@pytest.fixture
def v(pair):
    with Vehicle("127.0.0.1", pair.ports.api, 1, timeout=30.0) as veh:
        yield veh


def command(v: Vehicle, cmd: int, *p: float, comp: int = 1, sysid: int = 1) -> object | None:
    """COMMAND_LONG cmd with params p to (sysid, comp); its COMMAND_ACK or None (silence)."""
    p = list(p) + [0.0] * (7 - len(p))
    v.send(mav.MAVLink_command_long_message(sysid, comp, cmd, 0, *p))
    return v.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, ACK_S if comp in (0, 1)
                      else SILENCE_S)


def interval(v: Vehicle, mid: int) -> object | None:
    """GET_MESSAGE_INTERVAL of mid: its COMMAND_ACK's result and the MESSAGE_INTERVAL (same datagram, after it)."""
    v.last.pop("MESSAGE_INTERVAL", None)
    ack = command(v, mav.MAV_CMD_GET_MESSAGE_INTERVAL, mid)
    m = v.last.get("MESSAGE_INTERVAL") or v.wait_for(lambda m: m.get_type() == "MESSAGE_INTERVAL", ACK_S)
    return (ack.result if ack else None), m


def alive(pair) -> bool:
    return all(pr.poll() is None for pr in pair.procs.values())


def attitude_target(v: Vehicle) -> list[float]:
    m = v.wait_for(lambda m: m.get_type() == "ATTITUDE_TARGET", 2.0)
    assert m is not None, "no ATTITUDE_TARGET"
    return list(m.q)


def test_message_interval_that_does_not_fit_is_denied_and_the_fcu_flies_on(pair, v):
    """Was: ACCEPTED, then GET_MESSAGE_INTERVAL packed 3e9 into int32, the fcu exited with code 1."""
    # GIVEN a flying vehicle WHEN a ground tool asks for ATTITUDE every 3e9 µs (more than MESSAGE_INTERVAL holds)
    ack = command(v, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 3e9)
    # THEN it is DENIED, and asking for the interval is answered (the stream's own rate, 50 Hz)
    assert ack is not None and ack.result == mav.MAV_RESULT_DENIED
    result, iv = interval(v, mav.MAVLINK_MSG_ID_ATTITUDE)
    assert result == mav.MAV_RESULT_ACCEPTED and iv.message_id == 30 and iv.interval_us == 20_000
    # AND the longest interval that fits (the largest float32 param2 below 2^31) is accepted and read back
    longest = 2**31 - 128
    ack = command(v, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HOME_POSITION, longest)
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    result, iv = interval(v, mav.MAVLINK_MSG_ID_HOME_POSITION)
    assert result == mav.MAV_RESULT_ACCEPTED and iv.message_id == 242 and iv.interval_us == longest
    assert command(v, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 242, 0).result == mav.MAV_RESULT_ACCEPTED
    assert v.wait_for(lambda m: m.get_type() == "ATTITUDE", 2.0) is not None and alive(pair)


@pytest.mark.parametrize("comp", OTHER_COMPONENTS)
def test_messages_for_other_components_are_ignored(pair, v, comp):
    """Was: executed and ACKed whatever target_component said (only the system was checked)."""
    q_before = attitude_target(v)
    # WHEN every state-changing and reading message is addressed to another component of system 1
    v.send(mav.MAVLink_set_attitude_target_message(0, 1, comp, 7 | 64, quat_ned(10, 0, 0), 0, 0, 0, 0))
    for cmd, p in ((mav.MAV_CMD_DO_SET_ACTUATOR, (0.1, 0.1, math.nan, math.nan, math.nan, math.nan, 0)),
                   (mav.MAV_CMD_DO_GRIPPER, (1, 1)), (mav.MAV_CMD_DO_SET_MODE, (1, 7)),
                   (mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION,))):
        # THEN no command is answered
        assert command(v, cmd, *p, comp=comp) is None, (cmd, comp)
    v.send(mav.MAVLink_param_set_message(1, comp, b"SMC_EPS", 0.2, mav.MAV_PARAM_TYPE_REAL32))
    v.send(mav.MAVLink_param_request_read_message(1, comp, b"SMC_EPS", -1))
    v.send(mav.MAVLink_param_request_list_message(1, comp))
    v.send(mav.MAVLink_mission_request_list_message(1, comp, 0))
    # AND no parameter or mission answer comes, nothing changed: the target, the parameter
    assert v.wait_for(lambda m: m.get_type() in ("PARAM_VALUE", "MISSION_COUNT"), SILENCE_S) is None
    assert np.allclose(attitude_target(v), q_before, atol=1e-6)
    assert v.param_get("SMC_EPS") == np.float32(0.05)
    # AND the same message to component 1, or to 0 (broadcast), is answered
    for c in (1, 0):
        ack = command(v, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, comp=c)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("cmd, p", [
    (mav.MAV_CMD_DO_SET_ACTUATOR, (0, 0, math.nan, math.nan, math.nan, math.nan, math.inf)),
    (mav.MAV_CMD_DO_SET_ACTUATOR, (0, 0, math.nan, math.nan, math.nan, math.nan, math.nan)),
    (mav.MAV_CMD_DO_SET_ACTUATOR, (0, 0, math.nan, math.nan, math.nan, math.nan, 0.5)),
    (mav.MAV_CMD_DO_SET_MODE, (1, math.nan)),
    (mav.MAV_CMD_DO_SET_MODE, (1, 7.5)),
    (mav.MAV_CMD_DO_SET_MODE, (math.inf, 7)),
    (mav.MAV_CMD_DO_GRIPPER, (math.inf, 1)),
    (mav.MAV_CMD_DO_GRIPPER, (1, math.nan)),
    (mav.MAV_CMD_REQUEST_MESSAGE, (math.inf,)),
    (mav.MAV_CMD_REQUEST_MESSAGE, (148.5,)),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (math.nan, 1e5)),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (30, math.nan)),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (30, -7)),
    (mav.MAV_CMD_GET_MESSAGE_INTERVAL, (-math.inf,)),
], ids=lambda x: str(x))
def test_selectors_that_are_not_finite_integers_in_range_are_denied(pair, v, cmd, p):
    """Was: DO_SET_ACTUATOR with param7 = +inf ACCEPTED as actuator set 0; int() truncated fractions."""
    q_before = v.param_get("ARM_QMAX")
    ack = command(v, cmd, *p)
    assert ack is not None and ack.result == mav.MAV_RESULT_DENIED, ack
    assert v.param_get("ARM_QMAX") == q_before and alive(pair)


def test_param_set_of_another_type_is_refused_and_the_value_in_force_echoed(pair, v):
    """Was: an INT32-typed PARAM_SET whose bytes are 1 was taken as the float 1.4e-45."""
    # GIVEN SMC_EPS at its default WHEN a tool sets it as INT32 1 (its bytes, as MAVLink carries them)
    as_float = struct.unpack("<f", struct.pack("<i", 1))[0]
    v.send(mav.MAVLink_param_set_message(1, 1, b"SMC_EPS", as_float, mav.MAV_PARAM_TYPE_INT32))
    # THEN the fcu echoes the value in force (REAL32) and says why
    m = v.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id.startswith("SMC_EPS"), ACK_S)
    assert m is not None and m.param_value == np.float32(0.05) and m.param_type == mav.MAV_PARAM_TYPE_REAL32
    v.wait_for(lambda m: False, 0.3)
    assert any("REAL32" in t for t in v.statustexts)
    assert v.param_get("SMC_EPS") == np.float32(0.05)


def test_set_mode_message_follows_the_rules_of_do_set_mode(pair, v):
    """Was: SET_MODE (message 11) ignored."""
    offboard, stabilized = 6 << 16, 7 << 16
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    try:
        # GIVEN no attitude setpoint streaming WHEN an older tool sends SET_MODE OFFBOARD THEN DENIED (as PX4)
        v.send(mav.MAVLink_set_mode_message(1, base, offboard))
        ack = v.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_DO_SET_MODE, ACK_S)
        assert ack is not None and ack.result == mav.MAV_RESULT_DENIED
        # WHEN setpoints flow THEN SET_MODE OFFBOARD is accepted and the heartbeat shows it
        v.send(mav.MAVLink_set_attitude_target_message(0, 1, 1, 7 | 64, quat_ned(0, 0, 0), 0, 0, 0, 0))
        v.send(mav.MAVLink_set_mode_message(1, base, offboard))
        ack = v.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_DO_SET_MODE, ACK_S)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        hb = v.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 2.0)
        assert hb is not None and hb.custom_mode == offboard
        # AND a mode without the custom flag is refused, for another system ignored
        v.send(mav.MAVLink_set_mode_message(1, 0, stabilized))
        ack = v.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_DO_SET_MODE, ACK_S)
        assert ack is not None and ack.result != mav.MAV_RESULT_ACCEPTED
        v.send(mav.MAVLink_set_mode_message(7, base, stabilized))
        assert v.wait_for(lambda m: m.get_type() == "COMMAND_ACK", SILENCE_S) is None
    finally:
        v.send(mav.MAVLink_set_mode_message(1, base, stabilized))
        v.wait_for(lambda m: m.get_type() == "COMMAND_ACK", ACK_S)


def test_sys_status_claims_what_the_vehicle_has(pair, v):
    """Was: every present/enabled/health bit zero (MAVProxy announced a fence breach), errors_comm 0."""
    # GIVEN a flying vehicle WHEN a few corrupt frames reach the API port
    frame = bytearray(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav.MAVLink(None, 255, 190)))
    frame[-1] ^= 0xFF                                            # a bad checksum
    for _ in range(5):
        v.link.send(bytes(frame), v.addr)
    st = None
    end = time.monotonic() + 4.0
    while time.monotonic() < end:
        st = v.wait_for(lambda m: m.get_type() == "SYS_STATUS", 2.0)
        if st is not None and st.errors_comm >= 5:
            break
    # THEN SYS_STATUS says what it has: gyro, accelerometer, rate and attitude control, motors; healthy; no fence
    assert st is not None and st.errors_comm >= 5
    have = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
    for field in ("onboard_control_sensors_present", "onboard_control_sensors_enabled",
                  "onboard_control_sensors_health"):
        assert getattr(st, field) & have == have, field
    # AND no geofence: not present, not enabled, and not in error (MAVProxy says "fence breach" on health 0)
    fence = mav.MAV_SYS_STATUS_GEOFENCE
    assert not st.onboard_control_sensors_present & fence and not st.onboard_control_sensors_enabled & fence
    assert st.onboard_control_sensors_health & fence
    assert st.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK


def test_a_failing_reply_builder_is_counted_answered_failed_and_the_vehicle_flies_on(procs, monkeypatch):
    """The class of defect 1: an exception while building an answer must not end the fcu or stall the lockstep."""
    from fcu.process.cli import FcuProcess, build_parser

    plant, _ = procs.plant("--speed", "1")
    try:
        args = build_parser().parse_args(["--plant", f"127.0.0.1:{procs.hil}", "--gcs-port", str(procs.gcs),
                                          "--gcs-remote", str(procs.gcs_remote), "--api-port", str(procs.api),
                                          "--api-remote", str(procs.api_remote), "--status-s", "0"])
        fcu = FcuProcess(args)

        def broken(sysid: int) -> object:
            raise RuntimeError("injected: AUTOPILOT_VERSION cannot be built")

        monkeypatch.setattr(reports, "autopilot_version", broken)   # GIVEN a reply builder that raises
        runner = threading.Thread(target=fcu.run, daemon=True)
        runner.start()
        try:
            with Vehicle("127.0.0.1", procs.api, 1, timeout=30.0) as veh:
                first = veh.wait_for(lambda m: m.get_type() == "ATTITUDE", 60.0)   # the plant up (a loaded machine)
                assert first is not None, "no ATTITUDE: the plant never stepped"
                t0 = first.time_boot_ms
                steps0 = fcu.stats.steps
                # WHEN a ground tool asks for AUTOPILOT_VERSION, three times
                acks = [command(veh, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
                        for _ in range(3)]
                # THEN each gets COMMAND_ACK FAILED, the error is said once, and the vehicle flies on
                assert [a.result if a else None for a in acks] == [mav.MAV_RESULT_FAILED] * 3
                veh.wait_for(lambda m: False, 0.3)
                said = [t for t in veh.statustexts if t.startswith("fcu error")]
                assert said == ["fcu error answering COMMAND_LONG: RuntimeError"]
                t1 = veh.wait_for(lambda m: m.get_type() == "ATTITUDE", 5.0).time_boot_ms
                assert t1 - t0 >= 100 and fcu.stats.steps > steps0 and runner.is_alive()
                assert fcu.contract_errors == {"answering COMMAND_LONG: RuntimeError": 3}
                assert fcu.ground.counters.errors == 3
                # AND the other answers still work
                assert command(veh, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HEARTBEAT).result == \
                    mav.MAV_RESULT_ACCEPTED
        finally:
            fcu.stop.requested = True
            runner.join(10.0)
    finally:
        procs.stop_all()


def test_a_failing_stream_builder_is_counted_and_the_lockstep_goes_on(procs, monkeypatch):
    """The class of defect 1, on the telemetry side: a stream message that raises while built or packed."""
    from fcu.process.cli import FcuProcess, build_parser

    procs.plant("--speed", "2")
    try:
        args = build_parser().parse_args(["--plant", f"127.0.0.1:{procs.hil}", "--gcs-port", str(procs.gcs),
                                          "--gcs-remote", str(procs.gcs_remote), "--api-port", str(procs.api),
                                          "--api-remote", str(procs.api_remote), "--status-s", "0"])
        fcu = FcuProcess(args)
        real = reports.sys_status
        monkeypatch.setattr(reports, "sys_status",                                                   # GIVEN
                            lambda g, tel: mav.MAVLink_sys_status_message(0, 0, 0, 1 << 40, *([0] * 12)))
        runner = threading.Thread(target=fcu.run, daemon=True)
        runner.start()
        try:
            with Vehicle("127.0.0.1", procs.api, 1, timeout=30.0) as veh:
                # WHEN the 1 Hz SYS_STATUS cannot be packed (load overflows its uint16) for 3 s of sim time
                first = veh.wait_for(lambda m: m.get_type() == "ATTITUDE", 60.0)   # the plant up (a loaded machine)
                assert first is not None, "no ATTITUDE: the plant never stepped"
                t0 = first.time_boot_ms
                while veh.wait_for(lambda m: m.get_type() == "ATTITUDE", 5.0).time_boot_ms < t0 + 3000:
                    pass
                # THEN the lockstep went on, the error was counted and said once, the other streams flow
                assert runner.is_alive() and fcu.contract_errors.get("packing SYS_STATUS: error", 0) >= 2
                monkeypatch.setattr(reports, "sys_status", real)
                assert veh.wait_for(lambda m: m.get_type() == "SYS_STATUS", 3.0) is not None
        finally:
            fcu.stop.requested = True
            runner.join(10.0)
    finally:
        procs.stop_all()
