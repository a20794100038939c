"""The fcu's recording: what the controller computes, at full rate (`plant.runtime.recording`'s base)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import rerun as rr

from plant.hil import contract as hil
from plant.runtime import rrnames as rn
from plant.runtime.recording import FILE_BATCH, Batched, RowBuffer, Series, log_styles, send_series

# --- what the controller computes ------------------------------------------------------------------------------

def control_series(n_links: int = 2) -> tuple[Series, ...]:
    """The series the control logger sends, in the column order of its display matrix."""
    s = [Series(rn.euler_path(a, rn.CMD), ("cmd (filtered)",), "deg", rn.CMD) for a in rn.EULER_AXES]
    s += [Series(rn.rate_path(a, rn.CMD), ("cmd Ωc",), "deg/s, FRD", rn.CMD) for a in rn.RATE_AXES]
    s += [Series(rn.joint_path(i, rn.CMD), (f"q{i + 1} cmd",), "deg", rn.CMD) for i in range(n_links)]
    s.append(Series(f"{rn.ROTORS_PLOT}/{rn.CMD}", tuple(f"ω{k + 1} cmd" for k in range(4)), "rad/s", rn.CMD,
                    rn.ROTOR_RGB))
    s.append(Series(f"{rn.TORQUES_PLOT}/{rn.CMD}", tuple(f"τ{i + 1} cmd" for i in range(n_links)), "N·m", rn.CMD,
                    rn.AXIS_RGB[:n_links]))
    s += [Series(rn.delta_path(a, rn.NN), ("NN estimate",), "N·m, FRD", rn.NN) for a in rn.MOMENT_AXES]
    s.append(Series(f"{rn.SIGMA1_PLOT}/{rn.CMD}", rn.EULER_AXES, "deg", rn.CMD, rn.AXIS_RGB))
    s.append(Series(f"{rn.SIGMA2_PLOT}/{rn.CMD}", rn.RATE_AXES, "deg/s, FRD", rn.CMD, rn.AXIS_RGB))
    s.append(Series(f"{rn.LOAD_PLOT}/{rn.CMD}", ("control step",), "% of 2.5 ms", rn.CMD))
    return tuple(s)


class ControlLogger(Batched):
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
            np.degrees(hil.euler_to_mav(r[:, 0:3])),
            np.degrees(hil.vec_to_mav(r[:, 3:6])),
            np.degrees(r[:, 6:6 + n]),
            r[:, 6 + n:10 + n],
            r[:, 10 + n:10 + 2 * n],
            hil.vec_to_mav(r[:, a:a + 3]),
            np.degrees(hil.euler_to_mav(r[:, a + 3:a + 6])),   # sigma1 has the Euler angles' signs
            np.degrees(hil.vec_to_mav(r[:, a + 6:a + 9])),   # sigma2 the body rates'
            100.0 * r[:, a + 9:a + 10],
        ], axis=1)
        send_series(self.rec, self.series, t_us, disp)
        self.rows_sent += t_us.size


