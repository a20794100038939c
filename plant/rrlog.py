"""Rerun logging of a run: entity paths, batched full-rate series on the `sim_time` timeline, the 3D vehicle.

Three loggers share one recording (one recording id per run, one timeline `sim_time` = time_usec):

| logger | who calls it | what it logs | leaf |
|---|---|---|---|
| `TruthLogger` | the plant process, the in-process path | the true state, Δ, the 3D scene | `true` |
| `ControlLogger` | the fcu process, the in-process path | commands, NN estimate, σ1, σ2, compute load | `cmd`, `nn` |
| `TelemetryLogger` | `gcs watch --rerun` | the fcu's MAVLink streams as a ground tool hears them | `mav` |

So `/plots/euler/roll/true`, `/plots/euler/roll/cmd` and `/plots/euler/roll/mav` sit in one panel: what the
vehicle does, what the controller asked for, what the ground saw.

Everything a person reads is in the MAVLink/aerospace convention (roll right-wing-down +, pitch nose-up +, yaw
clockwise from above +; body FRD, world NED), angles in degrees; the conversions are `plant.hil`'s. The 3D view
is world NED (x north, y east, z down; rerun's view coordinates RIGHT_HAND_Z_DOWN), the vehicle's frame FRD.

Cost and memory: a step is one row copied into a preallocated buffer (a few µs); frames, units and Euler angles
are computed per batch and sent with `send_columns` (one chunk per entity per batch), then the stream is flushed,
so neither our buffers nor the SDK's queue grow. A batch is sent when its buffer is full (FILE_BATCH rows to a
file, LIVE_BATCH with a viewer), when its oldest row is FLUSH_S of wall time old (so a viewer moves) or
FLUSH_SIM_S of simulated time old (at --speed max), on `close()`, at exit and on SIGTERM/SIGINT
(`close_on_exit`), so a stopped process leaves a complete file up to its last step, and a kill -9 loses at most
the last FLUSH_S of wall time or FLUSH_SIM_S of sim time, whichever is less (`rr.flush` waits until the batch
is written to the file descriptor, so it survives the process: the kernel has it).
The file sink keeps about 2 kB per chunk in memory for the RRD footer (~25 MB per hour of sim time for truth +
control); `footer=False` makes memory flat (`rerun rrd merge` adds the footer afterwards, as `gcs` does).
"""

from __future__ import annotations

import atexit
import math
import os
import signal
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import FrameType

import numpy as np
import rerun as rr

from plant import hil
from plant.dynamics import arm_points_rows
from plant.frames import euler_from_quat
from plant.model import Model
from plant.state import Layout

APP_ID = "quadarm"
TIMELINE = "sim_time"                      # duration timeline, = time_usec (exact: logged as timedelta64[us])
RECORDING_ID_ENV = "QUADARM_RECORDING_ID"  # how a parent passes the run's recording id to its children

# --- entity paths ---------------------------------------------------------------------------------------------
WORLD = "/world"                     # NED, static ViewCoordinates RIGHT_HAND_Z_DOWN
GROUND = "/world/ground"             # grid at z = 0 (static)
AXES = "/world/axes"                 # N, E, D arrows at home (static)
TRAIL = "/world/trail"               # one point per scene frame; the blueprint shows the last TRAIL_S seconds
VEHICLE = "/world/vehicle"           # Transform3D: FRD body -> NED world
CHASE = "/world/chase"               # Transform3D: the vehicle's position only (the 3D view's origin follows it)
BODY = "/world/vehicle/body"         # box (static, in FRD)
BOOMS = "/world/vehicle/booms"       # centre -> rotors (static)
ROTORS = "/world/vehicle/rotors"     # four discs at +-d on the body axes (static)
ARM = "/world/vehicle/arm"           # line strip: joint 1 ... end effector (FRD)
PAYLOAD = "/world/vehicle/payload"   # a point at the end effector while held
PLOTS = "/plots"
EULER_AXES = ("roll", "pitch", "yaw")
RATE_AXES = ("p", "q", "r")
MOMENT_AXES = ("x", "y", "z")
LOG = "/log"                         # text events (STATUSTEXT)
TRUE, CMD, MAV, NN = "true", "cmd", "mav", "nn"
TRAIL_S = 20.0                       # s of path shown behind the vehicle
FILE_BATCH = 4000                    # rows per batch writing to a file only (10 s of sim time at 400 Hz) ...
LIVE_BATCH = 400                     # ... and with a live viewer; but a batch is sent once its oldest row is
FLUSH_S = 0.5                        # ... this old in wall s (a viewer moves; a kill -9 loses less), or
FLUSH_SIM_S = 8.0                    # ... this old in sim s (at --speed max, where 0.5 s wall is ~10 s sim)
TELEMETRY_FLUSH_SIM_S = 0.5          # the same for `gcs`' telemetry logger (a few rows: cheap to send often)
FLUSH_TIMEOUT_S = 1.0                # the longest a batch waits for the sinks (wall s)
FLUSH_WAIT_EVERY = 8                 # an age-triggered batch waits for the sinks only every this many batches


