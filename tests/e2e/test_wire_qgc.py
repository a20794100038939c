"""QGroundControl's connection sequence against the real fcu, played by a socket bound where QGC listens."""

from __future__ import annotations

import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from fcu import params as ctl_params


@pytest.fixture(scope="module")
def qgc(module_procs):
    pair = module_procs.pair(plant_args=["--speed", "2", "--status-s", "0"], fcu_args=["--status-s", "0"])
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", pair.ports.gcs_remote))      # where QGroundControl listens (14550 by default)
    sock.settimeout(0.2)
    tx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    rx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    rx.robust_parsing = True
    yield pair, sock, tx, rx
    sock.close()
    assert pair.stop() == {"fcu": 0, "plant": 0}


def _read(sock, rx, until, timeout: float) -> list:
    """Frames from the fcu until `until(frames)` is true or the timeout passes."""
    got: list = []
    end = time.monotonic() + timeout
    while time.monotonic() < end and not until(got):
        try:
            data, _ = sock.recvfrom(65535)
        except TimeoutError:
            continue
        got += [m for m in (rx.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
    return got


def _send(sock, tx, pair, msg) -> None:
    sock.sendto(msg.pack(tx), ("127.0.0.1", pair.ports.gcs))
    tx.seq = (tx.seq + 1) & 0xFF


def test_qgc_connection_sequence(qgc):
    pair, sock, tx, rx = qgc
    # GIVEN a ground tool listening on the fcu's ground remote port, before it has said anything
    # THEN the fcu's heartbeat arrives from component 1 (QGroundControl connects on it)
    got = _read(sock, rx, lambda g: any(m.get_type() == "HEARTBEAT" for m in g), 3.0)
    hb = [m for m in got if m.get_type() == "HEARTBEAT"]
    assert hb and hb[0].get_srcComponent() == 1 and hb[0].type == mav.MAV_TYPE_QUADROTOR
    sysid = hb[0].get_srcSystem()
    _send(sock, tx, pair, tx.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    # WHEN it asks for AUTOPILOT_VERSION through REQUEST_MESSAGE THEN it gets it and an ACCEPTED ack
    _send(sock, tx, pair, tx.command_long_encode(sysid, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                                 mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
    got = _read(sock, rx, lambda g: {"AUTOPILOT_VERSION", "COMMAND_ACK"} <= {m.get_type() for m in g}, 3.0)
    av = [m for m in got if m.get_type() == "AUTOPILOT_VERSION"]
    ack = [m for m in got if m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_REQUEST_MESSAGE]
    assert av and ack and ack[0].result == mav.MAV_RESULT_ACCEPTED
    assert av[0].capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av[0].capabilities & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE

    # WHEN it downloads every parameter THEN all arrive, typed as PX4 types them, indices 0..count-1, count stable
    _send(sock, tx, pair, tx.param_request_list_encode(sysid, 1))
    values: dict[int, object] = {}

    def complete(g):
        for m in g:
            if m.get_type() == "PARAM_VALUE":
                values[m.param_index] = m
        return values and len(values) == next(iter(values.values())).param_count

    _read(sock, rx, complete, 10.0)
    assert values, "no PARAM_VALUE"
    count = next(iter(values.values())).param_count
    assert sorted(values) == list(range(count))
    assert all(m.param_count == count for m in values.values())
    types = {m.param_id: m.param_type for m in values.values()}
    assert types["SMC_EPS"] == mav.MAV_PARAM_TYPE_REAL32 and types["CTL_MODE"] == mav.MAV_PARAM_TYPE_INT32
    names = {m.param_id for m in values.values()}
    assert {p.name for p in ctl_params.PARAMS} <= names          # every controller gain is a parameter

    # WHEN it asks for the mission THEN there is none (MISSION_COUNT 0)
    _send(sock, tx, pair, tx.mission_request_list_encode(sysid, 1, 0))
    got = _read(sock, rx, lambda g: any(m.get_type() == "MISSION_COUNT" for m in g), 3.0)
    mc = [m for m in got if m.get_type() == "MISSION_COUNT"]
    assert mc and mc[0].count == 0

    # AND HOME_POSITION comes on request, at the thesis' campus
    _send(sock, tx, pair, tx.command_long_encode(sysid, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                                 mav.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0))
    got = _read(sock, rx, lambda g: any(m.get_type() == "HOME_POSITION" for m in g), 3.0)
    home = [m for m in got if m.get_type() == "HOME_POSITION"]
    assert home and abs(home[0].latitude * 1e-7 - 37.4597) < 1e-4 and abs(home[0].longitude * 1e-7 - 126.9519) < 1e-4
