"""Test helper: drive the vehicle in-process (plant core + fcu core + the ground side's pre-arm checks) through a
sequence of actions, and check a trajectory for the physical properties (stops, ground, energy, chatter).

Actions: ("fly", s, roll, pitch, q1, q2) a target held s seconds (degrees), ("wait", s), ("disarm",) forced,
("arm",) through the ground side's pre-arm checks, ("reset",) the vehicle reset (start state).
"""

from __future__ import annotations

import math

import numpy as np
import pinref

from fcu import controller as ctl
from fcu.ground.core import Ground
from fcu.ground.streams import Telemetry
from fcu.params import gains_from_params
from fcu.target import Target
from plant.model import Model, default_model
from plant.scenarios import PlantScenario
from plant.sim.lockstep import PlantCore
from plant.state import Layout, initial_state

DT = 0.0025
MOTORS_OFF_S = 0.5        # after this long disarmed the rotors (41 ms) and joint torques (150 rad/s) are spent


class Session:
    """One in-process vehicle, started hovering at `altitude`; `run(actions)` flies them and records every step."""

    def __init__(self, altitude: float, model: Model | None = None) -> None:
        self.model = model or default_model()
        self.core = PlantCore(self.model, initial_state(self.model, altitude), PlantScenario("phys", "property"))
        self.ctl = ctl.Controller(gains_from_params({}))
        self.ground = Ground(armed=True, hil_up=True)
        self.target = Target(euler=np.zeros(3), q=np.zeros(2))
        self.armed = True
        self.X: list[np.ndarray] = []
        self.armed_rows: list[bool] = []
        self.contact_rows: list[bool] = []
        self.controls: list[np.ndarray] = []
        self.refused: list[str] = []
        self.resets: list[int] = []           # rows whose state a vehicle reset put there (x0), not the physics

    def step(self) -> None:
        c = self.core
        self.X.append(c.x.copy())
        self.armed_rows.append(self.armed)
        meas = c.measurement()
        out, diag, controls, core = self.ctl.wire_step(meas, self.target, self.armed)
        self.ground.scheduler.last = Telemetry(meas.time_us, meas, core[:4], out.omega_c, out.tau_c, np.zeros(3), 0.0)
        if diag.cut_tripped:
            self.armed = False
        self.controls.append(controls)
        c.advance(controls)
        self.contact_rows.append(c.contact)

    def run(self, actions: list[tuple]) -> Session:
        for a in actions:
            kind = a[0]
            if kind == "fly":
                _, s, roll, pitch, q1, q2 = a
                self.target = Target(euler=np.radians([roll, pitch, 0.0]), q=np.radians([q1, q2]))
                self._for(s)
            elif kind == "wait":
                self._for(a[1])
            elif kind == "disarm":
                self.armed = False
            elif kind == "arm" and not self.armed:
                why = self.ground.prearm_failure()
                if why is None:
                    self.armed = True
                else:
                    self.refused.append(why[1])
            elif kind == "reset":
                self.resets.append(len(self.X))
                self.core.reset_to_start()
                self.ctl.reset()
                self.target = Target(euler=np.zeros(3), q=np.zeros(2))
                self.armed = True
        self.X.append(self.core.x.copy())
        return self

    def _for(self, s: float) -> None:
        for _ in range(int(round(s / DT))):
            self.step()


def check_physical(model: Model, X: np.ndarray, armed: np.ndarray, contact: np.ndarray,
                   resets: list[int] | tuple[int, ...] = ()) -> dict[str, float]:
    """Assert the physical properties of a trajectory (rows X[k], armed over step k, contact after it; resets: the
    rows a vehicle reset put in place, where a stretch of physics ends) and return the figures: every value finite,
    |q_i| within the stops, with the motors off (disarmed >= MOTORS_OFF_S) the energy never more than 1e-6 J above
    its value up to 1 s earlier, and at rest at most one touchdown / lift-off pair per second."""
    lay = Layout(model.n_links)
    assert np.all(np.isfinite(X)), "a non-finite state"
    qmax = float(np.max(np.abs(X[:, lay.q])))
    assert qmax <= model.q_stop + 1e-9, f"joint at {math.degrees(qmax):.3f} deg beyond the stop"
    off_steps = int(round(MOTORS_OFF_S / DT))
    w = int(round(1.0 / DT))
    pm, pd = pinref.build(model)
    worst_rise, worst_pairs = 0.0, 0
    K = len(armed)
    k = 0
    while k < K:
        if armed[k]:
            k += 1
            continue
        j = k
        while j < K and not armed[j]:
            j += 1
            if j in resets:                          # X[j] is the start state again: the stretch ends at X[j-1]
                break
        end = j - 1 if j in resets else j
        # disarmed from step k: the motors are off from k + off_steps; the physics' states X[k+off .. end]
        a = k + off_steps
        if end - a >= 2:
            j = end
            E = np.array([pinref.energy(model, X[i], pm, pd) for i in range(a, j + 1)])
            for i in range(1, len(E)):
                worst_rise = max(worst_rise, E[i] - E[max(0, i - w):i].min())
            speed = np.max(np.abs(np.hstack([X[a:j + 1, lay.v_W], X[a:j + 1, lay.w_B], X[a:j + 1, lay.q_dot]])),
                           axis=1)
            rest = speed < 1e-3
            c = np.asarray(contact[a:j], dtype=int)
            for i in range(0, max(len(c) - w, 1)):
                seg = slice(i, i + w)
                if rest[i:i + w].all():
                    worst_pairs = max(worst_pairs, int(np.count_nonzero(np.diff(c[seg]) != 0)))
        k = max(end + 1, k + 1)
    assert worst_rise <= 1e-6, f"energy with the motors off rose {worst_rise:.3e} J within 1 s"
    assert worst_pairs <= 2, f"{worst_pairs} contact changes within 1 s at rest"
    return {"q_max_deg": math.degrees(qmax), "energy_rise_J": worst_rise, "contact_changes_at_rest": worst_pairs}
