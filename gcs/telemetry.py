"""`gcs watch --rerun`'s recording: the fcu's MAVLink telemetry as a ground tool hears it."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import rerun as rr

from fcu.ground.contract import MASK_IGNORE_ATTITUDE
from plant.frames import euler_from_quat
from plant.hil import contract as hil
from plant.hil.codec import Message
from plant.runtime import rrnames as rn
from plant.runtime import rrstream
from plant.runtime.recording import TELEMETRY_FLUSH_SIM_S, Batched, RowBuffer, Series, log_styles, send_series

# --- the fcu's MAVLink telemetry as a ground tool hears it ---------------------------------------------------------

NVF_JOINTS = {"Q1": (0, rn.MAV), "Q2": (1, rn.MAV), "Q1_C": (0, rn.CMD), "Q2_C": (1, rn.CMD)}
NVF_NN = {"NN_DX": "x", "NN_DY": "y", "NN_DZ": "z"}


def telemetry_series(n_links: int = 2) -> dict[str, tuple[Series, ...]]:
    """Per message kind, the series `TelemetryLogger` fills (all leaves `mav`)."""
    out: dict[str, tuple[Series, ...]] = {
        "ATTITUDE": tuple([Series(rn.euler_path(a, rn.MAV), ("telemetry",), "deg", rn.MAV) for a in rn.EULER_AXES]
                          + [Series(rn.rate_path(a, rn.MAV), ("telemetry",), "deg/s, FRD", rn.MAV)
                             for a in rn.RATE_AXES]),
        "ATTITUDE_TARGET": tuple(Series(rn.euler_path(a, "mav_target"), ("target (telemetry)",), "deg", rn.MAV)
                                 for a in rn.EULER_AXES),
        "ACTUATOR_OUTPUT_STATUS": (
            Series(f"{rn.ROTORS_PLOT}/{rn.MAV}", tuple(f"ω{k + 1} telemetry" for k in range(4)), "rad/s", rn.MAV),
            Series(f"{rn.TORQUES_PLOT}/{rn.MAV}", tuple(f"τ{i + 1} telemetry" for i in range(n_links)), "N·m", rn.MAV)),
        "SYS_STATUS": (Series(f"{rn.LOAD_PLOT}/{rn.MAV}", ("load (SYS_STATUS)",), "%", rn.MAV),),
        "GLOBAL_POSITION_INT": (Series(f"{rn.ALTITUDE_PLOT}/{rn.MAV}", ("relative alt (telemetry)",), "m", rn.MAV),),
    }
    for name, (i, leaf) in NVF_JOINTS.items():
        out[name] = (Series(rn.joint_path(i, f"mav_{leaf}"), (f"{name} telemetry",), "deg", rn.MAV),)
    for name, a in NVF_NN.items():
        out[name] = (Series(rn.delta_path(a, "mav_nn"), ("NN (telemetry)",), "N·m, FRD", rn.MAV),)
    return out


def telemetry_row(msg: Message) -> tuple[str, int, np.ndarray] | None:
    """(kind, time_us, display row) of one fcu telemetry message, or None for a message not plotted.

    Pure: MAVLink messages are already in the aerospace convention; only units change (rad -> deg).
    """
    kind = msg.get_type()
    if kind == "ATTITUDE":
        v = [msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed]
        return kind, msg.time_boot_ms * 1000, np.degrees(np.array(v, dtype=float))
    if kind == "ATTITUDE_TARGET":
        if msg.type_mask & MASK_IGNORE_ATTITUDE:          # attitude ignored: nothing to plot
            return None
        eul_thesis = euler_from_quat(hil.quat_from_mav(np.array(msg.q, dtype=float)))
        return kind, msg.time_boot_ms * 1000, np.degrees(hil.euler_to_mav(eul_thesis))
    if kind == "ACTUATOR_OUTPUT_STATUS":
        return kind, int(msg.time_usec), np.array(msg.actuator[:6], dtype=float)
    if kind == "SYS_STATUS":
        return None                      # SYS_STATUS has no time stamp: `TelemetryLogger` stamps it
    if kind == "GLOBAL_POSITION_INT":
        return kind, msg.time_boot_ms * 1000, np.array([msg.relative_alt * 1e-3])
    if kind == "NAMED_VALUE_FLOAT":
        name = msg.name.rstrip("\x00") if isinstance(msg.name, str) else msg.name.decode().rstrip("\x00")
        if name in NVF_JOINTS:
            return name, msg.time_boot_ms * 1000, np.array([math.degrees(msg.value)])
        if name in NVF_NN:
            return name, msg.time_boot_ms * 1000, np.array([msg.value])
    return None


class TelemetryLogger(Batched):
    """`gcs watch --rerun`: the fcu's streams on `sim_time` (from time_boot_ms / time_usec), batched per kind."""

    CAPACITY = 200
    FLUSH_SIM_S = TELEMETRY_FLUSH_SIM_S

    def __init__(self, rec: rr.RecordingStream, n_links: int = 2, capacity: int = 200,
                 flush_s: float | None = None,
                 clock: Callable[[], float] = time.monotonic, flush_sim_s: float | None = None) -> None:
        super().__init__(rec, flush_s, clock, flush_sim_s)
        self.series = telemetry_series(n_links)
        self.bufs = {k: RowBuffer(sum(s.width for s in ss), capacity) for k, ss in self.series.items()}
        self.n_links = n_links
        self.last_t_us = 0
        for ss in self.series.values():
            log_styles(rec, ss)

    def log_message(self, msg: Message) -> None:
        """One received message; kinds that are not plotted are ignored (STATUSTEXT goes to the text log)."""
        if self.closed:
            return
        kind = msg.get_type()
        if kind == "SYS_STATUS":
            self._append("SYS_STATUS", self.last_t_us, np.array([msg.load / 10.0]))
            return
        if kind == "STATUSTEXT":
            rrstream.set_sim_time(self.rec, self.last_t_us)
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            self.rec.log(rn.LOG, rr.TextLog(text.rstrip("\x00"), level=_severity(msg.severity)))
            return
        r = telemetry_row(msg)
        if r is None:
            return
        k, t_us, row = r
        if k == "ACTUATOR_OUTPUT_STATUS":
            row = row[:4 + self.n_links]
        self.last_t_us = max(self.last_t_us, t_us)
        self._append(k, t_us, row)

    def _append(self, kind: str, t_us: int, row: np.ndarray) -> None:
        b = self.bufs[kind]
        b.append(t_us, row)
        self._maybe_flush(b.full, t_us)

    def _send(self) -> None:
        for kind, b in self.bufs.items():
            t_us, rows = b.take()
            send_series(self.rec, self.series[kind], t_us, rows)
            self.rows_sent += t_us.size


def _severity(sev: int) -> str:
    return "ERROR" if sev <= 3 else "WARN" if sev == 4 else "INFO" if sev <= 6 else "DEBUG"


