"""The plant's physics, as validated pure functions: AB forward dynamics, state derivative, RK4 step (Ch. 2, 4.1).

Every function checks its arguments (shape, finiteness, sign) and raises a `ValueError` naming the argument;
the arithmetic is in the compiled `plant.kernels`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant import kernels
from plant.frames import R_from_quat
from plant.model import Model
from plant.payload import NO_PAYLOAD, Payload, Uncertainty
from plant.realism import config as realism_config
from plant.state import X, state_size

DT_US = 2500                     # control period, µs (400 Hz)

#: The thesis' clean plant in the kernels' realism arguments: options packed with realism off, no wind, every
#: rotor at full efficiency (`plant.kernels.deriv_kernel`); this module's functions fly it. (Never written; left
#: writeable so the kernels see the array types the lockstep passes, and numba compiles them once.)
REALISM_OFF = realism_config.pack(realism_config.Realism())
NO_WIND = np.zeros(3)
FULL_EFFICIENCY = np.ones(4)


def check_array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """`value` as a float64 array of `shape`, or a ValueError naming `name`."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers of shape {shape}, got {value!r}") from exc
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains non-finite values {a.tolist()}")
    return a


def _check_quat(name: str, value: object) -> np.ndarray:
    qt = check_array(name, value, (4,))
    nq = float(np.linalg.norm(qt))
    if abs(nq - 1.0) > 1e-6:
        raise ValueError(f"{name}: not a unit quaternion (norm {nq:.9f})")
    return qt


def _payload_inertia(model: Model, payload: Payload | np.ndarray | None) -> np.ndarray:
    if payload is None:
        return NO_PAYLOAD
    if isinstance(payload, Payload):
        return payload.spatial_inertia(model)
    return check_array("payload", payload, (6, 6))


@dataclass(frozen=True, slots=True)
class ABResult:
    """Output of the AB forward dynamics, body frame."""

    w_dot: np.ndarray        # (3,) rad/s^2
    a_lin: np.ndarray        # (3,) classical acceleration of the body origin, m/s^2, body frame (v_dot_B + w x v_B)
    q_ddot: np.ndarray       # (N,) rad/s^2
    I_star0: np.ndarray      # (6, 6) articulated inertia of the base, Eq. (2.29)
    beta_star0: np.ndarray   # (6,) bias force of the base, Eq. (2.30); beta*part = beta_star0[:3]


def ab_forward(model: Model, quat: np.ndarray, w_B: np.ndarray, q: np.ndarray, q_dot: np.ndarray,
               tau: np.ndarray, f0: np.ndarray, payload: Payload | np.ndarray | None = None) -> ABResult:
    """Accelerations of base and joints, with I*_0 and beta*_0. Thesis Eqs. (2.19)-(2.37).

    quat: attitude [w,x,y,z] body -> world (sets gravity in the body, Eq. 2.19); w_B: body rate (rad/s, body);
    q, q_dot, tau: joint angles (rad), rates (rad/s) and torques (N m); f0: body wrench [Mx, My, Mz, Fx, Fy, Fz]
    (N m, N, body; Eq. 2.33 is [M - Ga; 0, 0, T]); payload: held at the end effector (None: nothing).
    """
    n = model.n_links
    qt = _check_quat("quat", quat)
    w = check_array("w_B", w_B, (3,))
    qa = check_array("q", q, (n,))
    qd = check_array("q_dot", q_dot, (n,))
    ta = check_array("tau", tau, (n,))
    f = check_array("f0", f0, (6,))
    Ip = _payload_inertia(model, payload)
    g_B = -model.g * R_from_quat(qt)[2, :]
    a0, qdd, Is, bs = np.empty(6), np.empty(n), np.empty((6, 6)), np.empty(6)
    kernels.ab_kernel(model.inertia6, model.link_R0, model.link_p, Ip, w, g_B, qa, qd, ta, f, a0, qdd, Is, bs)
    return ABResult(a0[:3], a0[3:], qdd, Is, bs)


def _check_state(model: Model, x: object) -> np.ndarray:
    xa = check_array("x", x, (state_size(model.n_links),))
    _check_quat("x[quat]", xa[X.QUAT:X.QUAT + 4])
    return xa