def euler_path(axis: str, leaf: str) -> str:
    return f"{PLOTS}/euler/{axis}/{leaf}"


def rate_path(axis: str, leaf: str) -> str:
    return f"{PLOTS}/rates/{axis}/{leaf}"


def joint_path(i: int, leaf: str) -> str:
    return f"{PLOTS}/joints/q{i + 1}/{leaf}"


def delta_path(axis: str, leaf: str) -> str:
    return f"{PLOTS}/delta/{axis}/{leaf}"


ROTORS_PLOT = f"{PLOTS}/rotors"
TORQUES_PLOT = f"{PLOTS}/torques"
SIGMA1_PLOT = f"{PLOTS}/sigma1"
SIGMA2_PLOT = f"{PLOTS}/sigma2"
LOAD_PLOT = f"{PLOTS}/load"
ALTITUDE_PLOT = f"{PLOTS}/altitude"

# colours: one per axis / rotor; truth drawn wide, commands and telemetry thin
AXIS_RGB = ((230, 60, 60), (60, 170, 60), (60, 100, 230))
ROTOR_RGB = ((230, 60, 60), (60, 170, 60), (60, 100, 230), (200, 150, 30))
LEAF_RGB = {TRUE: (40, 110, 220), CMD: (240, 140, 20), MAV: (120, 120, 120), NN: (200, 40, 160)}
LEAF_WIDTH = {TRUE: 2.0, CMD: 1.5, MAV: 1.0, NN: 1.5}


# --- recording and sinks -------------------------------------------------------------------------------------

def new_recording_id() -> str:
    """A fresh recording id for one run (every process of the run logs under it)."""
    return f"quadarm-{uuid.uuid4().hex[:12]}"


def recording_id_from_env(default: str | None = None) -> str:
    """The run's recording id: $QUADARM_RECORDING_ID, else `default`, else a new one."""
    return os.environ.get(RECORDING_ID_ENV) or default or new_recording_id()


def open_stream(recording_id: str, rrd: str | os.PathLike | None = None, connect: str | None = None,
                blueprint: object | None = None, footer: bool = True) -> rr.RecordingStream | None:
    """A recording stream with a file sink (`rrd`) and/or a gRPC sink (`connect` URL); None when neither.

    `blueprint` (a rerun.blueprint.Blueprint, built by `gcs.viewer`) is sent as the default blueprint.
    footer=False: no RRD footer (manifest). The file sink otherwise keeps ~220 bytes per chunk in memory for the
    footer until the end; without it memory is flat for any length of run, the file still streams and opens in
    the viewer, and `rerun rrd merge` (what `gcs` does with the parts of a run) writes a file with a footer.
    """
    sinks: list[object] = []
    if rrd is not None:
        sinks.append(rr.FileSink(str(rrd), write_footer=footer))
    if connect is not None:
        sinks.append(rr.GrpcSink(connect))
    if not sinks:
        return None
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
    rec.set_sinks(*sinks, default_blueprint=blueprint)
    return rec


def sim_time(t_us: np.ndarray) -> rr.TimeColumn:
    """The `sim_time` index column of integer µs times (exact: stored as duration ns)."""
    return rr.TimeColumn(TIMELINE, duration=np.asarray(t_us, dtype=np.int64).astype("timedelta64[us]"))


def set_sim_time(rec: rr.RecordingStream, t_us: int) -> None:
    """Set the stream's `sim_time` for the next `log` calls."""
    rec.set_time(TIMELINE, duration=np.timedelta64(int(t_us), "us"))


