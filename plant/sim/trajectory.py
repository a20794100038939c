"""The plant's full-rate trajectory file: one record per step (t_us, the state x_k, the controls over the step).

A plain `.npy` of a structured dtype, so `np.load` gives named columns: `a["t_us"]`, `a["quat"]`, `a["q"]`,
`a["controls"]`, ... (the state's fields as `plant.state.STATE` declares them). The file's format and version are
the title of its first field (`FORMAT`), so a reader knows what it holds without guessing from widths. Records
are appended as the run goes and the header is rewritten with the record count on close, so a long run never
sits in memory.

| field | shape | meaning |
|---|---|---|
| t_us | () int64 | time_usec of step k |
| p_W, v_W, quat, w_B, q, q_dot, omega, tau, tau_dot | per `plant.state` | the plant state x_k at t_k |
| controls | (16,) float32 | the HIL controls applied over [t_k, t_k+1] (`plant.hil.contract`) |
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.hil.contract import N_CONTROLS
from plant.state import STATE, Layout

FORMAT = "quadarm-trajectory"
VERSION = 2                      # 1: a bare (steps, 1 + n_x + 16) float64 array (read for old files)
HEADER_BYTES = 1024              # fixed, so the header can be rewritten in place with any record count
_MAGIC = b"\x93NUMPY\x01\x00"


def dtype(n_links: int) -> np.dtype:
    """The record of one step for an n-link arm (the version in the first field's title)."""
    fields: list = [((f"{FORMAT} {VERSION}", "t_us"), "<i8")]
    for name, sl in STATE.slices(n_links).items():
        fields.append((name, "<f8", (sl.stop - sl.start,)))
    fields.append(("controls", "<f4", (N_CONTROLS,)))
    return np.dtype(fields)


def _header(dt: np.dtype, rows: int) -> bytes:
    descr = np.lib.format.dtype_to_descr(dt)
    d = f"{{'descr': {descr!r}, 'fortran_order': False, 'shape': ({rows:>12d},), }}"
    body = d.encode("latin1")
    pad = HEADER_BYTES - len(_MAGIC) - 2 - len(body) - 1
    if pad < 0:
        raise ValueError("trajectory header does not fit")
    h = body + b" " * pad + b"\n"
    return _MAGIC + len(h).to_bytes(2, "little") + h


class TrajectoryWriter:
    """Appends records to a trajectory file; `close()` fixes the header (a file left open reads as 0 rows)."""

    def __init__(self, path: str | Path, n_links: int, flush_rows: int = 400) -> None:
        self.path = Path(path)
        self.lay = Layout(n_links)
        self.dtype = dtype(n_links)
        self.rows = 0
        self._f = open(self.path, "wb")
        self._f.write(_header(self.dtype, 0))
        self._buf = np.zeros(flush_rows, dtype=self.dtype)
        self._n = 0
        # the state's fields are consecutive float64s in the record: one (rows, n_x) view writes them all at once
        n_x, size = self.lay.size, self.dtype.itemsize
        self._t = self._buf["t_us"]
        offset = self.dtype.fields["p_W"][1] if self.dtype.fields else 0
        self._x = np.ndarray((flush_rows, n_x), np.float64, self._buf, offset, (size, 8))
        self._c = self._buf["controls"]

    def append(self, t_us: int, x: np.ndarray, controls: np.ndarray) -> None:
        """One step's record."""
        k = self._n
        self._t[k] = t_us
        self._x[k] = x
        self._c[k] = controls
        self._n = k + 1
        if self._n == self._buf.size:
            self.flush()

    def flush(self) -> None:
        """Write buffered records and the header with the record count so far."""
        if self._n:
            self._f.write(self._buf[:self._n].tobytes())
            self.rows += self._n
            self._n = 0
        self._f.seek(0)
        self._f.write(_header(self.dtype, self.rows))
        self._f.seek(0, 2)
        self._f.flush()

    def close(self) -> None:
        """Flush and close."""
        if not self._f.closed:
            self.flush()
            self._f.close()


@dataclass(frozen=True)
class Trajectory:
    """A recorded run: times, states and applied controls, one row per step."""

    t_us: np.ndarray        # (K,) int64
    x: np.ndarray           # (K, n_x) the state vectors (plant.state's layout)
    controls: np.ndarray    # (K, 16)
    n_links: int
    version: int


def read_trajectory(path: str | Path) -> Trajectory:
    """Load a trajectory file written by `TrajectoryWriter` (this version, or version 1's bare array)."""
    a = np.load(Path(path))
    if a.dtype.names is not None:
        title = a.dtype.fields["t_us"][2] if len(a.dtype.fields["t_us"]) > 2 else None
        if not (isinstance(title, str) and title.startswith(FORMAT + " ")):
            raise ValueError(f"{path}: not a {FORMAT} file (no format title)")
        version = int(title.split()[-1])
        if version != VERSION:
            raise ValueError(f"{path}: {FORMAT} version {version}; this quadarm reads {VERSION} (and 1)")
        n_links = a.dtype["q"].shape[0]
        lay = Layout(n_links)
        x = np.empty((a.size, lay.size))
        for name, sl in STATE.slices(n_links).items():
            x[:, sl] = a[name]
        return Trajectory(a["t_us"].astype(np.int64), x, a["controls"].astype(np.float64), n_links, VERSION)
    if a.ndim != 2 or a.shape[1] < 1 + N_CONTROLS + 1:          # version 1: (steps, 1 + n_x + 16) float64
        raise ValueError(f"{path}: not a trajectory file (shape {a.shape})")
    n_x = a.shape[1] - 1 - N_CONTROLS
    try:
        n_links = STATE.joints(n_x)
    except ValueError:
        raise ValueError(f"{path}: {n_x} state columns do not match any arm") from None
    return Trajectory(a[:, 0].astype(np.int64), a[:, 1:1 + n_x], a[:, 1 + n_x:], n_links, 1)


def header_rows(path: str | Path) -> int:
    """Record count in a trajectory file's header."""
    with open(path, "rb") as f:
        f.read(8)
        n = int.from_bytes(f.read(2), "little")
        h = f.read(n)
    return int(ast.literal_eval(h.decode("latin1").strip())["shape"][0])