def derivative(model: Model, x: np.ndarray, omega_c: np.ndarray, tau_c: np.ndarray,
               delta: np.ndarray | None = None, payload: Payload | np.ndarray | None = None) -> np.ndarray:
    """State derivative with the given (unclipped) commands. Eqs. (2.37)-(2.44), (4.1), (4.2)."""
    xa = _check_state(model, x)
    wc = np.clip(check_array("omega_c", omega_c, (4,)), 0.0, model.omega_max)
    tc = np.clip(check_array("tau_c", tau_c, (model.n_links,)), -model.tau_max, model.tau_max)
    d = np.zeros(3) if delta is None else check_array("delta", delta, (3,))
    out = np.empty_like(xa)
    kernels.deriv_kernel(model.inertia6, model.link_R0, model.link_p, _payload_inertia(model, payload),
                         model.rotor, model.arm_act, model.g, xa, wc, tc, d, REALISM_OFF, NO_WIND, FULL_EFFICIENCY,
                         out)
    return out


@dataclass(frozen=True, slots=True)
class StepResult:
    """One plant step: the new state and what happened on the way."""

    x: np.ndarray
    contact: bool            # the base is on the ground
    sat_rotor: int           # rotor commands clipped to [0, omega_max] this step
    sat_joint: int           # joint torque commands clipped to [-tau_max, tau_max] this step


