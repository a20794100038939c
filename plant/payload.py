"""What the controller does not know: the thesis' additive moments Delta (Eq. 4.4) and a physical payload.

| symbol | meaning | unit | equation |
|---|---|---|---|
| Delta1 | [0.3 cos t, -0.2 sin(t/2), 0.05 sin(t/3)] | N m, body | 4.4 |
| Delta2 | [sin t, 0, 0] | N m, body | 4.4 |
| m_p | payload mass held at the end effector | kg | (beyond the thesis) |
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from plant.model import Model, spatial_inertia

#: An additive moment uncertainty: simulated time (s) -> moment on the body (N m, body frame, thesis axes).
Uncertainty = Callable[[float], np.ndarray]


def delta_none(t: float) -> np.ndarray:
    """No additive uncertainty."""
    return np.zeros(3)


def delta1(t: float) -> np.ndarray:
    """Delta1 of Eq. (4.4): an unknown payload under attitude control, N m."""
    return np.array([0.3 * math.cos(t), -0.2 * math.sin(t / 2.0), 0.05 * math.sin(t / 3.0)])


def delta2(t: float) -> np.ndarray:
    """Delta2 of Eq. (4.4): the arm stretched far out with a payload, N m."""
    return np.array([math.sin(t), 0.0, 0.0])


UNCERTAINTIES: dict[str, Uncertainty] = {"none": delta_none, "delta1": delta1, "delta2": delta2}


def scaled(delta: Uncertainty, k: float) -> Uncertainty:
    """k times an uncertainty (for stress tests beyond the thesis)."""
    return lambda t: k * delta(t)


@dataclass(frozen=True)
class Payload:
    """A rigid payload held at the end effector: mass, centre offset from the tip, inertia about its centre.

    offset and inertia are in the last link's frame. The controller's nominal model does not know it.
    """

    mass: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)    # principal moments about its centre, kg m^2

    def __post_init__(self) -> None:
        if not math.isfinite(self.mass) or self.mass < 0:
            raise ValueError(f"payload mass must be a finite non-negative number of kg, got {self.mass!r}")
        if len(self.offset) != 3 or not all(math.isfinite(v) for v in self.offset):
            raise ValueError(f"payload offset must be 3 finite numbers (m), got {self.offset!r}")
        if len(self.inertia) != 3 or not all(math.isfinite(v) and v >= 0 for v in self.inertia):
            raise ValueError(f"payload inertia must be 3 finite non-negative numbers (kg m^2), got {self.inertia!r}")

    def spatial_inertia(self, model: Model) -> np.ndarray:
        """6x6 spatial inertia about the last link's origin (the tip is at [L_N, 0, 0])."""
        c = np.array([model.link_length[-1], 0.0, 0.0]) + np.asarray(self.offset, dtype=float)
        return spatial_inertia(self.mass, c, np.diag(self.inertia))


@dataclass(frozen=True)
class PayloadSchedule:
    """When a payload is held: a list of [grab, release) intervals in simulated seconds."""

    payload: Payload
    intervals: tuple[tuple[float, float], ...] = field(default_factory=tuple)

    def held(self, t: float) -> bool:
        """Whether the payload is held at time t (s)."""
        return any(a <= t < b for a, b in self.intervals)


NO_PAYLOAD = np.zeros((6, 6))
NO_PAYLOAD.setflags(write=False)