# --- series: a named group of scalars on one entity ------------------------------------------------------------

@dataclass(frozen=True)
class Series:
    """One entity of scalars: its path, the names of its lines (their count is its width), the unit.

    The unit is in the panel's title (gcs.viewer), so the legend names stay short.
    """

    path: str
    names: tuple[str, ...]
    unit: str
    leaf: str = TRUE
    colors: tuple[tuple[int, int, int], ...] | None = None

    @property
    def width(self) -> int:
        return len(self.names)

    def style(self) -> rr.SeriesLines:
        cols = self.colors or (LEAF_RGB[self.leaf],) * self.width
        return rr.SeriesLines(names=list(self.names), colors=list(cols),
                              widths=[LEAF_WIDTH[self.leaf]] * self.width)


def send_series(rec: rr.RecordingStream, series: Sequence[Series], t_us: np.ndarray, values: np.ndarray) -> None:
    """One `send_columns` per series: `values` (rows, sum of widths) in the order of `series`."""
    if len(t_us) == 0:
        return
    idx = [sim_time(t_us)]
    c = 0
    for s in series:
        rec.send_columns(s.path, indexes=idx, columns=rr.Scalars.columns(scalars=values[:, c:c + s.width]))
        c += s.width


def log_styles(rec: rr.RecordingStream, series: Sequence[Series]) -> None:
    """The static line names, colours and widths of each series."""
    for s in series:
        rec.log(s.path, s.style(), static=True)


class RowBuffer:
    """A bounded buffer of (time_us, row) for a batch; `full` when capacity rows are in."""

    def __init__(self, width: int, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1 row, got {capacity}")
        self.t_us = np.zeros(capacity, dtype=np.int64)
        self.rows = np.zeros((capacity, width))
        self.n = 0

    @property
    def full(self) -> bool:
        return self.n >= self.t_us.size

    def append(self, t_us: int, row: np.ndarray) -> None:
        self.t_us[self.n] = t_us
        self.rows[self.n] = row
        self.n += 1

    def take(self) -> tuple[np.ndarray, np.ndarray]:
        """The buffered rows (copies) and an empty buffer."""
        n, self.n = self.n, 0
        return self.t_us[:n].copy(), self.rows[:n].copy()


class _SignalGuard:
    """Defers the exit a signal asks for until no batch is half sent (a batch is taken out of its buffer first)."""

    def __init__(self) -> None:
        self.busy = 0
        self.pending: BaseException | None = None

    def raise_pending(self) -> None:
        if self.busy == 0 and self.pending is not None:
            exc, self.pending = self.pending, None
            raise exc

    def handler(self, signum: int, frame: FrameType | None) -> None:
        exc: BaseException = KeyboardInterrupt() if signum == signal.SIGINT else SystemExit(128 + signum)
        if self.busy:
            self.pending = exc
        else:
            raise exc


_guard = _SignalGuard()


class _Batched:
    """Flush policy shared by the loggers: on a full buffer, when the batch's oldest row is flush_s of wall time
    or flush_sim_s of simulated time old (None: no such bound), on close."""

    def __init__(self, rec: rr.RecordingStream, flush_s: float | None, clock: Callable[[], float],
                 flush_sim_s: float | None = None) -> None:
        self.rec = rec
        self.flush_s = flush_s
        self.flush_sim_us = None if flush_sim_s is None else int(round(flush_sim_s * 1e6))
        self._clock = clock
        self._oldest_wall: float | None = None      # wall time / sim time of the batch's first row (None: empty)
        self._oldest_us = 0
        self.closed = False
        self.rows_sent = 0
        self._unwaited = 0

    def _maybe_flush(self, full: bool, t_us: int) -> None:
        """After a row at sim time t_us went in: send the batch if full or its oldest row is too old."""
        if self._oldest_wall is None:
            self._oldest_wall, self._oldest_us = self._clock(), t_us
        if (full or (self.flush_sim_us is not None and t_us - self._oldest_us >= self.flush_sim_us)
                or (self.flush_s is not None and self._clock() - self._oldest_wall >= self.flush_s)):
            self.flush(wait=full)

    def flush(self, wait: bool = True) -> None:
        """Send the buffered rows now. A SIGTERM/SIGINT arriving meanwhile takes effect once the batch is out.

        wait: block until the sinks have written the batch (to the file descriptor, for a file). An age-triggered
        batch only starts the flush (the writer thread has it on disk within ms), and every FLUSH_WAIT_EVERY-th
        one waits, so the SDK's queue stays bounded without the lockstep loop waiting on every small batch.
        """
        self._oldest_wall = None
        self._unwaited = 0 if wait or self._unwaited + 1 >= FLUSH_WAIT_EVERY else self._unwaited + 1
        _guard.busy += 1
        try:
            self._send()
            # waiting bounds the SDK's queue: memory stays flat at any speed
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S if self._unwaited == 0 else 0.0)
        finally:
            _guard.busy -= 1
            _guard.raise_pending()

    def _send(self) -> None:  # pragma: no cover - every logger overrides it
        raise NotImplementedError

    def close(self) -> None:
        """Send what is buffered; further steps are ignored."""
        if not self.closed:
            self.flush()
            self.closed = True


