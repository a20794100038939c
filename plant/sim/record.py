"""The plant's recording: its true state at full rate and the 3D vehicle (`plant.runtime.recording`'s base)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import rerun as rr

from plant.dynamics import arm_points_rows
from plant.frames import euler_rows
from plant.hil import contract as hil
from plant.model import Model
from plant.runtime import rrnames as rn
from plant.runtime import rrstream
from plant.runtime.recording import FILE_BATCH, Batched, RowBuffer, Series, log_styles, send_series
from plant.state import Layout

# --- the true state and the 3D vehicle ---------------------------------------------------------------------------

def truth_series(n_links: int = 2, realism: bool = False) -> tuple[Series, ...]:
    """The series the truth logger sends, in the column order of its display matrix; with realism, the body rates
    the fcu receives (noisy) beside the true ones, and the wind (NED) last."""
    s = [Series(rn.euler_path(a, rn.TRUE), ("true",), "deg") for a in rn.EULER_AXES]
    s += [Series(rn.rate_path(a, rn.TRUE), ("true",), "deg/s, FRD") for a in rn.RATE_AXES]
    s += [Series(rn.joint_path(i, rn.TRUE), (f"q{i + 1} true",), "deg") for i in range(n_links)]
    s.append(Series(f"{rn.ROTORS_PLOT}/{rn.TRUE}", tuple(f"ω{k + 1} true" for k in range(4)), "rad/s", rn.TRUE,
                    rn.ROTOR_RGB))
    s.append(Series(f"{rn.TORQUES_PLOT}/{rn.TRUE}", tuple(f"τ{i + 1} delivered" for i in range(n_links)), "N·m",
                    rn.TRUE,
                    rn.AXIS_RGB[:n_links]))
    s += [Series(rn.delta_path(a, rn.TRUE), ("true Δ",), "N·m, FRD") for a in rn.MOMENT_AXES]
    s.append(Series(f"{rn.ALTITUDE_PLOT}/{rn.TRUE}", ("true",), "m"))
    if realism:
        s += [Series(rn.rate_path(a, rn.MEAS), ("gyro (fcu)",), "deg/s, FRD", rn.MEAS) for a in rn.RATE_AXES]
        s.append(Series(f"{rn.WIND_PLOT}/{rn.TRUE}", ("north", "east", "down"), "m/s, NED", rn.TRUE, rn.AXIS_RGB))
    return tuple(s)


def truth_display(model: Model, x: np.ndarray, delta_B: np.ndarray, wind_ned: np.ndarray | None = None,
                  rates_frd: np.ndarray | None = None) -> np.ndarray:
    """The truth logger's display matrix (rows, widths of `truth_series`) from state rows and Δ rows (body FLU);
    with realism, the received body rates (rad/s, FRD) and the wind (m/s, NED) too."""
    lay = Layout(model.n_links)
    eul = euler_rows(x[:, lay.quat])
    cols = [
        np.degrees(hil.euler_to_mav(eul)),   # roll, pitch, yaw (deg, aerospace)
        np.degrees(hil.vec_to_mav(x[:, lay.w_B])),   # p, q, r (deg/s, FRD)
        np.degrees(x[:, lay.q]),                           # joints (deg)
        x[:, lay.omega],                                   # rotor speeds (rad/s)
        x[:, lay.tau],                                     # delivered joint torques (N m)
        hil.vec_to_mav(delta_B),                       # true moment uncertainty (N m, FRD)
        x[:, lay.p_W][:, 2:3],                             # altitude (m, up)
    ]
    if wind_ned is not None and rates_frd is not None:
        cols += [np.degrees(rates_frd), wind_ned]          # received rates (deg/s, FRD), wind (m/s, NED)
    return np.concatenate(cols, axis=1)


def rotor_positions_B(model: Model) -> np.ndarray:
    """Rotor hub positions (m, body FLU), rotor i at row i-1: 1 front, 2 right, 3 back, 4 left.

    From the mixer (Eqs. 2.41-2.42): Mx = d b (w4^2 - w2^2) puts rotor 4 at +y (left), 2 at -y;
    My = d b (w3^2 - w1^2) puts rotor 1 at +x (front), 3 at -x.
    """
    d = model.d
    return np.array([[d, 0.0, 0.0], [0.0, -d, 0.0], [-d, 0.0, 0.0], [0.0, d, 0.0]])


def log_scene_static(rec: rr.RecordingStream, model: Model, ground_half_m: float = 40.0,
                     ground_step_m: float = 2.0) -> None:
    """World convention, ground grid, axes, and the vehicle's static parts (body box, booms, rotors), in NED/FRD."""
    rec.log(rn.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    rec.log(rn.CHASE, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    ticks = np.arange(-ground_half_m, ground_half_m + 1e-9, ground_step_m)
    lines = [[[t, -ground_half_m, 0.0], [t, ground_half_m, 0.0]] for t in ticks]
    lines += [[[-ground_half_m, t, 0.0], [ground_half_m, t, 0.0]] for t in ticks]
    rec.log(rn.GROUND, rr.LineStrips3D(lines, colors=[[150, 150, 150]], radii=[0.01]), static=True)
    rec.log(rn.AXES, rr.Arrows3D(vectors=[[2.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0]], colors=list(rn.AXIS_RGB),
                              labels=["N", "E", "D"]), static=True)
    rotors = hil.vec_to_mav(rotor_positions_B(model))
    rec.log(rn.BODY, rr.Boxes3D(half_sizes=[[0.12, 0.12, 0.04]], colors=[[90, 90, 100]], fill_mode="solid"),
            static=True)
    rec.log(rn.BOOMS, rr.LineStrips3D([[[0.0, 0.0, 0.0], list(r)] for r in rotors], colors=[[60, 60, 60]],
                                   radii=[0.012]), static=True)
    rec.log(rn.ROTORS, rr.Ellipsoids3D(centers=rotors, half_sizes=[[0.12, 0.12, 0.008]] * 4,
                                    colors=list(rn.ROTOR_RGB), fill_mode="solid",
                                    labels=[str(k + 1) for k in range(4)]), static=True)


class TruthLogger(Batched):
    """The plant's truth at full rate (one row per control step) and the 3D vehicle at `scene_hz` of sim time.

    Call `log_step` once per step with the state x_k at t_k; nothing is computed until the batch is flushed.
    realism: plant realism is on: each step also gives the wind over it and the body rates the fcu received,
    logged beside the truth (`MEAS` leaf on the rate panels, the wind panel, an arrow at the vehicle).
    """

    def __init__(self, rec: rr.RecordingStream, model: Model, capacity: int = FILE_BATCH, flush_s: float | None = None,
                 scene_hz: float = 25.0, clock: Callable[[], float] = time.monotonic,
                 flush_sim_s: float | None = None, realism: bool = False) -> None:
        super().__init__(rec, flush_s, clock, flush_sim_s)
        self.model = model
        self.lay = Layout(model.n_links)
        self.nx = self.lay.size
        self.realism = realism
        self.series = truth_series(model.n_links, realism)
        self.buf = RowBuffer(self.nx + 10, capacity)      # x, delta_B (3), payload held, wind NED (3), rates FRD (3)
        self.scene_period_us = int(round(1e6 / scene_hz))
        self._next_scene_us = 0
        self._held: bool | None = None
        self._row = np.zeros(self.nx + 10)
        log_styles(rec, self.series)
        log_scene_static(rec, model)
        if realism:
            rec.log(rn.WIND_ARROW, rr.Arrows3D.from_fields(colors=[[0, 165, 150]], radii=[0.03], labels=["wind"]),
                    static=True)

    def log_step(self, t_us: int, x: np.ndarray, delta_B: np.ndarray | None = None,
                 payload_held: bool = False, wind_ned: np.ndarray | None = None,
                 rates_frd: np.ndarray | None = None) -> None:
        """One control step: state x (plant layout, thesis frames) at t_us; Δ (N m, body FLU) if any; with realism,
        the wind over the step (m/s, NED) and the body rates the fcu received for it (rad/s, FRD)."""
        if self.closed:
            return
        r = self._row
        r[:self.nx] = x
        if delta_B is None:
            r[self.nx:self.nx + 3] = 0.0
        else:
            r[self.nx:self.nx + 3] = delta_B
        r[self.nx + 3] = 1.0 if payload_held else 0.0
        if self.realism:
            r[self.nx + 4:self.nx + 7] = 0.0 if wind_ned is None else wind_ned
            r[self.nx + 7:self.nx + 10] = 0.0 if rates_frd is None else rates_frd
        self.buf.append(t_us, r)
        self._maybe_flush(self.buf.full, t_us)

    def _send(self) -> None:
        t_us, rows = self.buf.take()
        if t_us.size == 0:
            return
        x = rows[:, :self.nx]
        nx = self.nx
        wind = rows[:, nx + 4:nx + 7] if self.realism else None
        rates = rows[:, nx + 7:nx + 10] if self.realism else None
        send_series(self.rec, self.series, t_us, truth_display(self.model, x, rows[:, nx:nx + 3], wind, rates))
        self._send_scene(t_us, x, rows[:, nx + 3] > 0.5, wind)
        self.rows_sent += t_us.size

    def _send_scene(self, t_us: np.ndarray, x: np.ndarray, held: np.ndarray, wind: np.ndarray | None = None) -> None:
        pick = []
        for k in range(t_us.size):
            if t_us[k] >= self._next_scene_us:
                pick.append(k)
                self._next_scene_us = (int(t_us[k]) // self.scene_period_us + 1) * self.scene_period_us
        if not pick:
            return
        lay = self.lay
        ks = np.array(pick)
        ts = t_us[ks]
        pos = hil.vec_to_mav(x[ks][:, lay.p_W])                      # NED
        quat = hil.quat_to_mav(x[ks][:, lay.quat])                    # [w,x,y,z] FRD -> NED
        idx = [rrstream.sim_time(ts)]
        self.rec.send_columns(rn.VEHICLE, indexes=idx,
                              columns=rr.Transform3D.columns(translation=pos, quaternion=quat[:, [1, 2, 3, 0]]))
        self.rec.send_columns(rn.CHASE, indexes=idx, columns=rr.Transform3D.columns(translation=pos))
        if wind is not None:                        # 1 m above the vehicle, world NED axes, 1 m per m/s
            self.rec.send_columns(rn.WIND_ARROW, indexes=idx, columns=rr.Arrows3D.columns(
                vectors=wind[ks], origins=np.tile([0.0, 0.0, -1.0], (ks.size, 1))))
        self.rec.send_columns(rn.TRAIL, indexes=idx, columns=rr.Points3D.columns(positions=pos))
        pts = arm_points_rows(self.model, x[ks][:, lay.q])                               # body FLU
        arms = hil.vec_to_mav(pts.reshape(-1, 3)).reshape(pts.shape)                 # body FRD
        self.rec.send_columns(rn.ARM, indexes=idx, columns=rr.LineStrips3D.columns(strips=arms))
        for j, k in enumerate(ks):
            h = bool(held[k])
            if h or h != self._held:
                rrstream.set_sim_time(self.rec, int(ts[j]))
                self.rec.log(rn.PAYLOAD, rr.Points3D([arms[j][-1]], radii=[0.06], colors=[[220, 40, 40]]) if h
                             else rr.Clear(recursive=False))
            self._held = h


