"""The plant's half of each named scenario: the uncertainty Delta(t) and the payload it carries (thesis Sec. 4.1).

Keyed by the same names as `fcu.scenarios` (the command profiles): "1".."7" (Tables 4.4-4.5) and "payload"
(beyond the thesis: a 0.3 kg point mass held at the end effector from t = 5 s to 15 s, no additive Delta),
"free" (nothing unknown: for flights from a ground tool), "demo" (the same, for the `gcs demo` profile flown
in-process), and the stress cases of the NN supervisor, far beyond
the thesis: "stress-10xd2" (10 Delta2), "stress-dstep" / "stress-dstep2" (Delta1 plus a step of [1, -1, 0.2] /
[2, -2, 0.4] N m at 5 s) and "stress-payload0" (the 0.3 kg payload held from t = 0). The plant must not import
fcu: the two halves meet only through the name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from plant.model import Model
from plant.payload import NO_PAYLOAD, Payload, PayloadSchedule, Uncertainty, delta1, delta2, scaled


@dataclass(frozen=True)
class PlantScenario:
    """What the plant adds to the nominal vehicle in one scenario.

    delta: additive body moment Delta(t) (N m, body, Eq. 4.4), or None. payload: what the end effector holds
    and when. With `grasp_by_gripper`, the payload is held while the fcu's gripper channel says hold (a flight
    from a ground tool); otherwise by the schedule's intervals of simulated time (a scripted experiment).
    """

    name: str
    description: str
    delta: Uncertainty | None = None
    payload: PayloadSchedule | None = None
    grasp_by_gripper: bool = False
    _inertia: dict = field(default_factory=dict, repr=False, compare=False)

    def payload_inertia(self, model: Model, t_us: int, gripper: bool = False) -> np.ndarray:
        """The 6x6 spatial inertia held at the end effector over the step starting at t_us (zeros: none)."""
        if self.payload is None:
            return NO_PAYLOAD
        held = gripper if self.grasp_by_gripper else self.payload.held(t_us * 1e-6)
        if not held:
            return NO_PAYLOAD
        key = id(model)
        I = self._inertia.get(key)
        if I is None:
            I = self.payload.payload.spatial_inertia(model)
            I.setflags(write=False)
            self._inertia[key] = I
        return I


@dataclass(frozen=True)
class Stepped:
    """An uncertainty plus a constant moment from t0_s on: base(t) + step (N m, body) for t >= t0_s."""

    base: Uncertainty
    t0_s: float
    step: tuple[float, float, float]

    def __call__(self, t: float) -> np.ndarray:
        d = self.base(t)
        return d + np.asarray(self.step) if t >= self.t0_s else d


PAYLOAD_MASS_KG = 0.3
PAYLOAD_HOLD_S = (5.0, 15.0)
STRESS_STEP_S = 5.0                        # s, when the step in Delta comes
STRESS_STEP_NM = (1.0, -1.0, 0.2)          # N m, body: the NN copes, the baseline alone does not
STRESS_STEP2_NM = (2.0, -2.0, 0.4)         # N m, body: beyond both controllers

SCENARIOS: dict[str, PlantScenario] = {
    "1": PlantScenario("1", "no uncertainty"),
    "2": PlantScenario("2", "no uncertainty"),
    "3": PlantScenario("3", "no uncertainty"),
    "4": PlantScenario("4", "Delta2 = [sin t, 0, 0] N m", delta=delta2),
    "5": PlantScenario("5", "Delta1 = [0.3 cos t, -0.2 sin(t/2), 0.05 sin(t/3)] N m", delta=delta1),
    "6": PlantScenario("6", "Delta1", delta=delta1),
    "7": PlantScenario("7", "Delta1", delta=delta1),
    "payload": PlantScenario(
        "payload", f"{PAYLOAD_MASS_KG} kg point mass at the end effector from {PAYLOAD_HOLD_S[0]:g} s to "
                   f"{PAYLOAD_HOLD_S[1]:g} s, no additive Delta",
        payload=PayloadSchedule(Payload(PAYLOAD_MASS_KG), (PAYLOAD_HOLD_S,))),
    "stress-10xd2": PlantScenario("stress-10xd2", "10 Delta2 = [10 sin t, 0, 0] N m (beyond the thesis)",
                                  delta=scaled(delta2, 10.0)),
    "stress-dstep": PlantScenario("stress-dstep", f"Delta1 plus a step of {STRESS_STEP_NM} N m at "
                                  f"{STRESS_STEP_S:g} s", delta=Stepped(delta1, STRESS_STEP_S, STRESS_STEP_NM)),
    "stress-dstep2": PlantScenario("stress-dstep2", f"Delta1 plus a step of {STRESS_STEP2_NM} N m at "
                                   f"{STRESS_STEP_S:g} s", delta=Stepped(delta1, STRESS_STEP_S, STRESS_STEP2_NM)),
    "stress-payload0": PlantScenario(
        "stress-payload0", f"{PAYLOAD_MASS_KG} kg point mass at the end effector from t = 0, no additive Delta",
        payload=PayloadSchedule(Payload(PAYLOAD_MASS_KG), ((0.0, math.inf),))),
    "free": PlantScenario("free", "nothing unknown; a gripper grasp picks up a 0.3 kg point mass",
                          payload=PayloadSchedule(Payload(PAYLOAD_MASS_KG)), grasp_by_gripper=True),
    "demo": PlantScenario("demo", "the gcs demo profile: nothing unknown; the gripper grasps a 0.3 kg point mass",
                          payload=PayloadSchedule(Payload(PAYLOAD_MASS_KG)), grasp_by_gripper=True),
}


def get(name: str) -> PlantScenario:
    """The plant scenario of that name, or a ValueError listing the known ones."""
    try:
        return SCENARIOS[str(name)]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
