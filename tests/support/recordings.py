"""Test helper: a truth recording of given states, on a clock that never advances."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plant.dynamics import DT_US
from plant.runtime import recording as rrlog
from plant.sim.record import TruthLogger

STILL = lambda: 0.0  # noqa: E731 - a clock that never advances: flushes happen only on a full buffer or close


def record_truth(path: Path, model, X: np.ndarray, delta: np.ndarray | None = None, held=None,
                 capacity: int = 400) -> None:
    r = rrlog.open_recorder("test-truth", rrd=path, on_exit=False)
    tl = r.attach(TruthLogger, model, capacity=capacity, clock=STILL)
    for k in range(X.shape[0]):
        tl.log_step(k * DT_US, X[k], None if delta is None else delta[k], bool(held[k]) if held is not None else False)
    r.close()
