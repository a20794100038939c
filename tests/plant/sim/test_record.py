"""The plant's truth in a rerun recording, read back with rerun's own API: rows, timeline, values, frames, scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from recordings import record_truth
from rrdread import read_rows, scalars
from scipy.spatial.transform import Rotation
from states import random_states

from plant.dynamics import DT_US, arm_points
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn
from plant.sim.record import TruthLogger, truth_series
from plant.state import Layout, initial_state

ANGLE_TOL_DEG = 1e-9


def mav_euler_deg(quat_thesis: np.ndarray) -> np.ndarray:
    """Golden MAVLink (roll, pitch, yaw) in degrees, by scipy: R_NED_FRD = P R_NWU_FLU P, P = diag(1, -1, -1)."""
    w, x, y, z = quat_thesis
    R = Rotation.from_quat([x, y, z, w]).as_matrix()
    P = np.diag([1.0, -1.0, -1.0])
    yaw, pitch, roll = Rotation.from_matrix(P @ R @ P).as_euler("ZYX", degrees=True)
    return np.array([roll, pitch, yaw])


def test_truth_full_rate_rows_timeline_and_values(tmp_path: Path, model, rng) -> None:
    # GIVEN 1003 random steps (not a multiple of the 400-row batch) with a known Delta
    K = 1003
    X = random_states(model, rng, K)
    D = rng.uniform(-1, 1, (K, 3))
    path = tmp_path / "truth.rrd"
    # WHEN the truth logger records them and is closed
    record_truth(path, model, X, D)
    rows, static, recs = read_rows(path)
    # THEN one recording, every truth series has one row per step at t = k * 2.5 ms, and the values match
    assert [r.recording_id for r in recs] == ["test-truth"]
    expected = {s.path for s in truth_series(model.n_links)}
    assert expected <= set(rows)
    t_ns = np.arange(K, dtype=np.int64) * DT_US * 1000
    for p in expected:
        assert np.array_equal(rows[p].t_ns, t_ns), p
    lay = Layout(model.n_links)
    gold = np.array([mav_euler_deg(X[k, lay.quat]) for k in range(K)])
    for i, a in enumerate(rn.EULER_AXES):
        got = scalars(rows[rn.euler_path(a, rn.TRUE)])[:, 0]
        err = np.abs(got - gold[:, i])
        if a != "pitch":
            err = np.minimum(err, 360.0 - err)          # +-180 deg are one angle
        assert np.max(err) < 1e-6, a
    P = np.array([1.0, -1.0, -1.0])
    for i, a in enumerate(rn.RATE_AXES):
        got = scalars(rows[rn.rate_path(a, rn.TRUE)])[:, 0]
        assert np.allclose(got, np.degrees(X[:, lay.w_B][:, i] * P[i]), rtol=0, atol=1e-9)
    for i, a in enumerate(rn.MOMENT_AXES):
        got = scalars(rows[rn.delta_path(a, rn.TRUE)])[:, 0]
        assert np.array_equal(got, D[:, i] * P[i])
    assert np.array_equal(scalars(rows[f"{rn.ROTORS_PLOT}/true"]), X[:, lay.omega])
    assert np.array_equal(scalars(rows[f"{rn.TORQUES_PLOT}/true"]), X[:, lay.tau])
    for i in range(model.n_links):
        got = scalars(rows[rn.joint_path(i, rn.TRUE)])[:, 0]
        assert np.allclose(got, np.degrees(X[:, lay.q][:, i]), rtol=0, atol=1e-12)
    assert {rn.WORLD, rn.GROUND, rn.BODY, rn.ROTORS} <= static


def _R_to_thesis_quat(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


@pytest.mark.parametrize("what, R_cols, expect", [
    # body axes (x fwd, y left, z up) in world NWU, for a 10 deg attitude; expected MAVLink (roll, pitch, yaw)
    ("right wing down", ([1, 0, 0], [0, np.cos(0.1745), np.sin(0.1745)], None), (10, 0, 0)),
    ("nose up", ([np.cos(0.1745), 0, np.sin(0.1745)], [0, 1, 0], None), (0, 10, 0)),
    ("nose east (clockwise from above)", ([np.cos(0.1745), -np.sin(0.1745), 0], [np.sin(0.1745), np.cos(0.1745), 0],
                                          None), (0, 0, 10)),
])
def test_logged_angles_pinned_to_the_aerospace_convention(tmp_path: Path, model, what, R_cols, expect) -> None:
    # GIVEN a physically described attitude (no frame conversion of ours involved)
    bx, by, _ = (np.array(c, dtype=float) if c is not None else None for c in R_cols)
    R = np.column_stack([bx, by, np.cross(bx, by)])
    x = initial_state(model)
    x[Layout(model.n_links).quat] = _R_to_thesis_quat(R)
    path = tmp_path / "pin.rrd"
    # WHEN it is logged
    record_truth(path, model, x[None, :])
    rows, _, _ = read_rows(path)
    # THEN the viewer shows roll right-wing-down +, pitch nose-up +, yaw clockwise +, in degrees
    got = [scalars(rows[rn.euler_path(a, rn.TRUE)])[0, 0] for a in rn.EULER_AXES]
    assert np.allclose(got, expect, atol=0.01), (what, got)


def test_scene_is_decimated_and_in_ned(tmp_path: Path, model, rng) -> None:
    # GIVEN 1 s of steps with the payload held for the middle 0.4 s
    K = 400
    X = random_states(model, rng, K)
    held = np.zeros(K, bool)
    held[100:260] = True
    path = tmp_path / "scene.rrd"
    record_truth(path, model, X, held=held, capacity=128)
    rows, _, _ = read_rows(path)
    lay = Layout(model.n_links)
    # THEN the vehicle, trail and arm are logged at 25 Hz of sim time (every 16th step), positions in NED
    ks = np.arange(0, K, 16)
    veh = rows[rn.VEHICLE]
    assert np.array_equal(veh.t_ns, ks * DT_US * 1000)
    tr = np.array([v[0] for v in veh.columns["Transform3D:translation"]])
    assert np.allclose(tr, X[ks][:, lay.p_W] * [1, -1, -1], atol=1e-5)
    quat_xyzw = np.array([v[0] for v in veh.columns["Transform3D:quaternion"]])
    qt = X[ks][:, lay.quat]
    assert np.allclose(quat_xyzw, np.column_stack([qt[:, 1], -qt[:, 2], -qt[:, 3], qt[:, 0]]), atol=1e-6)
    assert rows[rn.TRAIL].t_ns.size == ks.size
    strips = rows[rn.ARM].columns["LineStrips3D:strips"]
    for j, k in enumerate(ks):
        assert np.allclose(np.array(strips[j][0]), arm_points(model, X[k, lay.q]) * [1, -1, -1], atol=1e-6)
    # and the payload appears while held, is cleared at release
    pay = rows[rn.PAYLOAD]
    shown = [p is not None for p in pay.columns["Points3D:positions"]]
    t_shown = pay.t_ns[shown] // (DT_US * 1000)
    assert t_shown.min() >= 100 and t_shown.max() < 260
    cleared = [c is not None for c in pay.columns["Clear:is_recursive"]]
    assert list(pay.t_ns[cleared] // (DT_US * 1000)) == [0, 272]


def test_realism_logs_the_wind_and_the_rates_the_fcu_receives(tmp_path: Path, model, rng) -> None:
    # GIVEN 500 steps with a wind and received (noisy) body rates, logged by a truth logger with realism on
    K = 500
    X = random_states(model, rng, K)
    W = rng.uniform(-5, 5, (K, 3))
    G = rng.uniform(-1, 1, (K, 3))
    path = tmp_path / "truth.rrd"
    r = rrlog.open_recorder("test-truth", rrd=path, on_exit=False)
    tl = r.attach(TruthLogger, model, capacity=400, clock=lambda: 0.0, realism=True)
    for k in range(K):
        tl.log_step(k * DT_US, X[k], None, False, W[k], G[k])
    r.close()
    rows, static, _ = read_rows(path)
    # THEN each rate panel has the received rates (deg/s, FRD as given) beside the truth, and the wind panel the wind
    t_ns = np.arange(K, dtype=np.int64) * DT_US * 1000
    for i, a in enumerate(rn.RATE_AXES):
        got = rows[rn.rate_path(a, rn.MEAS)]
        assert np.array_equal(got.t_ns, t_ns) and np.allclose(scalars(got)[:, 0], np.degrees(G[:, i]), atol=1e-9)
    wind = rows[f"{rn.WIND_PLOT}/{rn.TRUE}"]
    assert np.array_equal(wind.t_ns, t_ns) and np.allclose(scalars(wind), W, atol=1e-12)
    # AND the 3D view has the wind arrow at the vehicle at the scene's rate, styled once
    assert rn.WIND_ARROW in rows and rn.WIND_ARROW in static
    assert 0 < rows[rn.WIND_ARROW].t_ns.size < K


def test_realism_off_logs_nothing_more(tmp_path: Path, model, rng) -> None:
    path = tmp_path / "truth.rrd"
    record_truth(path, model, random_states(model, rng, 50))
    rows, static, _ = read_rows(path)
    assert not any(p.endswith("/" + rn.MEAS) or p.startswith(rn.WIND_PLOT) for p in rows)
    assert rn.WIND_ARROW not in rows and rn.WIND_ARROW not in static
