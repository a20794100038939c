"""Test helper: a .tlog read back by pymavlink's own log reader, and the stream rates in it."""

from __future__ import annotations

import os
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

# docs/spec/wire.md, default stream rates (Hz), judged by time_boot_ms (simulated time)
STREAM_HZ = {"ATTITUDE": 50, "ATTITUDE_QUATERNION": 50, "ATTITUDE_TARGET": 10, "ACTUATOR_OUTPUT_STATUS": 10,
             "SYS_STATUS": 1, "NAMED_VALUE_FLOAT": 10, "GLOBAL_POSITION_INT": 5}
RATE_TOL = 0.05            # relative


def read_tlog(path: Path) -> list:
    """Every message of a .tlog, through pymavlink's own log reader."""
    mlog = mavutil.mavlink_connection(str(path), dialect="common")
    out = []
    while True:
        m = mlog.recv_match()
        if m is None:
            return out
        if m.get_type() != "BAD_DATA":
            out.append(m)


def stream_rates(msgs: list) -> dict[str, float]:
    """Per message type, its rate in Hz on the message's own time stamp (time_boot_ms / time_usec).

    NAMED_VALUE_FLOAT is judged per name (each name is one stream); SYS_STATUS has no stamp, so it is judged on
    the ATTITUDE time around it.
    """
    stamps: dict[str, list[float]] = defaultdict(list)
    last_boot_s = 0.0
    for m in msgs:
        k = m.get_type()
        if hasattr(m, "time_boot_ms"):
            last_boot_s = m.time_boot_ms * 1e-3
            t = last_boot_s
        elif hasattr(m, "time_usec"):
            t = m.time_usec * 1e-6
        else:
            t = last_boot_s
        if k == "NAMED_VALUE_FLOAT":
            k = f"{k}:{m.name}"
        stamps[k].append(t)
    rates = {}
    for k, ts in stamps.items():
        if len(ts) >= 3 and ts[-1] > ts[0]:
            rates[k] = (len(ts) - 1) / (ts[-1] - ts[0])
    return rates


def assert_default_rates(rates: dict[str, float]) -> None:
    for k, hz in STREAM_HZ.items():
        found = {n: r for n, r in rates.items() if n.split(":")[0] == k}
        assert found, f"no {k} in the tlog"
        for n, r in found.items():
            assert abs(r - hz) <= RATE_TOL * hz, f"{n}: {r:.2f} Hz, expected {hz} Hz"
