"""What a ground tool hears, recorded: each stream on sim_time from its own time stamp, in degrees, MAVLink signs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2
from recordings import STILL
from rrdread import read_rows, scalars

from gcs.telemetry import TelemetryLogger
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn


def test_telemetry_logger_from_mavlink(tmp_path: Path) -> None:
    # GIVEN the fcu's streams as a ground tool parses them
    tx = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    rx = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    msgs = []
    for k in range(50):                                   # 1 s of ATTITUDE at 50 Hz
        msgs.append(tx.attitude_encode(k * 20, 0.1, 0.2, -0.3, 0.01, 0.02, 0.03))
    for k in range(10):
        msgs.append(tx.attitude_target_encode(k * 100, 0, [np.cos(0.05), np.sin(0.05), 0, 0], 0, 0, 0, 0.5))
        msgs.append(tx.named_value_float_encode(k * 100, b"Q1_C", 0.5))
        msgs.append(tx.named_value_float_encode(k * 100, b"NN_DX", 0.25))
        msgs.append(tx.actuator_output_status_encode(k * 100_000, 63, [900.0, 901, 902, 903, 0.5, -0.5] + [0] * 26))
    msgs.append(tx.sys_status_encode(0, 0, 0, 250, 0xFFFF, -1, -1, 0, 0, 0, 0, 0, 0))
    msgs.append(tx.statustext_encode(6, b"mode STABILIZED"))
    parsed = [rx.parse_buffer(m.pack(tx))[0] for m in msgs]
    path = tmp_path / "tel.rrd"
    r = rrlog.open_recorder("test-tel", rrd=path, on_exit=False)
    tl = r.attach(TelemetryLogger, 2, clock=STILL)
    for m in parsed:
        tl.log_message(m)
    r.close()
    rows, _, _ = read_rows(path)
    # THEN each stream lands on sim_time from its own time stamp, in degrees, MAVLink signs untouched
    roll = rows[rn.euler_path("roll", rn.MAV)]
    assert np.array_equal(roll.t_ns, np.arange(50) * 20_000_000)
    assert np.allclose(scalars(roll)[:, 0], np.degrees(0.1), atol=1e-5)
    assert np.allclose(scalars(rows[rn.euler_path("yaw", rn.MAV)])[:, 0], np.degrees(-0.3), atol=1e-5)
    tgt = rows[rn.euler_path("roll", "mav_target")]
    assert tgt.t_ns.size == 10 and np.allclose(scalars(tgt)[:, 0], 5.7296, atol=1e-3)
    assert np.allclose(scalars(rows[rn.joint_path(0, "mav_cmd")])[:, 0], np.degrees(0.5), atol=1e-5)
    assert np.allclose(scalars(rows[rn.delta_path("x", "mav_nn")])[:, 0], 0.25)
    rot = rows[f"{rn.ROTORS_PLOT}/mav"]
    assert np.array_equal(rot.t_ns, np.arange(10) * 100_000_000)
    assert np.allclose(scalars(rot)[0], [900, 901, 902, 903])
    assert np.allclose(scalars(rows[f"{rn.LOAD_PLOT}/mav"])[:, 0], 25.0)
    assert rn.LOG in rows
