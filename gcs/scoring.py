"""The scores of a flight, written once: the Euler error (yaw wrapped), its RMS, joint RMS, lost or holds.

Every report uses these (`gcs reproduce`, `gcs run`, `gcs case`, `gcs demo`, the sweeps): docs/spec/control.md's
score is the RMS of the norm of the 3-vector Euler error against the raw command, in degrees, over all control steps; a
flight is lost or holds by `lost`, the one definition (so no two reports can disagree on a flight).
"""

from __future__ import annotations

import math

import numpy as np

from plant.frames import wrap_pi_rows

DT_S = 0.0025                    # one control step: the rows the scores are given are at 400 Hz


def euler_error(euler: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    """Euler error rows (K, 3), rad: euler - cmd with the yaw difference wrapped to (-pi, pi]."""
    e = np.atleast_2d(np.asarray(euler, dtype=float) - np.asarray(cmd, dtype=float)).copy()
    e[:, 2] = wrap_pi_rows(np.ascontiguousarray(e[:, 2]))
    return e


def rms(x: np.ndarray) -> float:
    """sqrt(mean(||row||^2)) of the rows of x (a 1-D x: of its values); NaN for no rows."""
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return math.nan
    nrm = np.abs(a) if a.ndim == 1 else np.linalg.norm(a, axis=1)
    return float(np.sqrt(np.mean(nrm ** 2)))


#: A flight *loses control* (every report, sweep and test uses `lost`, so they agree) when any of these happens, and
#: otherwise it *holds*:
LOST_TILT_ERR_DEG = 30.0         # deg: the tilt error (commanded against actual body z, filtered command) ...
LOST_TILT_ERR_S = 1.0            # s: ... stays above LOST_TILT_ERR_DEG for more than this;
LOST_TILT_DEG = 60.0             # deg: the tilt (body z against world z) passes this at any step;
#: the body touches the ground (its altitude at or below the ground height the caller gives: the landing gear's,
#: where the plant's ground contact holds it); or any value goes non-finite.
GROUND_TOL_M = 1e-6              # m: a base within this above its ground height is on the ground


def scores(euler: np.ndarray, cmd: np.ndarray, q: np.ndarray, q_cmd: np.ndarray, dt_s: float = DT_S, *,
           cmd_filtered: np.ndarray | None = None, altitude: np.ndarray | None = None,
           ground_m: float | None = None, values: np.ndarray | None = None,
           rows: np.ndarray | None = None) -> dict[str, object]:
    """docs/spec/control.md's scores: RMS of ||e|| (deg) against cmd, per-axis RMS, joint RMS, the largest ||e||, all
    finite; and whether the flight was lost (`lost`, over the whole flight, against cmd_filtered: the command the
    loops tracked, cmd when not given).

    rows: a boolean mask of the rows scored (a `[score] window`); None: every row. altitude, ground_m, values: as
    `lost` takes them.
    """
    e = np.degrees(euler_error(euler, cmd))
    qe = np.degrees(np.asarray(q, dtype=float) - np.asarray(q_cmd, dtype=float))
    if rows is not None:
        e, qe = e[rows], qe[rows]
    nrm = np.linalg.norm(e, axis=1)
    why = lost(euler, cmd if cmd_filtered is None else cmd_filtered, dt_s, altitude=altitude, ground_m=ground_m,
               values=values)
    return {"rms_deg": float(np.sqrt(np.mean(nrm ** 2))),
            "rms_axis_deg": [float(v) for v in np.sqrt(np.mean(e ** 2, axis=0))],
            "joint_rms_deg": [float(v) for v in np.sqrt(np.mean(qe ** 2, axis=0))],
            "max_err_norm_deg": float(np.max(nrm)), "finite": bool(np.all(np.isfinite(euler))),
            "lost": why is not None, "lost_why": why}


def flight_scores(time_us: np.ndarray, x: np.ndarray, euler: np.ndarray, cmd_raw: np.ndarray,
                  cmd_filtered: np.ndarray, q: np.ndarray, q_cmd: np.ndarray, *, against: str = "raw",
                  window: tuple[float, float] = (0.0, math.inf), ground_m: float | None = None) -> dict[str, object]:
    """The scores of one flight from its per-step rows, the same for every path (`gcs.sim`, `gcs case`).

    time_us (K,), x (K, nx) the plant states (p_W first: altitude x[:, 2]), euler (K, 3) rad; the error against
    cmd_raw or cmd_filtered (`against`, a file's [score]) over the rows in window [t0, t1) s; lost or holds over
    every row against cmd_filtered; finite: every state value.
    """
    cmd = cmd_filtered if against == "filtered" else cmd_raw
    t0, t1 = window
    t = np.asarray(time_us) * 1e-6
    rows = None if t0 <= 0.0 and t1 > t[-1] else (t >= t0) & (t < t1)
    m = scores(euler, cmd, q, q_cmd, cmd_filtered=cmd_filtered, altitude=x[:, 2], ground_m=ground_m, values=x,
               rows=rows)
    m["finite"] = bool(np.all(np.isfinite(x)))
    return m


def body_z(euler: np.ndarray) -> np.ndarray:
    """Rows of the body z axis in the world frame of 3-2-1 Euler rows (rad): the third column of R(phi, theta, psi)."""
    e = np.atleast_2d(np.asarray(euler, dtype=float))
    sf, cf = np.sin(e[:, 0]), np.cos(e[:, 0])
    st, ct = np.sin(e[:, 1]), np.cos(e[:, 1])
    sp, cp = np.sin(e[:, 2]), np.cos(e[:, 2])
    return np.stack([cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf], axis=1)


def tilt_deg(euler: np.ndarray) -> np.ndarray:
    """The tilt of each row of 3-2-1 Euler angles (rad): the angle between body z and world z, acos(cos phi cos
    theta), deg."""
    e = np.atleast_2d(np.asarray(euler, dtype=float))
    return np.degrees(np.arccos(np.clip(np.cos(e[:, 0]) * np.cos(e[:, 1]), -1.0, 1.0)))


def tilt_error_deg(euler: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    """The tilt error of each row: the angle between the commanded and the actual body z axis, deg (yaw left out:
    it moves neither axis)."""
    c = np.sum(body_z(euler) * body_z(cmd), axis=1)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _first_run_longer(flag: np.ndarray, steps: int) -> int | None:
    """The index at which a run of True first becomes longer than `steps` rows, or None."""
    run = 0
    for k, f in enumerate(flag.tolist()):
        run = run + 1 if f else 0
        if run > steps:
            return k
    return None


def _first(flag: np.ndarray) -> int | None:
    on = np.flatnonzero(flag)
    return int(on[0]) if on.size else None


def lost(euler: np.ndarray, cmd_filtered: np.ndarray, dt_s: float = DT_S, *, altitude: np.ndarray | None = None,
         ground_m: float | None = None, values: np.ndarray | None = None) -> str | None:
    """Why a flight *loses control*, or None: it *holds* (the one definition every report uses).

    Lost when its tilt error (the angle between the commanded and the actual body z axis, against the filtered
    command: the one the loops tracked) stays above LOST_TILT_ERR_DEG for more than LOST_TILT_ERR_S; its tilt
    passes LOST_TILT_DEG; the body touches the ground (altitude (m, world z up) at or below ground_m, after it
    has been above: a flight that starts on its gear is not lost until it has lifted off); or any value (the
    Euler rows, `values`: e.g. the whole state rows) goes non-finite. Yaw is left out of the tilt error: yaw
    authority is small and a large yaw step is legal. The reason names the first of these to happen.

    euler, cmd_filtered: (K, 3) rad, thesis frame; rows at dt_s.
    """
    eu = np.atleast_2d(np.asarray(euler, dtype=float))
    t = np.arange(eu.shape[0]) * dt_s
    events: list[tuple[int, str]] = []
    bad = ~np.all(np.isfinite(eu), axis=1)
    if values is not None:
        v = np.asarray(values, dtype=float)
        bad |= ~np.all(np.isfinite(v.reshape(v.shape[0], -1)), axis=1)
    if (k := _first(bad)) is not None:
        events.append((k, f"a value went non-finite at t = {t[k]:.4f} s"))
    ok = ~bad
    tilt = np.where(ok, tilt_deg(np.where(ok[:, None], eu, 0.0)), 0.0)
    if (k := _first(tilt > LOST_TILT_DEG)) is not None:
        events.append((k, f"the tilt passed {LOST_TILT_DEG:g} deg at t = {t[k]:.4f} s (max {tilt.max():.0f} deg)"))
    cmd = np.atleast_2d(np.asarray(cmd_filtered, dtype=float))
    err = np.where(ok, tilt_error_deg(np.where(ok[:, None], eu, 0.0), np.nan_to_num(cmd)), 0.0)
    if (k := _first_run_longer(err > LOST_TILT_ERR_DEG, int(round(LOST_TILT_ERR_S / dt_s)))) is not None:
        events.append((k, f"the tilt error stayed above {LOST_TILT_ERR_DEG:g} deg for more than {LOST_TILT_ERR_S:g} s "
                          f"(at t = {t[k]:.4f} s; max {err.max():.0f} deg)"))
    if altitude is not None and ground_m is not None:
        alt = np.asarray(altitude, dtype=float)
        low = ground_m + GROUND_TOL_M             # the contact's projection leaves a resting base within 1e-12 m
        up = _first(alt > low)
        if up is not None and (k := _first((alt <= low) & (np.arange(alt.size) > up))) is not None:
            events.append((k, f"the body touched the ground at t = {t[k]:.4f} s"))
    return min(events)[1] if events else None


class SegmentRMS:
    """Running RMS of the Euler and joint errors of one segment of a flight, fed sample by sample (deg)."""

    def __init__(self) -> None:
        self.att: list[np.ndarray] = []
        self.q: list[np.ndarray] = []

    def attitude(self, euler: np.ndarray, cmd: np.ndarray) -> None:
        """One attitude sample, rad (any frame, as long as both are in it)."""
        self.att.append(np.degrees(euler_error(euler, cmd))[0])

    def joints(self, q: np.ndarray, q_cmd: np.ndarray) -> None:
        """One joint sample, rad."""
        self.q.append(np.degrees(np.asarray(q, dtype=float) - np.asarray(q_cmd, dtype=float)))

    def result(self) -> tuple[float, float]:
        """(attitude RMS, joint RMS), deg; NaN where there was no sample."""
        return (rms(np.array(self.att)) if self.att else math.nan, rms(np.array(self.q)) if self.q else math.nan)


def failures(criteria: object, row: dict) -> list[str]:
    """The pass criteria of a scenario file (`[pass]`, a `plant.scenario_file.Criteria`) a scored flight misses.

    row: a flight's scores (`scores`) with its `counts` (fallback_steps). Empty: it passes (or nothing is asked).
    """
    out = []
    rms_max = getattr(criteria, "rms_deg_max", None)
    if rms_max is not None and not row["rms_deg"] <= rms_max:
        out.append(f"RMS {row['rms_deg']:.4f} deg > rms_deg_max {rms_max:g}")
    err_max = getattr(criteria, "max_err_deg_max", None)
    if err_max is not None and not row["max_err_norm_deg"] <= err_max:
        out.append(f"max |e| {row['max_err_norm_deg']:.2f} deg > max_err_deg_max {err_max:g}")
    if getattr(criteria, "no_fallback", None) and row.get("counts", {}).get("fallback_steps"):
        out.append("the NN fell back to the baseline (no_fallback)")
    if getattr(criteria, "holds", None) and row["lost"]:
        out.append(f"lost: {row['lost_why']} (holds)")
    return out
