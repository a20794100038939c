"""Rerun logging of a run: entity paths, batched full-rate series on the `sim_time` timeline, the 3D vehicle.

Three loggers share one recording (one recording id per run, one timeline `sim_time` = time_usec):

| logger | who calls it | what it logs | leaf |
|---|---|---|---|
| `TruthLogger` | the plant process, the in-process path | the truth, Δ, the 3D scene (+ wind, gyro) | `true`, `gyro` |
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

The names are `plant.runtime.rrnames`', the stream and its sinks `plant.runtime.rrstream`'s.
"""

from __future__ import annotations

import argparse
import atexit
import os
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import FrameType
from typing import Any, TypeVar

import numpy as np
import rerun as rr

from plant.runtime.args import RECORDING_ID_ENV
from plant.runtime.rrnames import LEAF_RGB, LEAF_WIDTH, TRUE
from plant.runtime.rrstream import FLUSH_TIMEOUT_S, open_stream, recording_id_from_env, sim_time

FILE_BATCH = 4000                    # rows per batch writing to a file only (10 s of sim time at 400 Hz) ...
LIVE_BATCH = 400                     # ... and with a live viewer; but a batch is sent once its oldest row is
FLUSH_S = 0.5                        # ... this old in wall s (a viewer moves; a kill -9 loses less), or
FLUSH_SIM_S = 8.0                    # ... this old in sim s (at --speed max, where 0.5 s wall is ~10 s sim)
TELEMETRY_FLUSH_SIM_S = 0.5          # the same for `gcs`' telemetry logger (a few rows: cheap to send often)
FLUSH_WAIT_EVERY = 8                 # an age-triggered batch waits for the sinks only every this many batches

B = TypeVar("B", bound="Batched")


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


class Batched:
    """Flush policy shared by the loggers: on a full buffer, when the batch's oldest row is flush_s of wall time
    or flush_sim_s of simulated time old (None: no such bound), on close. A logger subclasses it, sets CAPACITY
    and FLUSH_SIM_S (its defaults under a `Recorder`) and implements `_send`."""

    CAPACITY = FILE_BATCH
    FLUSH_SIM_S = FLUSH_SIM_S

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
        self.loggers: list[Batched] = []
        self.closed = False

    def attach(self, cls: type[B], *args: Any, **kw: Any) -> B:
        """A logger of class cls on this recording, with this recorder's batching policy (its class's CAPACITY and
        FLUSH_SIM_S; LIVE_BATCH rows with a viewer) unless kw overrides it; closed with the recorder."""
        policy = {"capacity": LIVE_BATCH if self.live else cls.CAPACITY, "flush_s": FLUSH_S,
                  "flush_sim_s": cls.FLUSH_SIM_S}
        logger = cls(self.rec, *args, **{**policy, **kw})
        self.loggers.append(logger)
        return logger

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
                  connect: str | None = None, blueprint: Any = None,
                  on_exit: bool = True, footer: bool = True) -> Recorder | None:
    """The one-line entry point for a process: a Recorder on the chosen sinks (None when no sink is chosen).

    recording_id: the run's id (default: $QUADARM_RECORDING_ID or a new one). With on_exit, `close_on_exit`
    makes sure the file is complete after a normal exit, Ctrl-C or SIGTERM.
    """
    rec = open_stream(recording_id_from_env(recording_id), rrd, connect, blueprint, footer)
    if rec is None:
        return None
    r = Recorder(rec, live=rec.viewer_ok)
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

def add_flags(parser: argparse.ArgumentParser) -> None:
    """`--rrd FILE`, `--rrd-no-footer`, `--connect URL`, `--recording-id ID` on a process's argparse parser."""
    g = parser.add_argument_group("rerun recording")
    g.add_argument("--rrd", metavar="FILE", default=None, help="log the full-rate data to this rerun recording")
    g.add_argument("--rrd-no-footer", action="store_true",
                   help="write the recording without its footer (flat memory; `gcs` merges the parts)")
    g.add_argument("--connect", metavar="URL", default=None,
                   help="stream to a running rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy)")
    g.add_argument("--recording-id", default=None,
                   help=f"the run's recording id (default ${RECORDING_ID_ENV}, else a new one)")


def recorder_from_args(args: argparse.Namespace) -> Recorder | None:
    """The process's recorder from `add_flags`' flags (None when neither --rrd nor --connect is given)."""
    return open_recorder(getattr(args, "recording_id", None), getattr(args, "rrd", None),
                         getattr(args, "connect", None), footer=not getattr(args, "rrd_no_footer", False))
