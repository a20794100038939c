"""The run's rerun stream: one recording id, a file sink and a live viewer that never costs the file.

A live viewer (`connect`) is never allowed to cost the file or the lockstep: it gets its own stream (`Stream`),
a URL where nothing listens is refused at the start, and a viewer that stops answering (its window closed, its
process killed) is dropped with one line after at most one FLUSH_TIMEOUT_S wait; the file goes on. (In one rerun stream,
a gRPC sink without a peer stalls the file sink beside it within seconds, and `flush(timeout)` then raises.)
"""


from __future__ import annotations

import os
import socket
import sys
import threading
import uuid
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import rerun as rr

from plant.runtime.args import RECORDING_ID_ENV
from plant.runtime.rrnames import APP_ID, TIMELINE

FLUSH_TIMEOUT_S = 1.0                # the longest a batch waits for the sinks (wall s)
PROBE_TIMEOUT_S = 1.0                # wall s: the TCP connect that asks whether a viewer listens at a URL
LIVE_STRIKES = 3                     # flush timeouts of a viewer that still accepts connections before it is dropped


# --- recording and sinks -------------------------------------------------------------------------------------

def new_recording_id() -> str:
    """A fresh recording id for one run (every process of the run logs under it)."""
    return f"quadarm-{uuid.uuid4().hex[:12]}"


def recording_id_from_env(default: str | None = None) -> str:
    """The run's recording id: $QUADARM_RECORDING_ID, else `default`, else a new one."""
    return os.environ.get(RECORDING_ID_ENV) or default or new_recording_id()


def viewer_address(url: str) -> tuple[str, int] | None:
    """(host, port) of a rerun gRPC URL (`rerun+http://127.0.0.1:9876/proxy`); None when it names no port.

    ValueError when it is not a rerun URL (the schemes rerun's GrpcSink takes).
    """
    u = urlsplit(url)
    if u.scheme not in ("rerun", "rerun+http", "rerun+https") or not u.hostname:
        raise ValueError(f"{url!r} is not a rerun viewer URL (e.g. rerun+http://127.0.0.1:9876/proxy)")
    try:
        port = u.port
    except ValueError:
        raise ValueError(f"{url!r}: the port is not a number") from None
    return None if port is None else (u.hostname, port)


def listening(url: str, timeout_s: float = PROBE_TIMEOUT_S) -> bool:
    """Whether something accepts TCP connections at the URL's host:port (True when the URL names no port)."""
    addr = viewer_address(url)
    if addr is None:
        return True
    try:
        with socket.create_connection(addr, timeout=timeout_s):
            return True
    except OSError:
        return False