# --- the true state and the 3D vehicle ---------------------------------------------------------------------------

def truth_series(n_links: int = 2) -> tuple[Series, ...]:
    """The series the truth logger sends, in the column order of its display matrix."""
    s = [Series(euler_path(a, TRUE), ("true",), "deg") for a in EULER_AXES]
    s += [Series(rate_path(a, TRUE), ("true",), "deg/s, FRD") for a in RATE_AXES]
    s += [Series(joint_path(i, TRUE), (f"q{i + 1} true",), "deg") for i in range(n_links)]
    s.append(Series(f"{ROTORS_PLOT}/{TRUE}", tuple(f"ω{k + 1} true" for k in range(4)), "rad/s", TRUE, ROTOR_RGB))
    s.append(Series(f"{TORQUES_PLOT}/{TRUE}", tuple(f"τ{i + 1} delivered" for i in range(n_links)), "N·m", TRUE,
                    AXIS_RGB[:n_links]))
    s += [Series(delta_path(a, TRUE), ("true Δ",), "N·m, FRD") for a in MOMENT_AXES]
    s.append(Series(f"{ALTITUDE_PLOT}/{TRUE}", ("true",), "m"))
    return tuple(s)


def euler_rows(quat: np.ndarray) -> np.ndarray:
    """3-2-1 Euler angles (rows, 3) of unit quaternions (rows, 4) [w, x, y, z]: `plant.frames.euler_from_quat`
    on every row at once (a batch of 2000 rows costs ~0.2 ms instead of ~6 ms row by row)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([phi, theta, psi], axis=1)


def truth_display(model: Model, x: np.ndarray, delta_B: np.ndarray) -> np.ndarray:
    """The truth logger's display matrix (rows, widths of `truth_series`) from state rows and Δ rows (body FLU)."""
    lay = Layout(model.n_links)
    eul = euler_rows(x[:, lay.quat])
    cols = [
        np.degrees(hil.euler_to_mav(eul.T)).T,             # roll, pitch, yaw (deg, aerospace)
        np.degrees(hil.vec_to_mav(x[:, lay.w_B].T)).T,     # p, q, r (deg/s, FRD)
        np.degrees(x[:, lay.q]),                           # joints (deg)
        x[:, lay.omega],                                   # rotor speeds (rad/s)
        x[:, lay.tau],                                     # delivered joint torques (N m)
        hil.vec_to_mav(delta_B.T).T,                       # true moment uncertainty (N m, FRD)
        x[:, lay.p_W][:, 2:3],                             # altitude (m, up)
    ]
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
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    rec.log(CHASE, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    ticks = np.arange(-ground_half_m, ground_half_m + 1e-9, ground_step_m)
    lines = [[[t, -ground_half_m, 0.0], [t, ground_half_m, 0.0]] for t in ticks]
    lines += [[[-ground_half_m, t, 0.0], [ground_half_m, t, 0.0]] for t in ticks]
    rec.log(GROUND, rr.LineStrips3D(lines, colors=[[150, 150, 150]], radii=[0.01]), static=True)
    rec.log(AXES, rr.Arrows3D(vectors=[[2.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0]], colors=list(AXIS_RGB),
                              labels=["N", "E", "D"]), static=True)
    rotors = hil.vec_to_mav(rotor_positions_B(model).T).T
    rec.log(BODY, rr.Boxes3D(half_sizes=[[0.12, 0.12, 0.04]], colors=[[90, 90, 100]], fill_mode="solid"),
            static=True)
    rec.log(BOOMS, rr.LineStrips3D([[[0.0, 0.0, 0.0], list(r)] for r in rotors], colors=[[60, 60, 60]],
                                   radii=[0.012]), static=True)
    rec.log(ROTORS, rr.Ellipsoids3D(centers=rotors, half_sizes=[[0.12, 0.12, 0.008]] * 4,
                                    colors=list(ROTOR_RGB), fill_mode="solid",
                                    labels=[str(k + 1) for k in range(4)]), static=True)


class TruthLogger(_Batched):
    """The plant's truth at full rate (one row per control step) and the 3D vehicle at `scene_hz` of sim time.

    Call `log_step` once per step with the state x_k at t_k; nothing is computed until the batch is flushed.
    """

    def __init__(self, rec: rr.RecordingStream, model: Model, capacity: int = FILE_BATCH, flush_s: float | None = None,
                 scene_hz: float = 25.0, clock: Callable[[], float] = time.monotonic,
                 flush_sim_s: float | None = None) -> None:
        super().__init__(rec, flush_s, clock, flush_sim_s)
        self.model = model
        self.lay = Layout(model.n_links)
        self.nx = self.lay.size
        self.series = truth_series(model.n_links)
        self.buf = RowBuffer(self.nx + 4, capacity)       # x, delta_B (3), payload held
        self.scene_period_us = int(round(1e6 / scene_hz))
        self._next_scene_us = 0
        self._held: bool | None = None
        self._row = np.zeros(self.nx + 4)
        log_styles(rec, self.series)
        log_scene_static(rec, model)

    def log_step(self, t_us: int, x: np.ndarray, delta_B: np.ndarray | None = None,
                 payload_held: bool = False) -> None:
        """One control step: state x (plant layout, thesis frames) at t_us; Δ (N m, body FLU) if any."""
        if self.closed:
            return
        r = self._row
        r[:self.nx] = x
        if delta_B is None:
            r[self.nx:self.nx + 3] = 0.0
        else:
            r[self.nx:self.nx + 3] = delta_B
        r[self.nx + 3] = 1.0 if payload_held else 0.0
        self.buf.append(t_us, r)
        self._maybe_flush(self.buf.full, t_us)

    def _send(self) -> None:
        t_us, rows = self.buf.take()
        if t_us.size == 0:
            return
        x = rows[:, :self.nx]
        send_series(self.rec, self.series, t_us, truth_display(self.model, x, rows[:, self.nx:self.nx + 3]))
        self._send_scene(t_us, x, rows[:, self.nx + 3] > 0.5)
        self.rows_sent += t_us.size

    def _send_scene(self, t_us: np.ndarray, x: np.ndarray, held: np.ndarray) -> None:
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
        pos = hil.vec_to_mav(x[ks][:, lay.p_W].T).T                      # NED
        quat = hil.quat_to_mav(x[ks][:, lay.quat].T).T                    # [w,x,y,z] FRD -> NED
        idx = [sim_time(ts)]
        self.rec.send_columns(VEHICLE, indexes=idx,
                              columns=rr.Transform3D.columns(translation=pos, quaternion=quat[:, [1, 2, 3, 0]]))
        self.rec.send_columns(CHASE, indexes=idx, columns=rr.Transform3D.columns(translation=pos))
        self.rec.send_columns(TRAIL, indexes=idx, columns=rr.Points3D.columns(positions=pos))
        arms = arm_points_rows(self.model, x[ks][:, lay.q]) * np.array([1.0, -1.0, -1.0])   # body FRD
        self.rec.send_columns(ARM, indexes=idx, columns=rr.LineStrips3D.columns(strips=arms))
        for j, k in enumerate(ks):
            h = bool(held[k])
            if h or h != self._held:
                set_sim_time(self.rec, int(ts[j]))
                self.rec.log(PAYLOAD, rr.Points3D([arms[j][-1]], radii=[0.06], colors=[[220, 40, 40]]) if h
                             else rr.Clear(recursive=False))
            self._held = h


# --- what the controller computes ------------------------------------------------------------------------------

def control_series(n_links: int = 2) -> tuple[Series, ...]:
    """The series the control logger sends, in the column order of its display matrix."""
    s = [Series(euler_path(a, CMD), ("cmd (filtered)",), "deg", CMD) for a in EULER_AXES]
    s += [Series(rate_path(a, CMD), ("cmd Ωc",), "deg/s, FRD", CMD) for a in RATE_AXES]
    s += [Series(joint_path(i, CMD), (f"q{i + 1} cmd",), "deg", CMD) for i in range(n_links)]
    s.append(Series(f"{ROTORS_PLOT}/{CMD}", tuple(f"ω{k + 1} cmd" for k in range(4)), "rad/s", CMD, ROTOR_RGB))
    s.append(Series(f"{TORQUES_PLOT}/{CMD}", tuple(f"τ{i + 1} cmd" for i in range(n_links)), "N·m", CMD,
                    AXIS_RGB[:n_links]))
    s += [Series(delta_path(a, NN), ("NN estimate",), "N·m, FRD", NN) for a in MOMENT_AXES]
    s.append(Series(f"{SIGMA1_PLOT}/{CMD}", EULER_AXES, "deg", CMD, AXIS_RGB))
    s.append(Series(f"{SIGMA2_PLOT}/{CMD}", RATE_AXES, "deg/s, FRD", CMD, AXIS_RGB))
    s.append(Series(f"{LOAD_PLOT}/{CMD}", ("control step",), "% of 2.5 ms", CMD))
    return tuple(s)


class ControlLogger(_Batched):
    """The controller's side of each step at full rate: commands, NN estimate, σ1, σ2 and compute load.

    Inputs are in the thesis' frames and SI units (as the control core has them); conversion to the aerospace
    convention and degrees happens per batch.
    """

    def __init__(self, rec: rr.RecordingStream, n_links: int = 2, capacity: int = FILE_BATCH,
                 flush_s: float | None = None,
                 clock: Callable[[], float] = time.monotonic, flush_sim_s: float | None = None) -> None:
        super().__init__(rec, flush_s, clock, flush_sim_s)
        self.n = n_links
        self.series = control_series(n_links)
        self.width = 3 + 3 + n_links + 4 + n_links + 3 + 3 + 3 + 1
        self.buf = RowBuffer(self.width, capacity)
        self._row = np.zeros(self.width)
        log_styles(rec, self.series)

    def log_step(self, t_us: int, euler_c: np.ndarray, Omega_c: np.ndarray, q_c: np.ndarray, tau_c: np.ndarray,
                 omega_c: np.ndarray, nn_B: np.ndarray, sigma1: np.ndarray, sigma2: np.ndarray,
                 load: float) -> None:
        """One control step at t_us.

        euler_c: Euler command (rad, thesis frame); Omega_c: body-rate command (rad/s, body FLU); q_c (rad);
        tau_c: joint torque commands (N m); omega_c: rotor speed commands (rad/s); nn_B: the NN's estimate of
        Δ (N m, body FLU); sigma1 (rad, Euler), sigma2 (rad/s, body); load: compute time / 2.5 ms (fraction).
        """
        if self.closed:
            return
        n, r = self.n, self._row
        r[0:3] = euler_c
        r[3:6] = Omega_c
        r[6:6 + n] = q_c
        r[6 + n:10 + n] = omega_c
        r[10 + n:10 + 2 * n] = tau_c
        a = 10 + 2 * n
        r[a:a + 3] = nn_B
        r[a + 3:a + 6] = sigma1
        r[a + 6:a + 9] = sigma2
        r[a + 9] = load
        self.buf.append(t_us, r)
        self._maybe_flush(self.buf.full, t_us)

    def _send(self) -> None:
        t_us, r = self.buf.take()
        if t_us.size == 0:
            return
        n = self.n
        a = 10 + 2 * n
        disp = np.concatenate([
            np.degrees(hil.euler_to_mav(r[:, 0:3].T)).T,
            np.degrees(hil.vec_to_mav(r[:, 3:6].T)).T,
            np.degrees(r[:, 6:6 + n]),
            r[:, 6 + n:10 + n],
            r[:, 10 + n:10 + 2 * n],
            hil.vec_to_mav(r[:, a:a + 3].T).T,
            np.degrees(hil.euler_to_mav(r[:, a + 3:a + 6].T)).T,   # sigma1 has the Euler angles' signs
            np.degrees(hil.vec_to_mav(r[:, a + 6:a + 9].T)).T,     # sigma2 the body rates'
            100.0 * r[:, a + 9:a + 10],
        ], axis=1)
        send_series(self.rec, self.series, t_us, disp)
        self.rows_sent += t_us.size


# --- the fcu's MAVLink telemetry as a ground tool hears it ---------------------------------------------------------

NVF_JOINTS = {"Q1": (0, MAV), "Q2": (1, MAV), "Q1_C": (0, CMD), "Q2_C": (1, CMD)}
NVF_NN = {"NN_DX": "x", "NN_DY": "y", "NN_DZ": "z"}


def telemetry_series(n_links: int = 2) -> dict[str, tuple[Series, ...]]:
    """Per message kind, the series `TelemetryLogger` fills (all leaves `mav`)."""
    out: dict[str, tuple[Series, ...]] = {
        "ATTITUDE": tuple([Series(euler_path(a, MAV), ("telemetry",), "deg", MAV) for a in EULER_AXES]
                          + [Series(rate_path(a, MAV), ("telemetry",), "deg/s, FRD", MAV) for a in RATE_AXES]),
        "ATTITUDE_TARGET": tuple(Series(euler_path(a, "mav_target"), ("target (telemetry)",), "deg", MAV)
                                 for a in EULER_AXES),
        "ACTUATOR_OUTPUT_STATUS": (
            Series(f"{ROTORS_PLOT}/{MAV}", tuple(f"ω{k + 1} telemetry" for k in range(4)), "rad/s", MAV),
            Series(f"{TORQUES_PLOT}/{MAV}", tuple(f"τ{i + 1} telemetry" for i in range(n_links)), "N·m", MAV)),
        "SYS_STATUS": (Series(f"{LOAD_PLOT}/{MAV}", ("load (SYS_STATUS)",), "%", MAV),),
        "GLOBAL_POSITION_INT": (Series(f"{ALTITUDE_PLOT}/{MAV}", ("relative alt (telemetry)",), "m", MAV),),
    }
    for name, (i, leaf) in NVF_JOINTS.items():
        out[name] = (Series(joint_path(i, f"mav_{leaf}"), (f"{name} telemetry",), "deg", MAV),)
    for name, a in NVF_NN.items():
        out[name] = (Series(delta_path(a, "mav_nn"), ("NN (telemetry)",), "N·m, FRD", MAV),)
    return out


def telemetry_row(msg: object) -> tuple[str, int, np.ndarray] | None:
    """(kind, time_us, display row) of one fcu telemetry message, or None for a message not plotted.

    Pure: MAVLink messages are already in the aerospace convention; only units change (rad -> deg).
    """
    kind = msg.get_type()
    if kind == "ATTITUDE":
        v = [msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed]
        return kind, msg.time_boot_ms * 1000, np.degrees(np.array(v, dtype=float))
    if kind == "ATTITUDE_TARGET":
        if msg.type_mask & 128:          # attitude ignored: nothing to plot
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


class TelemetryLogger(_Batched):
    """`gcs watch --rerun`: the fcu's streams on `sim_time` (from time_boot_ms / time_usec), batched per kind."""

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

    def log_message(self, msg: object) -> None:
        """One received message; kinds that are not plotted are ignored (STATUSTEXT goes to the text log)."""
        if self.closed:
            return
        kind = msg.get_type()
        if kind == "SYS_STATUS":
            self._append("SYS_STATUS", self.last_t_us, np.array([msg.load / 10.0]))
            return
        if kind == "STATUSTEXT":
            set_sim_time(self.rec, self.last_t_us)
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            self.rec.log(LOG, rr.TextLog(text.rstrip("\x00"), level=_severity(msg.severity)))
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


# --- the run's recorder: stream + loggers, closed once on every way out ----------------------------------------------

class Recorder:
    """A recording stream and the loggers writing to it; `close()` flushes them all and ends the stream.

    live: a viewer is listening (a gRPC sink), so batches are at most LIVE_BATCH rows; otherwise (a file) at most
    FILE_BATCH. Either way a batch is sent once its oldest row is FLUSH_S of wall time or FLUSH_SIM_S of sim time
    old (TELEMETRY_FLUSH_SIM_S for telemetry), so what a kill -9 loses is bounded. Keyword arguments of the
    logger factories override these.
    """

    def __init__(self, rec: rr.RecordingStream, live: bool = False) -> None:
        self.rec = rec
        self.live = live
        self.loggers: list[_Batched] = []
        self.closed = False

    def _policy(self, kw: dict, capacity: int, flush_sim_s: float = FLUSH_SIM_S) -> dict:
        d = {"capacity": LIVE_BATCH if self.live else capacity, "flush_s": FLUSH_S, "flush_sim_s": flush_sim_s}
        return {**d, **kw}

    def add(self, logger: _Batched) -> _Batched:
        self.loggers.append(logger)
        return logger

    def truth(self, model: Model, **kw: object) -> TruthLogger:
        return self.add(TruthLogger(self.rec, model, **self._policy(kw, FILE_BATCH)))  # type: ignore[return-value]

    def control(self, n_links: int = 2, **kw: object) -> ControlLogger:
        return self.add(ControlLogger(self.rec, n_links, **self._policy(kw, FILE_BATCH)))  # type: ignore[return-value]

    def telemetry(self, n_links: int = 2, **kw: object) -> TelemetryLogger:
        return self.add(TelemetryLogger(self.rec, n_links, **self._policy(kw, 200, TELEMETRY_FLUSH_SIM_S)))  # type: ignore[return-value]

    def close(self) -> None:
        """Flush every logger, then disconnect the stream (on a file sink this writes the RRD footer). Idempotent."""
        if self.closed:
            return
        self.closed = True
        for lg in self.loggers:
            lg.close()
        self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        self.rec.disconnect()


def open_recorder(recording_id: str | None = None, rrd: str | os.PathLike | None = None,
                  connect: str | None = None, blueprint: object | None = None,
                  on_exit: bool = True, footer: bool = True) -> Recorder | None:
    """The one-line entry point for a process: a Recorder on the chosen sinks (None when no sink is chosen).

    recording_id: the run's id (default: $QUADARM_RECORDING_ID or a new one). With on_exit, `close_on_exit`
    makes sure the file is complete after a normal exit, Ctrl-C or SIGTERM.
    """
    rec = open_stream(recording_id_from_env(recording_id), rrd, connect, blueprint, footer)
    if rec is None:
        return None
    r = Recorder(rec, live=connect is not None)
    if on_exit:
        close_on_exit(r.close)
    return r


def close_on_exit(close: Callable[[], None]) -> None:
    """Run `close` at interpreter exit, and make SIGTERM and SIGINT exit through it.

    SIGTERM's default kills the process without atexit, so when no handler is installed we install one that
    raises SystemExit(143) (SIGINT: KeyboardInterrupt, as Python's default), deferred while a batch is being sent.
    A shell that installed its own handler (a stop flag) keeps it and closes the recorder on its way out (or
    atexit does).
    """
    atexit.register(close)
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _guard.handler)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _guard.handler)


# --- the process shells' flags ----------------------------------------------------------------------------------

def add_flags(parser: object) -> None:
    """`--rrd FILE`, `--rrd-no-footer`, `--connect URL`, `--recording-id ID` on a process's argparse parser."""
    g = parser.add_argument_group("rerun recording")
    g.add_argument("--rrd", metavar="FILE", default=None, help="log the full-rate data to this rerun recording")
    g.add_argument("--rrd-no-footer", action="store_true",
                   help="write the recording without its footer (flat memory; `gcs` merges the parts)")
    g.add_argument("--connect", metavar="URL", default=None,
                   help="stream to a running rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy)")
    g.add_argument("--recording-id", default=None,
                   help=f"the run's recording id (default ${RECORDING_ID_ENV}, else a new one)")


def recorder_from_args(args: object) -> Recorder | None:
    """The process's recorder from `add_flags`' flags (None when neither --rrd nor --connect is given)."""
    return open_recorder(getattr(args, "recording_id", None), getattr(args, "rrd", None),
                         getattr(args, "connect", None), footer=not getattr(args, "rrd_no_footer", False))
