"""The fcu's interpreter of scenario files: the controllers flown, their parameters, the command timeline (Table 4.6).

A scenario file (`plant.scenario_file`, FORMAT.md) resolves into a frozen flight; this module reads its fcu
sections (controllers, params, commands) into a `FlightScenario`: the parameter overrides each controller flies
with and the controller's `Target` at every control step, in the thesis' frame, radians, a function of the
simulated time t = time_us * 1e-6 only, so every path (in-process, the fcu process) flies the same experiment. The
plant reads the same file's vehicle, Delta and payload (`plant.scenarios`).

| file | fcu |
|---|---|
| `controllers` | each name's selecting parameters (`controller_params`: NN_ENABLE), flown in turn |
| `[params]`, `[params.<controller>]` | overrides, checked against the fcu's table (name, range) for every draw |
| `commands.thrust` | "hold": ALT_HOLD 1, "trim": ALT_HOLD 0 (the thesis' open-loop trim), a number: `Target.thrust` |
| `commands.filtered` | `Target.filtered`: through the command filter (SMC_TAU_F) or with the analytic derivatives |
| `commands.*` terms / setpoints | `Target.euler` (+ rates), `q`, `q_dot`, `gripper` |

A scripted experiment (one whose file commands anything) flies without the safety envelope (SAF_EN 0) unless its
[params] say otherwise. The shipped files keep today's names: "1".."7" (the thesis' cases: phi1 = 6 deg [sin t,
cos t, sin t] unfiltered with its analytic derivatives, phi2 = +-[6, 6, 0] deg every 8 s and phi3 = [10, 10, 0] deg
filtered; joint commands q1c = 30 deg sin(0.5 t), q2c = 20 deg sin(0.5 t); trim thrust), "payload", the stress
cases, "demo" (the `gcs demo` profile as a ground tool sends it) and "free".
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fcu import params as fparams
from fcu.target import Target
from plant import scenario_file as sf
from plant.suggest import did_you_mean


@dataclass(frozen=True)
class Controller:
    """One controller the fcu flies: adding one is one entry of `REGISTRY`."""

    name: str
    about: str                         # what a banner says of it
    params: tuple[tuple[str, float], ...]   # the parameters that select it (on top of the defaults)
    thesis: bool                       # the thesis. law (CTL_MODE 0): its own columns in the reproduce table


#: Every controller: NN_ENABLE selects the adaptive NN, CTL_MODE the attitude law (0 the thesis', 1 the robust
#: one of `fcu.robust`; the NN plays no part in the robust law).
REGISTRY: dict[str, Controller] = {c.name: c for c in (
    Controller("baseline", "the cascaded sliding-mode control alone, Sec. 3.1",
               (("NN_ENABLE", 0.0), ("CTL_MODE", 0.0)), thesis=True),
    Controller("adaptive", "the thesis' adaptive NN on the sliding-mode control, Sec. 3.3",
               (("NN_ENABLE", 1.0), ("CTL_MODE", 0.0)), thesis=True),
    Controller("robust", "the sliding-mode control on the whole AB model with a composite moment estimate",
               (("NN_ENABLE", 0.0), ("CTL_MODE", 1.0)), thesis=False),
)}
CONTROLLERS = tuple(REGISTRY)
THESIS_CONTROLLERS = tuple(n for n, c in REGISTRY.items() if c.thesis)
DEFAULT_CONTROLLER = "robust"        # what `gcs demo` and `gcs sitl` fly unless told otherwise
N_LINKS = 2                          # the fcu's nominal model: the thesis' 2-link arm


def describe(controller: str) -> str:
    """A controller as a banner names it: "adaptive (the thesis' adaptive NN on ..., Sec. 3.3)"."""
    return f"{controller} ({REGISTRY[controller].about})"


def controller_params(controller: str) -> dict[str, float]:
    """The parameters that select a controller (on top of the defaults)."""
    if controller not in REGISTRY:
        raise ValueError(f"unknown controller {controller!r}: one of {', '.join(REGISTRY)}")
    return dict(REGISTRY[controller].params)


def uses_nn(controller: str) -> bool:
    """Whether a controller flies the adaptive NN (its NN gains act)."""
    return controller_params(controller).get("NN_ENABLE") == 1.0


#: The shipped scenarios that fly a command profile ("free" has none: ground tools command it).
NAMES: tuple[str, ...] = tuple(n for n in sf.shipped_names() if n != "free")

#: The stress cases of the NN supervisor (not part of `gcs reproduce` by default).
STRESS_CASES = ("stress-10xd2", "stress-dstep", "stress-dstep2", "stress-payload0")

#: The cases `gcs reproduce` flies by default (the seven thesis cases and the payload case: 13 runs).
REPRODUCE_CASES = ("1", "2", "3", "4", "5", "6", "7", "payload")


@dataclass(frozen=True)
class FlightScenario:
    """The fcu's half of one resolved flight: the controllers, their parameters, the command timeline."""

    name: str
    controllers: tuple[str, ...]
    commands: sf.Commands
    thesis_rms_deg: dict[str, float]      # controller -> the thesis' RMS (Tables 4.7, 4.8): the file's [reference]
    duration_s: float                     # how long it is flown (s of simulated time; inf: no end)
    scenario: sf.Scenario = field(repr=False, compare=False)      # the whole resolved flight it came from

    @property
    def filtered(self) -> bool:
        """Whether the attitude command goes through the fcu's command filter."""
        return self.commands.filtered

    @property
    def alt_hold(self) -> bool:
        return self.commands.thrust == "hold"

    @property
    def thrust(self) -> float | None:
        """The collective thrust of the target (fraction of the maximum), or None: hold altitude or trim."""
        t = self.commands.thrust
        return None if isinstance(t, str) else float(t)

    def params(self, controller: str) -> dict[str, float]:
        """Parameter overrides this scenario flies `controller` with (on top of the defaults).

        Every controller of CONTROLLERS flies any scenario, listed in its file or not (one not listed with the
        file's common [params]); the file's `controllers` are the ones flown when none is named.
        """
        if controller not in REGISTRY:
            hint = did_you_mean(controller, list(REGISTRY))
            raise ValueError(f"unknown controller {controller!r}" + (f"; {hint}" if hint else "")
                             + f" (the fcu flies: {', '.join(REGISTRY)})")
        p = dict(controller_params(controller))
        if self.thrust is None:
            p["ALT_HOLD"] = 1.0 if self.alt_hold else 0.0
        if self.commands.scripted:
            p["SAF_EN"] = 0.0                  # a scripted experiment flies without the safety envelope
        p.update(self.scenario.params_for(controller) if controller in self.controllers
                 else dict(self.scenario.params))          # one not listed: the file's common [params]
        return p

    def gamma(self, controller: str) -> float | None:
        """gamma_w of the NN (Table 4.6) when `controller` flies the NN with it set; None otherwise."""
        g = self.params(controller).get("NN_GAMMA_W")
        return g if g is not None and uses_nn(controller) else None

    def raw_command(self, time_us: int) -> np.ndarray:
        """The raw (unfiltered) Euler command at time_us (rad): what the score is taken against."""
        return np.array(self.commands.euler_value(time_us * 1e-6))

    def joint_command(self, time_us: int) -> np.ndarray:
        """The joint targets at time_us (rad)."""
        return np.array(self.commands.joint_command(time_us * 1e-6)[0])

    def target(self, time_us: int) -> Target:
        """The controller's target at time_us (thesis frame, rad)."""
        c = self.commands
        t = time_us * 1e-6
        q, qd = c.joint_command(t)
        grip = c.gripper_command(t)
        qd_arr = np.zeros(len(q)) if c.setpoints else np.array(qd)
        if self.filtered:                          # the filter supplies the derivatives: the value alone
            return Target(euler=np.array(c.euler_value(t)), filtered=True, thrust=self.thrust, q=np.array(q),
                          q_dot=qd_arr, gripper=grip)
        e, ed, edd = c.euler_command(t)
        return Target(euler=np.array(e), filtered=False, euler_dot=np.array(ed), euler_ddot=np.array(edd),
                      thrust=self.thrust, q=np.array(q), q_dot=qd_arr, gripper=grip)


