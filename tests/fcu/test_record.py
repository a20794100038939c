"""The fcu's control side in a rerun recording, read back: every series at full rate, MAVLink frames, degrees."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from recordings import STILL
from rrdread import read_rows, scalars

from fcu.record import ControlLogger, control_series
from plant.dynamics import DT_US
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn


def test_control_logger_rows_and_frames(tmp_path: Path, rng) -> None:
    # GIVEN 500 controller steps in the thesis frame
    K = 500
    E, W, N, S1, S2 = (rng.uniform(-1, 1, (K, 3)) for _ in range(5))
    Q, T = rng.uniform(-1, 1, (K, 2)), rng.uniform(-5, 5, (K, 2))
    Om = rng.uniform(0, 1600, (K, 4))
    L = rng.uniform(0, 1, K)
    path = tmp_path / "ctl.rrd"
    r = rrlog.open_recorder("test-ctl", rrd=path, on_exit=False)
    cl = r.attach(ControlLogger, 2, capacity=64, clock=STILL)
    for k in range(K):
        cl.log_step(k * DT_US, E[k], W[k], Q[k], T[k], Om[k], N[k], S1[k], S2[k], L[k])
    r.close()
    rows, _, _ = read_rows(path)
    P = np.array([1.0, -1.0, -1.0])
    # THEN every series has K rows; Euler-like values flip pitch and yaw, body vectors flip y and z; degrees
    for p in (s.path for s in control_series(2)):
        assert rows[p].t_ns.size == K, p
    for i, a in enumerate(rn.EULER_AXES):
        assert np.allclose(scalars(rows[rn.euler_path(a, rn.CMD)])[:, 0], np.degrees(E[:, i] * P[i]))
    for i, a in enumerate(rn.RATE_AXES):
        assert np.allclose(scalars(rows[rn.rate_path(a, rn.CMD)])[:, 0], np.degrees(W[:, i] * P[i]))
    for i, a in enumerate(rn.MOMENT_AXES):
        assert np.allclose(scalars(rows[rn.delta_path(a, rn.NN)])[:, 0], N[:, i] * P[i])
    assert np.allclose(scalars(rows[f"{rn.SIGMA1_PLOT}/cmd"]), np.degrees(S1 * P))
    assert np.allclose(scalars(rows[f"{rn.SIGMA2_PLOT}/cmd"]), np.degrees(S2 * P))
    assert np.allclose(scalars(rows[f"{rn.LOAD_PLOT}/cmd"])[:, 0], 100 * L)
    assert np.allclose(scalars(rows[f"{rn.ROTORS_PLOT}/cmd"]), Om)
    assert np.allclose(scalars(rows[f"{rn.TORQUES_PLOT}/cmd"]), T)
