"""The plant side of one lockstep step, without I/O: measure the state, apply the fcu's answer, integrate.

The process shell (`plant.cli`) moves the bytes; this holds the state and the counters, and calls only the
contract's rounding (`plant.hil`) and the validated physics (`plant.dynamics`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant import dynamics, kernels
from plant.hil import Measurement, decode_controls, measure
from plant.model import Model
from plant.payload import NO_PAYLOAD
from plant.scenarios import PlantScenario
from plant.state import Layout


@dataclass
class PlantCounters:
    """What the plant reports: steps, saturations, ground events."""

    steps: int = 0
    sat_rotor: int = 0          # rotor commands clipped (per rotor, per step)
    sat_joint: int = 0          # joint torque commands clipped (per joint, per step)
    vel_saturated: int = 0      # int16 cm/s velocity components that saturated on the wire
    touchdowns: int = 0
    liftoffs: int = 0


class PlantCore:
    """State, time and scenario of the simulated vehicle; one `advance` per fcu answer.

    scenario: the plant's half of a named scenario (plant.scenarios): its uncertainty Delta(t) and the payload,
    held by schedule or while the gripper channel says hold. The step is `plant.dynamics.Plant`'s, the same
    arithmetic the in-process path (gcs.sim) uses.
    """

    def __init__(self, model: Model, x0: np.ndarray, scenario: PlantScenario, ground: bool = True) -> None:
        self.model = model
        self.lay = Layout(model.n_links)
        self.x = np.array(x0, dtype=float)
        self.t_us = 0
        self.scenario = scenario
        self.plant = dynamics.Plant(model, scenario.delta, ground)
        self.holding = False
        self.contact = False
        self.counters = PlantCounters()
        self._dt = dynamics.DT_US * 1e-6
        self._accel_B = np.empty(3)             # accelerometer reading at rest to start: a_W = 0
        kernels.specific_force(self.x, self.x, self._dt, model.g, self._accel_B)

    def measurement(self) -> Measurement:
        """What the fcu receives for the current step (the contract's one rounding); call once per step."""
        m = measure(self.x, self.t_us, self.model.n_links, self._accel_B)
        self.counters.vel_saturated += m.vel_saturated
        return m

    def advance(self, controls: np.ndarray) -> dynamics.StepResult:
        """Integrate from t_k to t_k+1 with the fcu's float32 controls held; returns the step's result."""
        omega_c, tau_c, grip = decode_controls(controls, self.model.n_links)
        I_p = self.scenario.payload_inertia(self.model, self.t_us, grip)
        self.holding = I_p is not NO_PAYLOAD
        r = self.plant.step(self.x, omega_c, tau_c, self.t_us, I_p)
        c = self.counters
        c.steps += 1
        c.sat_rotor += r.sat_rotor
        c.sat_joint += r.sat_joint
        if r.contact and not self.contact:
            c.touchdowns += 1
        elif self.contact and not r.contact:
            c.liftoffs += 1
        self.contact = r.contact
        # accelerometer: R_WB^T (a_W - g_W), a_W the step's mean acceleration (v_k+1 - v_k) / dt
        kernels.specific_force(r.x, self.x, self._dt, self.model.g, self._accel_B)
        self.x = r.x
        self.t_us += dynamics.DT_US
        return r