def _refusal(p: fparams.ParamDef, value: float) -> str | None:
    """Why the fcu refuses value for parameter p (its PARAM_SET check), or None."""
    try:
        fparams.check(p, value)
    except ValueError as exc:
        return str(exc).removeprefix(f"{p.name}: ").removesuffix(" -")
    return None


def _param_problem(path: str, name: str, value: Any) -> str | None:
    """What is wrong with one [params] entry for the fcu (unknown name, a value or a draw it refuses), or None."""
    p = fparams.BY_NAME.get(name)
    if p is None:
        hint = did_you_mean(name, fparams.BY_NAME, quote='"')
        return (f"{path}: unknown parameter" + (f"; {hint}" if hint else "")
                + " (the fcu's parameters: `gcs param list`)")
    if not isinstance(value, sf.Dist):
        why = _refusal(p, value)
        return None if why is None else f"{path}: {why}"
    for v in (*(value.args if value.kind == "choice" else (value.lo, value.hi)), value.nominal):
        why = "not a number" if isinstance(v, str) else _refusal(p, v)
        if why is not None:
            shown = v if isinstance(v, str) else f"{v:g}"
            return f"{path}: {value.describe()} can draw {shown}, which the fcu refuses: {why}"
    return None


def check(file: sf.ScenarioFile) -> None:
    """What the fcu refuses in a parsed file (ScenarioError, one line): unknown controllers, unknown parameters or
    values out of their range for some draw, an arm the fcu's nominal model does not have."""
    for i, c in enumerate(file.controllers):
        if c not in REGISTRY:
            hint = did_you_mean(c, list(REGISTRY), quote='"')
            raise sf.ScenarioError(f'{file.source}: controllers[{i}]: unknown controller "{c}"'
                                   + (f"; {hint}" if hint else "")
                                   + f" (the fcu flies: {', '.join(REGISTRY)})")
    spec = file.spec
    entries = [(f"params.{k}", k, v) for k, v in spec["params"].items()]
    entries += [(f"params.{c}.{k}", k, v) for c, tbl in spec["controller_params"].items() for k, v in tbl.items()]
    for path, name, value in entries:
        if (problem := _param_problem(path, name, value)) is not None:
            raise sf.ScenarioError(f"{file.source}: {problem}")
    n = len(spec["vehicle"]["link_mass"])
    if n != N_LINKS:
        raise sf.ScenarioError(f"{file.source}: vehicle.link_mass: the fcu flies the thesis' {N_LINKS}-link arm (its "
                               f"nominal model), this vehicle has {n} links")