def _who() -> str:
    """This process's name for its messages: plant, fcu, gcs (the `python -m` package or the console script)."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    name = spec.name if spec is not None and spec.name else os.path.basename(sys.argv[0] or "python")
    return name.split(".")[0]


def _say(text: str) -> None:
    print(f"{_who()}: {text}", file=sys.stderr, flush=True)


class Stream(rr.RecordingStream):
    """A recording stream to a file and/or a live viewer, where the viewer can neither stall nor break the file.

    This stream writes the file (`rrd`); the viewer (`connect`) has its own stream, `live`, fed the same calls
    (log, send_columns, set_time), so a viewer without a peer never holds the file sink back. With a viewer only,
    this stream is the viewer's. `flush` never raises: a viewer that times out and no longer accepts connections
    (or times out LIVE_STRIKES times running) is dropped with one line, and the run goes on recording to the file.
    """

    def __init__(self, recording_id: str, rrd: str | os.PathLike | None, connect: str | None,
                 blueprint: Any = None, footer: bool = True) -> None:
        super().__init__(APP_ID, recording_id=recording_id)
        self.rrd = None if rrd is None else str(rrd)
        self.url = connect
        self.live: rr.RecordingStream | None = None     # the viewer's stream beside the file's
        self.viewer_ok = False                          # the viewer is being fed
        self._strikes = 0
        self.viewer_ok = connect is not None
        if self.rrd is not None:
            self.set_sinks(rr.FileSink(self.rrd, write_footer=footer), default_blueprint=blueprint)
            if connect is not None:
                self.live = rr.RecordingStream(APP_ID, recording_id=recording_id)
                self.live.set_sinks(rr.GrpcSink(connect), default_blueprint=blueprint)
        elif connect is not None:
            self.set_sinks(rr.GrpcSink(connect), default_blueprint=blueprint)

    @property
    def _own(self) -> bool:
        """Whether this stream is fed: it has the file, or it is the viewer's own and the viewer is up."""
        return self.rrd is not None or self.viewer_ok

    @property
    def _mirror(self) -> rr.RecordingStream | None:
        """The viewer's stream beside the file's while the viewer is up."""
        return self.live if self.viewer_ok else None

    def log(self, *args: Any, **kw: Any) -> None:
        if self._own:
            super().log(*args, **kw)
        if (m := self._mirror) is not None:
            m.log(*args, **kw)

    def send_columns(self, *args: Any, **kw: Any) -> None:
        if self._own:
            super().send_columns(*args, **kw)
        if (m := self._mirror) is not None:
            m.send_columns(*args, **kw)

    def set_time(self, *args: Any, **kw: Any) -> None:
        if self._own:
            super().set_time(*args, **kw)
        if (m := self._mirror) is not None:
            m.set_time(*args, **kw)

    def flush(self, *, timeout_sec: float = 1e38) -> None:
        """Flush the file and the viewer, each waiting at most timeout_sec; never raises (a dead viewer is dropped).

        A file that takes longer is still being written by the SDK's thread (nothing is lost); it is not waited for.
        """
        if self._own:
            try:
                super().flush(timeout_sec=timeout_sec)
                if self.rrd is None:
                    self._strikes = 0
            except RuntimeError:                        # "Flush timed out"
                if self.rrd is None:                    # this stream is the viewer's
                    self._viewer_timed_out()
        if (m := self._mirror) is not None:
            try:
                m.flush(timeout_sec=timeout_sec)
                self._strikes = 0
            except RuntimeError:
                self._viewer_timed_out()

    def _viewer_timed_out(self) -> None:
        """A viewer's flush timed out: wait for it again if it still accepts connections, else drop it."""
        self._strikes += 1
        assert self.url is not None
        if self._strikes < LIVE_STRIKES and listening(self.url, 0.2):
            return
        self.viewer_ok = False
        _say(f"the viewer at {self.url} stopped answering (closed?): going on "
             + ("recording to the file only" if self.rrd is not None else "without recording"))
        # rerun's disconnect of an unreachable viewer waits 5 s for a last connection attempt: not on our time
        drop = self.live.disconnect if self.live is not None else super().disconnect
        threading.Thread(target=drop, name="rerun-viewer-drop", daemon=True).start()

    def disconnect(self) -> None:
        """Close the file (writing its footer if it has one) and the viewer if it is still up."""
        if self._own:
            super().disconnect()
        if (m := self._mirror) is not None:
            m.disconnect()
        self.viewer_ok = False


def open_stream(recording_id: str, rrd: str | os.PathLike | None = None, connect: str | None = None,
                blueprint: Any = None, footer: bool = True) -> Stream | None:
    """A recording stream with a file sink (`rrd`) and/or a gRPC sink (`connect` URL); None when neither.

    `blueprint` (a rerun.blueprint.Blueprint, built by `gcs.viewer`) is sent as the default blueprint.
    footer=False: no RRD footer (manifest). The file sink otherwise keeps ~220 bytes per chunk in memory for the
    footer until the end; without it memory is flat for any length of run, the file still streams and opens in
    the viewer, and `rerun rrd merge` (what `gcs` does with the parts of a run) writes a file with a footer.
    The viewer gets its own stream beside the file's (`Stream`): a dead viewer never stalls the file. A URL
    where nothing listens is dropped here, with one line (a process started by hand with a wrong --connect).
    """
    try:
        up = connect is None or listening(connect)
    except ValueError as exc:
        raise SystemExit(f"{_who()}: --connect: {exc}") from None
    if connect is not None and not up:
        _say(f"nothing is listening at {connect} (start `rerun` there first): "
             + (f"recording to {rrd} only" if rrd is not None else "not recording"))
        connect = None
    if rrd is None and connect is None:
        return None
    return Stream(recording_id, rrd, connect, blueprint, footer)


def sim_time(t_us: np.ndarray) -> rr.TimeColumn:
    """The `sim_time` index column of integer µs times (exact: stored as duration ns)."""
    return rr.TimeColumn(TIMELINE, duration=np.asarray(t_us, dtype=np.int64).astype("timedelta64[us]"))


def set_sim_time(rec: rr.RecordingStream, t_us: int) -> None:
    """Set the stream's `sim_time` for the next `log` calls."""
    rec.set_time(TIMELINE, duration=np.timedelta64(int(t_us), "us"))
