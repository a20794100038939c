"""The plant state: its vector layout (defined here once) and a readable frozen view of it.

| field | meaning | unit | frame |
|---|---|---|---|
| p_W, v_W | position and velocity of the body origin | m, m/s | world NWU |
| quat | attitude [w, x, y, z], body -> world | - | |
| w_B | body angular rate Omega | rad/s | body |
| q, q_dot | joint angles and rates | rad, rad/s | |
| omega | rotor speeds w_1..w_4 | rad/s | |
| tau, tau_dot | delivered joint torques (arm actuator states, Eq. 4.2) and their rates | N m, N m/s | |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant import kernels
from plant.frames import euler_from_quat
from plant.model import Model


@dataclass(frozen=True, slots=True)
class Layout:
    """Slices of the state vector for an n-link arm (mirrors the kernels' offsets)."""

    n: int

    @property
    def size(self) -> int:
        return kernels.state_size(self.n)

    @property
    def p_W(self) -> slice:
        return slice(kernels.P_W, kernels.P_W + 3)

    @property
    def v_W(self) -> slice:
        return slice(kernels.V_W, kernels.V_W + 3)

    @property
    def quat(self) -> slice:
        return slice(kernels.QUAT, kernels.QUAT + 4)

    @property
    def w_B(self) -> slice:
        return slice(kernels.W_B, kernels.W_B + 3)

    @property
    def q(self) -> slice:
        return slice(kernels.ARM0, kernels.ARM0 + self.n)

    @property
    def q_dot(self) -> slice:
        a = kernels.ARM0 + self.n
        return slice(a, a + self.n)

    @property
    def omega(self) -> slice:
        a = kernels.ARM0 + 2 * self.n
        return slice(a, a + 4)

    @property
    def tau(self) -> slice:
        a = kernels.ARM0 + 2 * self.n + 4
        return slice(a, a + self.n)

    @property
    def tau_dot(self) -> slice:
        a = kernels.ARM0 + 3 * self.n + 4
        return slice(a, a + self.n)


FIELDS = ("p_W", "v_W", "quat", "w_B", "q", "q_dot", "omega", "tau", "tau_dot")


@dataclass(frozen=True)
class State:
    """A readable, immutable view of one state vector (copies; the hot path works on the vector)."""

    p_W: np.ndarray
    v_W: np.ndarray
    quat: np.ndarray
    w_B: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    tau_dot: np.ndarray

    @staticmethod
    def from_vector(x: np.ndarray) -> State:
        """Unpack a state vector."""
        x = np.asarray(x, dtype=float)
        n = (x.size - kernels.ARM0 - 4) // 4
        if x.ndim != 1 or kernels.state_size(n) != x.size or n < 1:
            raise ValueError(f"x: not a state vector (length {x.size})")
        lay = Layout(n)
        return State(**{f: x[getattr(lay, f)].copy() for f in FIELDS})

    def to_vector(self) -> np.ndarray:
        """Pack into a state vector."""
        lay = Layout(int(np.size(self.q)))
        x = np.empty(lay.size)
        for f in FIELDS:
            x[getattr(lay, f)] = getattr(self, f)
        return x

    @property
    def euler(self) -> np.ndarray:
        """3-2-1 Euler angles [phi, theta, psi] in rad (thesis frame), derived from the quaternion."""
        return euler_from_quat(self.quat)


def initial_state(model: Model, altitude: float = 10.0, on_ground: bool = False) -> np.ndarray:
    """The common initial condition: level, at rest, arm at q = 0, rotors at hover speed (spec: Integration).

    With on_ground, the base rests at landing-gear height with the rotors stopped.
    """
    lay = Layout(model.n_links)
    x = np.zeros(lay.size)
    x[lay.quat] = [1.0, 0.0, 0.0, 0.0]
    if on_ground:
        x[lay.p_W] = [0.0, 0.0, model.gear_h]
    else:
        if not np.isfinite(altitude) or altitude < model.gear_h:
            raise ValueError(f"altitude must be at least the gear height {model.gear_h} m, got {altitude}")
        x[lay.p_W] = [0.0, 0.0, altitude]
        x[lay.omega] = model.omega_hover
    return x