def of(s: sf.Scenario) -> FlightScenario:
    """The fcu's half of a resolved flight (`ScenarioFile.sample(k)`; check the file with `check` first)."""
    return FlightScenario(s.name, s.controllers, s.commands, dict(s.reference), float(s.duration), s)


def load_file(name_or_path: str | Path) -> sf.ScenarioFile:
    """A shipped scenario (by name) or a scenario file, parsed and checked for the fcu (ScenarioError if not)."""
    f = sf.load(sf.resolve(name_or_path))
    check(f)
    return f


def load(name_or_path: str | Path, sample: int | None = None) -> FlightScenario:
    """The fcu's half of sample `sample` (None: the nominal flight) of a shipped scenario or a scenario file."""
    if sample is None and not isinstance(name_or_path, Path) and str(name_or_path) in sf.shipped_names():
        return get(str(name_or_path))
    return of(load_file(name_or_path).sample(sample))


@functools.cache
def get(name: str) -> FlightScenario:
    """A shipped scenario's fcu half by name ("1".."7", "payload", ...), nominal; ValueError listing the known
    names if there is none (`plant.scenario_file.ScenarioError`)."""
    return of(load_file(sf.shipped(str(name))).nominal())


def ground_steps(name: str, steps: tuple[tuple[float, Any, Any, Any], ...],
                 controllers: tuple[str, ...] = ("adaptive", "baseline")) -> FlightScenario:
    """A scenario replaying ground steps, written as a scenario file and read as any other.

    steps: (sim time s, roll pitch yaw deg as a ground tool sends them (NED/FRD) or None, joint targets deg or
    None, gripper held or None); None keeps what is in force. Filtered, altitude held, no end (give sim.run a
    duration); its plant half is "free"'s (nothing unknown).
    """
    merged: list[list[Any]] = []                   # steps at the same time: one setpoint, the later ones winning
    for t, rpy, joints, grip in steps:
        if merged and merged[-1][0] == t:
            last = merged[-1]
            merged[-1] = [t, rpy if rpy is not None else last[1], joints if joints is not None else last[2],
                          grip if grip is not None else last[3]]
        else:
            merged.append([t, rpy, joints, grip])

    def num(v: float) -> str:
        return repr(float(v))
    toml_name = re.sub(r"[^A-Za-z0-9_.+-]", "_", name).lstrip("_.+-") or "steps"
    lines = [f"name = {json.dumps(toml_name)}", 'duration = "inf"',
             f"controllers = {json.dumps(list(controllers))}", "[commands]", 'frame = "mavlink"', "filtered = true",
             'thrust = "hold"']
    for t, rpy, joints, grip in merged:
        lines += ["[[commands.setpoints]]", f"at = {num(t)}"]
        if rpy is not None:
            lines.append(f"rpy_deg = [{', '.join(num(v) for v in rpy)}]")
        if joints is not None:
            lines.append(f"joints_deg = [{', '.join(num(v) for v in joints)}]")
        if grip is not None:
            lines.append(f"gripper = {'true' if grip else 'false'}")
    f = sf.loads("\n".join(lines) + "\n", f"<ground steps {name}>")
    check(f)
    return of(f.nominal())
