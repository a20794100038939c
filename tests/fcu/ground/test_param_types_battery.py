"""What the vehicle tells a ground station is true: parameters typed as PX4 types them (integers INT32, bytewise),
no battery reported as none, and a long answer split into datagrams every receiver reads whole."""

from __future__ import annotations

import struct

import numpy as np
from groundmsg import roundtrip
from pymavlink.dialects.v20 import common as mav

from fcu import params as fparams
from fcu.ground.core import Ground
from fcu.ground.params import GROUND_PARAMS, ParamStore
from fcu.ground.streams import Telemetry
from fcu.process.outbox import MAX_DATAGRAM, datagrams
from plant.hil import contract as hil
from plant.hil import messages as hilmsg
from plant.model import default_model
from plant.state import initial_state

NOW = 100.0
#: PX4's integer parameters are its switches and modes; here: bool and enum units and the seed.
INTEGER = {p.name for p in fparams.PARAMS + GROUND_PARAMS if p.unit in ("bool", "enum")} | {"NN_SEED"}


def as_int_bytes(n: int) -> float:
    """What PX4 puts in param_value for an INT32 n (bytewise): n's bytes read as a float32."""
    return struct.unpack("<f", struct.pack("<i", n))[0]


def values(g: Ground) -> dict[str, mav.MAVLink_message]:
    outs = g.handle(roundtrip(mav.MAVLink_param_request_list_message(1, 1)), NOW)
    return {o.msg.param_id: roundtrip(o.msg) for o in outs if o.msg.get_type() == "PARAM_VALUE"}


def param_set(name: str, value: float, kind: int) -> mav.MAVLink_message:
    return roundtrip(mav.MAVLink_param_set_message(1, 1, name.encode(), value, kind))


def test_integer_parameters_are_int32_bytewise_and_the_rest_real32() -> None:
    got = values(Ground())
    assert {n for n, m in got.items() if m.param_type == mav.MAV_PARAM_TYPE_INT32} == INTEGER
    assert all(m.param_type == mav.MAV_PARAM_TYPE_REAL32 for n, m in got.items() if n not in INTEGER)
    # CTL_MODE 0 and SAF_EN 1 (defaults) carry the int's bytes; SMC_EPS its float32
    assert struct.pack("<f", got["SAF_EN"].param_value) == struct.pack("<i", 1)
    assert struct.pack("<f", got["CTL_MODE"].param_value) == struct.pack("<i", 0)
    assert got["SMC_EPS"].param_value == np.float32(0.05)


def test_param_set_takes_int32_for_an_integer_parameter_and_real32_for_any() -> None:
    g = Ground()
    out = g.handle(param_set("CTL_MODE", as_int_bytes(1), mav.MAV_PARAM_TYPE_INT32), NOW)
    assert g.params.values["CTL_MODE"] == 1.0 and not [o for o in out if o.msg.get_type() == "STATUSTEXT"]
    echo = roundtrip(out[0].msg)
    assert echo.param_type == mav.MAV_PARAM_TYPE_INT32 and echo.param_value == np.float32(as_int_bytes(1))
    g.handle(param_set("NN_SEED", as_int_bytes(123456), mav.MAV_PARAM_TYPE_INT32), NOW)
    assert g.params.values["NN_SEED"] == 123456.0
    g.handle(param_set("CTL_MODE", 0.0, mav.MAV_PARAM_TYPE_REAL32), NOW)      # a tool that sends REAL32
    assert g.params.values["CTL_MODE"] == 0.0
    # an INT32 for a float parameter is refused, the value in force echoed
    out = g.handle(param_set("SMC_EPS", as_int_bytes(1), mav.MAV_PARAM_TYPE_INT32), NOW)
    assert g.params.values["SMC_EPS"] == np.float32(0.05)
    assert any("SMC_EPS: type 6 refused (REAL32)" == o.msg.text for o in out if o.msg.get_type() == "STATUSTEXT")


def test_a_saved_parameter_file_types_each_as_served(tmp_path) -> None:
    store = ParamStore()
    store.save(tmp_path / "p.params")
    rows = {f[2]: f for f in (ln.split("\t") for ln in (tmp_path / "p.params").read_text().splitlines()
                              if not ln.startswith("#"))}
    assert rows["CTL_MODE"][3:] == ["0", "6"] and rows["SAF_EN"][3:] == ["1", "6"] and rows["SMC_EPS"][4] == "9"
    back = ParamStore()
    back.load(tmp_path / "p.params")
    assert back.values == store.values


def test_no_battery_is_reported_as_none() -> None:
    model = default_model()
    meas = hil.measure(initial_state(model), 0, model.n_links)
    g = Ground()
    tel = Telemetry(0, meas, np.array([1.0, 0, 0, 0]), np.zeros(4), np.zeros(2), np.zeros(3), 0.1)
    for hil_up in (False, True):
        g.hil_up = hil_up
        s = roundtrip(g.sys_status(tel))
        bit = mav.MAV_SYS_STATUS_SENSOR_BATTERY
        # MAVLink: voltage UINT16_MAX "not sent", current -1 "not measured", remaining -1 "not estimated"; its bit
        # clear in present, enabled and health
        assert (s.voltage_battery, s.current_battery, s.battery_remaining) == (65535, -1, -1)
        assert not (s.onboard_control_sensors_present | s.onboard_control_sensors_enabled
                    | s.onboard_control_sensors_health) & bit
        # the geofence, also absent, stays "not in error" (MAVProxy's fence module reads that bit)
        assert s.onboard_control_sensors_health & mav.MAV_SYS_STATUS_GEOFENCE


def test_the_parameter_list_leaves_in_datagrams_a_2048_byte_reader_reads_whole() -> None:
    g = Ground()
    outs = g.handle(roundtrip(mav.MAVLink_param_request_list_message(1, 1)), NOW)
    link = mav.MAVLink(None, 1, 1)
    frames = [hilmsg.pack(link, o.msg) for o in outs]
    grams = datagrams(frames)
    assert sum(map(len, frames)) > 2048                 # one datagram would be cut by MAVSDK's 2048-byte read
    assert len(grams) > 1 and all(len(d) <= MAX_DATAGRAM for d in grams) and b"".join(grams) == b"".join(frames)
    rx = mav.MAVLink(None, 255, 190)
    got = [m.param_id for d in grams for m in rx.parse_buffer(d[:2048]) or []]
    assert len(got) == len(ParamStore())