def step(model: Model, x: np.ndarray, omega_c: np.ndarray, tau_c: np.ndarray, t_us: int,
         dt_us: int = DT_US, delta: Uncertainty | None = None, payload: Payload | np.ndarray | None = None,
         ground: bool = True) -> StepResult:
    """Advance the state by one fixed RK4 step of dt_us with the commands held (zero-order hold).

    t_us: simulated time at the start of the step (integer µs; t = t_us * 1e-6 everywhere). delta(t): additive
    body moment (N m), evaluated at t, t + dt/2 and t + dt. Commands outside [0, omega_max] and
    [-tau_max, tau_max] are clipped and counted (a physical saturation).
    """
    xa = _check_state(model, x)
    if not isinstance(t_us, (int, np.integer)) or t_us < 0:
        raise ValueError(f"t_us: expected a non-negative integer count of µs, got {t_us!r}")
    if not isinstance(dt_us, (int, np.integer)) or dt_us <= 0 or dt_us % 2:
        raise ValueError(f"dt_us: expected a positive even integer count of µs, got {dt_us!r}")
    wc = check_array("omega_c", omega_c, (4,))
    tc = check_array("tau_c", tau_c, (model.n_links,))
    d3 = np.zeros((3, 3))
    if delta is not None:
        for k, tk in enumerate((t_us, t_us + dt_us // 2, t_us + dt_us)):
            d3[k] = check_array("delta(t)", delta(tk * 1e-6), (3,))
    return _advance(model, xa, wc, tc, d3, dt_us, _payload_inertia(model, payload), ground)


def _advance(model: Model, xa: np.ndarray, wc: np.ndarray, tc: np.ndarray, d3: np.ndarray, dt_us: int,
             I_pay: np.ndarray, ground: bool) -> StepResult:
    """The arithmetic of `step` on checked arguments: count and clip the commands, one RK4 step."""
    out = np.empty_like(xa)
    info = np.empty(3, dtype=np.int64)
    kernels.plant_step_kernel(model.inertia6, model.link_R0, model.link_p, I_pay, model.rotor, model.arm_act,
                              model.g, model.contact, ground, xa, wc, tc, d3, REALISM_OFF, NO_WIND, FULL_EFFICIENCY,
                              dt_us * 1e-6, out, info)
    contact, sat_r, sat_j = int(info[0]), int(info[1]), int(info[2])
    if contact < 0:
        raise diverged(model, xa, dt_us)
    return StepResult(out, bool(contact), sat_r, sat_j)


def diverged(model: Model, xa: np.ndarray, dt_us: int) -> Diverged:
    """The error for a step from state xa that went non-finite (what the state looked like before it)."""
    return Diverged(f"the plant state went non-finite in the RK4 step of {dt_us} µs (|q_dot| up to "
                    f"{np.max(np.abs(xa[X.Q:X.Q + 2 * model.n_links])):.3g} rad/s, |w_B| up to "
                    f"{np.max(np.abs(xa[X.W_B:X.W_B + 3])):.3g} rad/s before it): the vehicle is "
                    "tumbling beyond what a 400 Hz fixed step can follow")


class Diverged(ArithmeticError):
    """The integration step produced a non-finite state (never returned silently)."""


class Plant:
    """The hot path of `step` for one run: model, uncertainty and ground checked once, then no checks per step.

    `Plant(model, delta, ground).step(x, omega_c, tau_c, t_us, payload_inertia)` returns exactly what
    `step(model, x, omega_c, tau_c, t_us, delta=delta, payload=payload_inertia, ground=ground)` returns for valid
    arguments (they share `_advance`); it trusts its caller to pass a valid state and float64 command arrays.
    """

    def __init__(self, model: Model, delta: Uncertainty | None = None, ground: bool = True,
                 dt_us: int = DT_US) -> None:
        if not isinstance(dt_us, (int, np.integer)) or dt_us <= 0 or dt_us % 2:
            raise ValueError(f"dt_us: expected a positive even integer count of µs, got {dt_us!r}")
        self.model = model
        self.delta = delta
        self.ground = bool(ground)
        self.dt_us = int(dt_us)

    def step(self, x: np.ndarray, omega_c: np.ndarray, tau_c: np.ndarray, t_us: int,
             payload_inertia: np.ndarray = NO_PAYLOAD) -> StepResult:
        """One RK4 step from t_us with the commands held (see `step`)."""
        return _advance(self.model, x, omega_c, tau_c, self.delta3(t_us), self.dt_us, payload_inertia, self.ground)

    def delta3(self, t_us: int) -> np.ndarray:
        """Delta (N m, body) at t, t + dt/2 and t + dt of the step from t_us: the RK4 stages' uncertainty."""
        d3 = np.zeros((3, 3))
        if self.delta is not None:
            h = self.dt_us // 2
            d3[0] = self.delta(t_us * 1e-6)
            d3[1] = self.delta((t_us + h) * 1e-6)
            d3[2] = self.delta((t_us + self.dt_us) * 1e-6)
        return d3


def mixer(model: Model, omega: np.ndarray) -> np.ndarray:
    """[Mx, My, Mz, T] (N m, N, body) from rotor speeds (rad/s). Thesis Eqs. (2.41)-(2.44)."""
    w = check_array("omega", omega, (4,))
    out = np.empty(4)
    kernels.mixer(model.rotor, w, out)
    return out


def mixer_inverse(model: Model, wrench: np.ndarray) -> tuple[np.ndarray, int]:
    """Rotor speed commands (rad/s) for [Mx, My, Mz, T], clipped to [0, omega_max]; and the clip count."""
    wr = check_array("wrench", wrench, (4,))
    out = np.empty(4)
    n = kernels.mixer_inverse(model.rotor, wr, out)
    return out, int(n)


def gyro_torque(model: Model, w_B: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Gyroscopic torque Ga (N m, body) of Eq. (2.40)."""
    out = np.empty(3)
    kernels.gyro_torque(model.rotor, check_array("w_B", w_B, (3,)), check_array("omega", omega, (4,)), out)
    return out


def arm_points(model: Model, q: np.ndarray) -> np.ndarray:
    """Positions (m, body frame) of the joint origins and the end effector: (N+1, 3), row 0 is joint 1.

    Forward kinematics with iR(i-1) of Eqs. (2.14)-(2.15): the link-1 axis in body coordinates is
    [0, sin q1, -cos q1], so q = 0 hangs down (-z_b) and q1 = +90 deg points to the body's left (+y_b).
    """
    return arm_points_rows(model, check_array("q", q, (model.n_links,))[None, :])[0]


def arm_points_rows(model: Model, Q: np.ndarray) -> np.ndarray:
    """`arm_points` for every row of joint angles Q (K, N) at once: (K, N+1, 3), body frame."""
    Qa = np.asarray(Q, dtype=float)
    if Qa.ndim != 2 or Qa.shape[1] != model.n_links or not np.all(np.isfinite(Qa)):
        raise ValueError(f"Q: expected finite joint angles of shape (K, {model.n_links}), got {Qa.shape}")
    K, n = Qa.shape
    pts = np.zeros((K, n + 1, 3))
    R_0i = np.broadcast_to(np.eye(3), (K, 3, 3))
    origin = np.zeros((K, 3))
    for i in range(n):
        c, s = np.cos(Qa[:, i]), np.sin(Qa[:, i])
        C = np.zeros((K, 3, 3))
        C[:, 0, 0], C[:, 0, 1], C[:, 1, 0], C[:, 1, 1], C[:, 2, 2] = c, s, -s, c, 1.0
        origin = origin + R_0i @ model.link_p[i]
        R_0i = R_0i @ np.swapaxes(C @ model.link_R0[i], 1, 2)
        pts[:, i] = origin
    pts[:, n] = origin + R_0i @ np.array([model.link_length[-1], 0.0, 0.0])
    return pts


def warm() -> None:
    """Compile (or load from cache) the physics kernels with the argument types the validated API uses."""
    from plant.model import default_model
    from plant.state import initial_state

    model = default_model()
    x = initial_state(model)
    step(model, x, np.full(4, model.omega_hover), np.zeros(model.n_links), 0)
    derivative(model, x, np.zeros(4), np.zeros(model.n_links))
    ab_forward(model, x[X.QUAT:X.QUAT + 4], np.zeros(3), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(6))
    mixer_inverse(model, np.zeros(4))
    gyro_torque(model, np.zeros(3), np.zeros(4))
