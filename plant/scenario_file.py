"""Scenario files: parse and validate the TOML experiment format (version 1) into frozen, seeded flights.

A scenario file says everything one experiment is: which controllers fly it and with which parameters, the
vehicle (the plant's, never the fcu's nominal model), the initial condition, the command timeline, the unknown
moment Delta(t), the payload, realism switches, scoring and pass criteria. This module is pure data: it reads the
file, checks every key (unknown keys are errors, with a "did you mean"), and resolves it into a frozen dataclass
tree of plain Python values, with pure evaluators for the command and Delta timelines. The plant interprets the
vehicle / initial / delta / payload / realism sections, the fcu the controllers / params / commands sections; the
parser knows neither (it imports nothing from fcu/ or gcs/, and no numba, pymavlink or rerun).

API
---
- `load(path) -> ScenarioFile`, `loads(text, source="<string>") -> ScenarioFile`: parse and validate. Every problem
  raises `ScenarioError` (a ValueError) whose message is one line: file, key path, what was expected, e.g.
  ``payload.toml: payload.mass: expected a number of kg >= 0 or a distribution, got "heavy"``.
- `ScenarioFile`: `tree` (the parsed, validated TOML), `content_hash` (sha256 of the file's bytes, hex), `source`,
  `name`, `seed`, `distributions` (key path -> `Dist`), `sample(k) -> Scenario` and `nominal()`.
- `sample(None)` is the nominal flight (every distribution at its nominal); `sample(k)`, k >= 0, draws each
  distributed number from `np.random.default_rng([seed, k, stable_hash(key_path)])`: the same (file, k) is the
  same flight on any machine, and a key's draw does not depend on which other keys exist or in what order.
- `Scenario` (frozen): `vehicle`, `initial`, `commands`, `delta`, `payload`, `realism`, `score`, `criteria`,
  `reference`, `params_for(controller)`, `sampled` (key path -> the value it took: drawn, or its nominal for
  sample None), `meta()`; helpers `commands.mode` / `scripted`, `vehicle.is_thesis`, `initial.is_default`,
  `delta.empty`, `realism.active(part)`, `criteria.for_controller(c)`.
- Evaluators: `Scenario.commands.euler_command(t)` -> (value, rate, accel) 3-tuples, thesis frame, rad;
  `commands.joint_command(t)` -> (q, q_dot); `commands.gripper_command(t)` -> bool; `Scenario.delta.value(t)` ->
  3-tuple (N m, body) and `delta(t)` -> numpy array (a drop-in `plant.payload.Uncertainty`); `payload.held_at(t)`.
- `shipped(name) -> Path`, `shipped_names()`, `resolve(name_or_path) -> Path`: the files in plant/scenario_files
  ("5" or "case5", "payload", ...; a shipped name wins over a file of the same name: write ./demo for the file).

The format, version 1 (plant/scenario_files/FORMAT.md has the same with examples)
--------------------------------------------------------------------------------
Units: s, m, kg, N m, rad/s; angles a person types are in degrees (keys say `_deg`). N = the number of arm links
(len(vehicle.link_mass), 2 for the thesis' vehicle). "number" means a TOML integer or float, finite; any number
marked (d) may instead be a distribution.

Top level:

| key | type, unit | default | range / notes |
|---|---|---|---|
| format | integer | 1 | must be 1 (FORMAT_VERSION) |
| name | string | required | [A-Za-z0-9][A-Za-z0-9_.+-]*: the scenario's key in outputs |
| description | string | "" | |
| duration | s | 20 | > 0, or "inf" (no end: gcs sitl) |
| seed | integer | 0 | >= 0: the seed of every draw (distributions, noise) |

`controllers`: a list of controller names (lower case: [a-z][a-z0-9_-]*, no repeats, default ["baseline"]), each
flown in turn; the first is the default one. The names are data: the fcu knows which exist (`fcu.scenarios`).

`[params]`: `NAME = number (d)` controller parameter overrides for every controller; `[params.<controller>]` the
same for one flown controller (it wins). NAME: [A-Z0-9_]+, <= 16 chars (the fcu checks that it exists and its
range). NN_ENABLE and ALT_HOLD are not accepted: `controllers` and `commands.thrust` say them.

`[vehicle]` (the plant only; the fcu's nominal model stays the thesis' vehicle):

| key | unit | default | range |
|---|---|---|---|
| mass_scale (d) | - | 1 | > 0, factor on the body mass m_b |
| inertia_scale (d) | 3 x - | [1, 1, 1] | each > 0, per-axis factor on I_b |
| link_mass (d) | N x kg | [0.1, 0.1] | each > 0, 1-8 links |
| link_length (d) | N x m | [0.5, 0.5] | each > 0, as many as link_mass |
| rotor_time_constant_scale (d) | - | 1 | > 0, factor on the rotor lag tau = I_r / k_i |
| omega_max (d) | rad/s | 1600 | > 0, largest rotor speed |

`[initial]`:

| key | unit | default | range |
|---|---|---|---|
| altitude (d) | m | 10 | >= 1.1 (gear height); not with on_ground |
| euler_deg (d) | 3 x deg | [0, 0, 0] | thesis frame; roll, yaw in [-180, 180], pitch in (-90, 90) |
| rates (d) | 3 x rad/s | [0, 0, 0] | body frame (thesis) |
| joints_deg (d) | N x deg | zeros | each in [-180, 180] |
| on_ground | bool | false | at rest on the gear, rotors stopped |

`[commands]`: `frame` "thesis" (world z up, body z up) or "mavlink" (NED/FRD, aerospace roll / pitch / yaw as a
ground tool sends them; default "thesis"), `filtered` (bool, default true: the attitude goes through the fcu's
first-order command filter; false: used as given with the analytic rate and acceleration), `thrust` "hold"
(altitude hold), "trim" (the thesis' open-loop trim) or a number in [0, 1] (d, fraction of maximum thrust;
a `choice` may mix numbers, "hold" and "trim"), default "hold". Then EITHER per-channel sums of terms:
`[[commands.roll]]`, `[[commands.pitch]]`, `[[commands.yaw]]`, `[[commands.q1]]` .. `[[commands.qN]]` (joint
angles; q1, q2 for the thesis' arm), each entry a term with `kind`:

| kind | keys (all (d) but kind) | value of the term at t |
|---|---|---|
| const | deg | deg |
| step | deg, at (s >= 0) | deg for t >= at (nothing before) |
| ramp | deg_per_s = r, from (s >= 0, default 0), to (s > from, optional) | r (t - from) from `from`, held after `to` |
| sine | amplitude_deg, omega (rad/s > 0 or "p/q"), phase (rad, default 0) | A sin(omega t + phase) |
| cosine | as sine | A cos(omega t + phase) |
| square | amplitude_deg, period (s > 0), duty (in (0, 1), default 0.5) | A if (t mod period) < duty period, else -A |

and `[[commands.gripper]]` entries `{at = s, hold = bool}` (strictly increasing at; open before the first);
OR (not both) `[[commands.setpoints]]`: `at` (s >= 0, strictly increasing), any of `rpy_deg` (3 x deg, (d), in
`frame`; pitch in [-90, 90]), `joints_deg` (N x deg, (d)), `gripper` (bool) and a `note` (string): what a user
sends at that time; each replaces what it names; before the first: level, arm at 0, gripper open.

`[delta]`: the unknown additive moment on the body (N m, thesis body frame x fwd, y left, z up): `[[delta.x]]`,
`[[delta.y]]`, `[[delta.z]]`, terms with `kind` const (`nm`), step (`nm`, `at`), sine / cosine (`amplitude_nm`,
`omega`, `phase`), noise (`rms_nm` >= 0, `cutoff_hz` > 0, `terms` integer 1-4096, default 32: a sum of `terms`
sinusoids of amplitude rms sqrt(2/terms), frequencies uniform in [0, cutoff_hz) and phases uniform in [0, 2 pi),
drawn from `np.random.default_rng([seed, k, stable_hash(path)])` with path e.g. "delta.x[2]" and k the sample
index or NOMINAL_STREAM for the nominal flight: deterministic in t, so it can be evaluated at RK4 sub-times).

`[payload]` (held at the end effector; the fcu does not know it): `mass` (d, kg >= 0, required), `offset` (d,
3 x m, last link's frame, default 0), `inertia` (d, 3 x kg m^2 >= 0, principal, about its centre, default 0), and
exactly one of `held = [[t0, t1], ...]` (s, 0 <= t0 < t1, t1 may be "inf", in increasing order, not overlapping)
or `by_gripper = true` (held while the fcu's gripper channel says hold).

`[realism]` (placeholders: parsed and checked, the physics comes later; `plant.scenarios` refuses a part that
acts): `enabled` (bool, default false: the master
switch; must be written when a sub-table is given), `[realism.drag]` `enabled` (bool, default true), `c_lin`
(d, N s/m >= 0, default 0), `c_quad` (d, N s^2/m^2 >= 0, default 0), `rotor_drag` (d, N s/m per rad/s >= 0,
default 0); `[realism.wind]` `enabled`, `steady_ned` (d, 3 x m/s, default 0), `turbulence` "none" | "light" |
"moderate" | "severe" (a `choice` allowed, default "none"), `w20` (d, m/s >= 0, wind at 20 ft; default by level:
0, 7.7, 15.4, 23.1 = MIL-F-8785C's 15 / 30 / 45 kt); `[realism.noise]` `enabled`, `scale` (d, >= 0, default 1:
factor on the default sensor noise densities); `[[realism.faults.rotor]]` `rotor` (integer 1-4, a `choice`
allowed), `at` (d, s >= 0, default 0), `efficiency` (d, in [0, 1], default 1), `delay_steps` (integer >= 0,
a `choice` allowed, default 0); at least one of efficiency / delay_steps.

`[score]`: `against` "raw" (default) or "filtered" (the command the loops tracked), `window = [t0, t1]` (s,
0 <= t0 < t1 <= duration, default the whole flight). `[pass]`: `rms_deg_max` (deg > 0), `max_err_deg_max`
(deg > 0), `no_fallback` (bool: the NN never switched off), `holds` (bool: the flight holds to the end: no
divergence stop, no ground strike); `[pass.<controller>]` the same for one flown controller (it wins).
`[reference]`: `<controller> = rms_deg` (> 0): the thesis' RMS (Tables 4.7, 4.8) for comparison only.

Distributions (d): `{uniform = [a, b]}` (a < b), `{normal = [mu, sigma]}` (sigma >= 0, optional `min` / `max`
clipping, required on the bounded side(s) of a key with a range), `{choice = [x1, x2, ...]}` (numbers, or strings
where the key takes strings); each with an optional `nominal` (default: the midpoint, the mean, the first
choice). Bounds, min / max, choices and nominal must all satisfy the key's own range; an integer key takes only a
choice. Cross-key constraints (t0 < t1, from < to, increasing times) must hold for every possible draw, and every
event time (a step's or fault's `at`, a ramp's `from`, a setpoint, a gripper step, a grasp's t0) must lie before
the end of the flight (else it would never act).

Bit-exactness (why the evaluators are written as they are): the shipped thesis files reproduce today's
`fcu.scenarios.euler_command` / `joint_command` and `plant.payload.delta1` / `delta2` to the last bit. A degree
amplitude is converted once with math.radians; a harmonic term is `A * math.sin(omega * t + phase)` (omega = 1.0,
phase = 0.0 gives exactly `A * math.sin(t)`), its derivatives `(A * omega) * math.cos(...)` and
`-(A * omega * omega) * math.sin(...)`; omega written as the string "p/q" computes the argument as
`(p * t) / q + phase`, because `t / 3.0` (Delta1's z) is not always `t * (1 / 3)` (division by 2.0 is, so
Delta1's y is written omega = 0.5); a channel is the sum of its terms in file order, starting from the first
contributing term, and a step (ramp) before its time contributes nothing, so `base + step` for t < t0 is `base`
exactly, also for -0.0; a channel without terms is 0.0; square is `A if (t % period) < duty * period else -A`.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from plant.params import VALUES
from plant.suggest import did_you_mean

if sys.version_info >= (3, 11):
    import tomllib
else:                                       # Python 3.10: the same parser, as a package (pyproject: tomli)
    import tomli as tomllib

FORMAT_VERSION = 1
GEAR_H_M = VALUES["gear_h"]                 # m, the lowest base altitude
MAX_LINKS = 8
NOMINAL_STREAM = 2 ** 64 - 1                # the stream index of the nominal flight's noise (never a sample index)
MAX_SAMPLE = 2 ** 63 - 1
SCENARIO_DIR = Path(__file__).resolve().parent / "scenario_files"

#: Parameters the file does not set directly, and the key that says them.
RESERVED_PARAMS = {"NN_ENABLE": "controllers (the controller flown sets it)", "ALT_HOLD": "commands.thrust"}
TURBULENCE_W20 = {"none": 0.0, "light": 7.7, "moderate": 15.4, "severe": 23.1}    # m/s (15, 30, 45 kt)

# -- the keys of every table (the validators use these; FORMAT.md documents each) --------------------------------
TOP_KEYS = ("format", "name", "description", "duration", "seed", "controllers", "params", "vehicle", "initial",
            "commands", "delta", "payload", "realism", "score", "pass", "reference")
VEHICLE_KEYS = ("mass_scale", "inertia_scale", "link_mass", "link_length", "rotor_time_constant_scale", "omega_max")
INITIAL_KEYS = ("altitude", "euler_deg", "rates", "joints_deg", "on_ground")
COMMANDS_KEYS = ("frame", "filtered", "thrust", "roll", "pitch", "yaw", "gripper", "setpoints")  # + q1 .. qN
COMMAND_TERMS: dict[str, tuple[str, ...]] = {
    "const": ("deg",),
    "step": ("deg", "at"),
    "ramp": ("deg_per_s", "from", "to"),
    "sine": ("amplitude_deg", "omega", "phase"),
    "cosine": ("amplitude_deg", "omega", "phase"),
    "square": ("amplitude_deg", "period", "duty"),
}
DELTA_TERMS: dict[str, tuple[str, ...]] = {
    "const": ("nm",),
    "step": ("nm", "at"),
    "sine": ("amplitude_nm", "omega", "phase"),
    "cosine": ("amplitude_nm", "omega", "phase"),
    "noise": ("rms_nm", "cutoff_hz", "terms"),
}
_REQUIRED = {"const": 1, "step": 2, "ramp": 1, "sine": 2, "cosine": 2, "square": 2, "noise": 2}  # leading keys
GRIPPER_KEYS = ("at", "hold")
SETPOINT_KEYS = ("at", "rpy_deg", "joints_deg", "gripper", "note")
DELTA_KEYS = ("x", "y", "z")
PAYLOAD_KEYS = ("mass", "offset", "inertia", "held", "by_gripper")
REALISM_KEYS = ("enabled", "drag", "wind", "noise", "faults")
DRAG_KEYS = ("enabled", "c_lin", "c_quad", "rotor_drag")
WIND_KEYS = ("enabled", "steady_ned", "turbulence", "w20")
NOISE_KEYS = ("enabled", "scale")
FAULTS_KEYS = ("rotor",)
ROTOR_FAULT_KEYS = ("rotor", "at", "efficiency", "delay_steps")
SCORE_KEYS = ("against", "window")
PASS_KEYS = ("rms_deg_max", "max_err_deg_max", "no_fallback", "holds")
DIST_KEYS = ("uniform", "normal", "choice", "nominal", "min", "max")
FRAMES = ("thesis", "mavlink")
THRUST_MODES = ("hold", "trim")
TURBULENCE = tuple(TURBULENCE_W20)
SCORE_AGAINST = ("raw", "filtered")

_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*\Z")
_PARAM_RE = re.compile(r"[A-Z0-9_]+\Z")
_CONTROLLER_RE = re.compile(r"[a-z][a-z0-9_-]*\Z")
_FRAC_RE = re.compile(r"\s*(\d+(?:\.\d*)?)\s*/\s*(\d+(?:\.\d*)?)\s*\Z")
_BARE_KEY_RE = re.compile(r"[A-Za-z0-9_-]+\Z")
_DIST_HELP = ("a distribution is {uniform = [a, b]}, {normal = [mu, sigma]} or {choice = [...]}, with optional "
              "nominal (and min, max for normal)")


class ScenarioError(ValueError):
    """A scenario file that cannot be flown: one line naming the file, the key path and what was expected."""


# == key specifications ==========================================================================================

@dataclass(frozen=True)
class Num:
    """What a number key accepts: unit, range (open or closed ends), integer or not, distribution or not."""

    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    dist: bool = True
    inf_ok: bool = False                    # the string "inf" (+infinity) is accepted

    def ok(self, v: float) -> bool:
        """Whether v satisfies the key's range."""
        if self.inf_ok and v == math.inf:
            return True
        if not math.isfinite(v):
            return False
        if v < self.lo or (self.lo_open and v == self.lo):
            return False
        return not (v > self.hi or (self.hi_open and v == self.hi))

    @property
    def has_range(self) -> bool:
        return self.lo > -math.inf or self.hi < math.inf

    def what(self) -> str:
        """'a number of kg >= 0', 'an integer in [1, 4]', ...: what a plain value must be."""
        s = "an integer" if self.integer else "a number"
        if self.unit:
            s += f" of {self.unit}"
        if self.lo > -math.inf and self.hi < math.inf:
            s += f" in {'(' if self.lo_open else '['}{_n(self.lo)}, {_n(self.hi)}{')' if self.hi_open else ']'}"
        elif self.lo > -math.inf:
            s += f" {'>' if self.lo_open else '>='} {_n(self.lo)}"
        elif self.hi < math.inf:
            s += f" {'<' if self.hi_open else '<='} {_n(self.hi)}"
        if self.inf_ok:
            s += ' or "inf"'
        return s

    def expected(self) -> str:
        """what() plus the distributions the key takes."""
        if not self.dist:
            return self.what()
        return self.what() + (" or a {choice = [...]}" if self.integer else " or a distribution")


_ANY = Num()
_S = Num("s", lo=0.0)
_DEG = Num("deg")

#: The range of a term's key (its level or amplitude, not listed: a number of the channel's unit; omega: `omega`).
_TERM_KEYS: dict[str, Num] = {
    "at": _S, "from": _S, "to": _S, "period": Num("s", lo=0.0, lo_open=True),
    "duty": Num(lo=0.0, hi=1.0, lo_open=True, hi_open=True), "phase": Num("rad"), "rms_nm": Num("N m", lo=0.0),
    "cutoff_hz": Num("Hz", lo=0.0, lo_open=True), "terms": Num(lo=1, hi=4096, integer=True, dist=False),
    "deg_per_s": Num("deg/s"),
}


def _n(x: float) -> str:
    """A number as a person writes it: 0, 0.5, 1e-06, inf."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x) if isinstance(x, float) else str(x)


def _key(k: str) -> str:
    return k if _BARE_KEY_RE.match(k) else json.dumps(k, ensure_ascii=False)


def _join(path: str, k: str) -> str:
    return f"{path}.{_key(k)}" if path else _key(k)


def _show(v: Any, limit: int = 80) -> str:
    """A value as it reads in TOML (strings quoted, booleans lower case), shortened to one line."""
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif isinstance(v, str):
        s = json.dumps(v, ensure_ascii=False)
    elif isinstance(v, float):
        s = "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    elif isinstance(v, dict):
        s = "{" + ", ".join(f"{_key(k)} = {_show(x, limit)}" for k, x in v.items()) + "}"
    elif isinstance(v, (list, tuple)):
        s = "[" + ", ".join(_show(x, limit) for x in v) + "]"
    else:
        s = str(v)
    return s if len(s) <= limit else s[:limit - 3] + "..."


def _suggest(word: str, options: Sequence[str]) -> str:
    """'; did you mean "x"?' for the closest option, or ''."""
    hint = did_you_mean(word, options, quote='"')
    return f"; {hint}" if hint else ""


def stable_hash(key_path: str) -> int:
    """A 64-bit hash of a key path that is the same in every process and on every machine (not Python's hash)."""
    return int.from_bytes(hashlib.sha256(key_path.encode("utf-8")).digest()[:8], "little")


def _rng(seed: int, stream: int, key_path: str) -> np.random.Generator:
    return np.random.default_rng([seed, stream, stable_hash(key_path)])


# == distributions ===============================================================================================

@dataclass(frozen=True)
class Dist:
    """A distributed value at `path`: uniform [a, b], normal (mu, sigma) clipped to [lo, hi], or a choice."""

    path: str
    kind: str                               # "uniform" | "normal" | "choice"
    args: tuple                             # (a, b) | (mu, sigma) | the choices
    nominal: Any
    lo: float = -math.inf                   # support: uniform [a, b], normal [min, max], choice's numbers
    hi: float = math.inf

    def draw(self, rng: np.random.Generator) -> Any:
        """One draw (a float, or one of the choices as written)."""
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "normal":
            return float(min(max(rng.normal(self.args[0], self.args[1]), self.lo), self.hi))
        return self.args[int(rng.integers(len(self.args)))]

    def describe(self) -> str:
        if self.kind == "choice":
            return f"choice [{', '.join(_n(x) if isinstance(x, float) else _show(x) for x in self.args)}]"
        a, b = self.args
        return f"{self.kind} [{_n(a)}, {_n(b)}]"


def _lo(x: Any) -> float:
    """The least value x can take (x a number or a Dist)."""
    return x.lo if isinstance(x, Dist) else x


def _hi(x: Any) -> float:
    return x.hi if isinstance(x, Dist) else x


def _bounds(x: Any) -> str:
    return x.describe() if isinstance(x, Dist) else _n(x)


@dataclass(frozen=True)
class _Frac:
    """omega written as "p/q": the argument of the harmonic is (p * t) / q (bit-exact t / 3.0)."""

    num: float
    den: float


# == the resolved flight ==========================================================================================

@dataclass(frozen=True)
class Const:
    """A constant term: `level` (rad or N m) at every t."""

    level: float

    def value(self, t: float) -> float | None:
        return self.level

    def rate(self, t: float) -> float | None:
        return None

    def accel(self, t: float) -> float | None:
        return None


@dataclass(frozen=True)
class Step:
    """`level` for t >= at (s); before it the term contributes nothing (not even 0.0)."""

    level: float
    at: float

    def value(self, t: float) -> float | None:
        return self.level if t >= self.at else None

    def rate(self, t: float) -> float | None:
        return None

    def accel(self, t: float) -> float | None:
        return None


@dataclass(frozen=True)
class Ramp:
    """slope (t - start) on [start, stop), slope (stop - start) after (stop = inf: no end); nothing before start."""

    slope: float
    start: float
    stop: float = math.inf

    def value(self, t: float) -> float | None:
        if t < self.start:
            return None
        return self.slope * ((t if t < self.stop else self.stop) - self.start)

    def rate(self, t: float) -> float | None:
        return self.slope if self.start <= t < self.stop else None

    def accel(self, t: float) -> float | None:
        return None


@dataclass(frozen=True)
class Sine:
    """amplitude sin(omega t + phase); with `divisor`, the argument is (numerator t) / divisor + phase."""

    amplitude: float
    omega: float                            # rad/s (numerator / divisor when written "p/q")
    phase: float = 0.0                      # rad
    numerator: float = 1.0
    divisor: float | None = None

    def arg(self, t: float) -> float:
        if self.divisor is None:
            return self.omega * t + self.phase
        return (self.numerator * t) / self.divisor + self.phase

    def value(self, t: float) -> float | None:
        if self.divisor is None:
            return self.amplitude * math.sin(self.omega * t + self.phase)
        return self.amplitude * math.sin((self.numerator * t) / self.divisor + self.phase)

    def rate(self, t: float) -> float | None:
        return (self.amplitude * self.omega) * math.cos(self.arg(t))

    def accel(self, t: float) -> float | None:
        return -(self.amplitude * self.omega * self.omega) * math.sin(self.arg(t))

    def all3(self, t: float) -> tuple[float | None, float | None, float | None]:
        """(value, rate, accel) at t with one sine and one cosine: the same numbers as the three calls."""
        x = self.arg(t)
        s, c = math.sin(x), math.cos(x)
        return self.amplitude * s, (self.amplitude * self.omega) * c, -(self.amplitude * self.omega * self.omega) * s


@dataclass(frozen=True)
class Cosine(Sine):
    """amplitude cos(omega t + phase) (see Sine for the argument)."""

    def value(self, t: float) -> float | None:
        if self.divisor is None:
            return self.amplitude * math.cos(self.omega * t + self.phase)
        return self.amplitude * math.cos((self.numerator * t) / self.divisor + self.phase)

    def rate(self, t: float) -> float | None:
        return -(self.amplitude * self.omega) * math.sin(self.arg(t))

    def accel(self, t: float) -> float | None:
        return -(self.amplitude * self.omega * self.omega) * math.cos(self.arg(t))

    def all3(self, t: float) -> tuple[float | None, float | None, float | None]:
        x = self.arg(t)
        s, c = math.sin(x), math.cos(x)
        return self.amplitude * c, -(self.amplitude * self.omega) * s, -(self.amplitude * self.omega * self.omega) * c


@dataclass(frozen=True)
class Square:
    """+amplitude while (t mod period) < duty period, else -amplitude; derivatives 0 between the jumps."""

    amplitude: float
    period: float                           # s
    duty: float = 0.5

    def value(self, t: float) -> float | None:
        return self.amplitude if (t % self.period) < self.duty * self.period else -self.amplitude

    def rate(self, t: float) -> float | None:
        return None

    def accel(self, t: float) -> float | None:
        return None


@dataclass(frozen=True)
class Noise:
    """Band-limited noise: the sum of amplitude_i sin(omega_i t + phase_i) over the drawn components."""

    rms: float
    cutoff_hz: float
    components: tuple[tuple[float, float, float], ...]     # (amplitude, omega rad/s, phase rad)

    def value(self, t: float) -> float | None:
        s = 0.0
        for a, w, p in self.components:
            s += a * math.sin(w * t + p)
        return s

    def rate(self, t: float) -> float | None:
        s = 0.0
        for a, w, p in self.components:
            s += (a * w) * math.cos(w * t + p)
        return s

    def accel(self, t: float) -> float | None:
        s = 0.0
        for a, w, p in self.components:
            s -= (a * w * w) * math.sin(w * t + p)
        return s


Term = Const | Step | Ramp | Sine | Cosine | Square | Noise


def _sum(values: Sequence[float | None]) -> float:
    """The sum in order of the terms that contribute (None: one that does not), 0.0 if none does."""
    total: float | None = None
    for v in values:
        if v is not None:
            total = v if total is None else total + v
    return 0.0 if total is None else total


@dataclass(frozen=True)
class Signal:
    """One channel: the sum of its terms in file order (rad for angles, N m for Delta); 0.0 without terms."""

    terms: tuple[Term, ...] = ()

    def value(self, t: float) -> float:
        """The channel at t (s)."""
        terms = self.terms
        if len(terms) == 1:                         # the common case, without the generic sum (same numbers)
            v = terms[0].value(t)
            return 0.0 if v is None else v
        return _sum([term.value(t) for term in terms])

    def rate(self, t: float) -> float:
        """Its analytic time derivative (0 for const, step, square; the slope inside a ramp)."""
        return _sum([term.rate(t) for term in self.terms])

    def accel(self, t: float) -> float:
        """Its analytic second time derivative."""
        return _sum([term.accel(t) for term in self.terms])

    def all3(self, t: float) -> tuple[float, float, float]:
        """(value, rate, accel) at t in one pass: the same numbers as the three calls (a harmonic term evaluates
        its sine and cosine once)."""
        parts = [term.all3(t) if isinstance(term, Sine) else (term.value(t), term.rate(t), term.accel(t))
                 for term in self.terms]
        if len(parts) == 1:
            v, r, a = parts[0]
            return 0.0 if v is None else v, 0.0 if r is None else r, 0.0 if a is None else a
        return _sum([p[0] for p in parts]), _sum([p[1] for p in parts]), _sum([p[2] for p in parts])

    @property
    def empty(self) -> bool:
        return not self.terms


@dataclass(frozen=True)
class Setpoint:
    """What a user sends at `at` (s): attitude (as written, deg, in the file's frame), joints (deg), gripper.

    euler (rad, thesis frame) and q (rad) are the same converted, as the fcu converts a ground tool's target.
    """

    at: float
    rpy_deg: tuple[float, float, float] | None = None
    joints_deg: tuple[float, ...] | None = None
    gripper: bool | None = None
    note: str = ""
    euler: tuple[float, float, float] | None = None
    q: tuple[float, ...] | None = None


_Z3 = (0.0, 0.0, 0.0)


def mavlink_rpy_to_thesis(rpy_deg: Sequence[float]) -> tuple[float, float, float]:
    """Thesis-frame Euler angles (rad) of a ground tool's roll, pitch, yaw (deg, NED/FRD), as the fcu does it.

    The same arithmetic as the fcu's ground target (`fcu.ground.core.Ground.target`): the quaternion of the NED
    attitude, conjugated into NWU/FLU ([w, x, -y, -z], `plant.hil.contract.quat_from_mav`), then its 3-2-1 Euler
    angles.
    """
    from plant.frames import euler_from_quat, quat_from_euler  # numba's: imported only for these setpoints

    q = quat_from_euler(*(math.radians(float(v)) for v in rpy_deg))
    e = euler_from_quat(np.array([q[0], q[1], -q[2], -q[3]]))
    return float(e[0]), float(e[1]), float(e[2])


@dataclass(frozen=True)
class Commands:
    """The command timeline: channels of terms, or ground-tool setpoints (`setpoints` non-empty).

    thrust: "hold", "trim" or a fraction of maximum thrust. Evaluators return the thesis frame, radians.
    """

    frame: str = "thesis"
    filtered: bool = True
    thrust: str | float = "hold"
    roll: Signal = Signal()
    pitch: Signal = Signal()
    yaw: Signal = Signal()
    q: tuple[Signal, ...] = (Signal(), Signal())
    gripper: tuple[tuple[float, bool], ...] = ()          # (at s, hold) steps, in time order
    setpoints: tuple[Setpoint, ...] = ()

    @property
    def mode(self) -> str:
        """"setpoints" or "channels"."""
        return "setpoints" if self.setpoints else "channels"

    @property
    def scripted(self) -> bool:
        """Whether the file commands anything beyond a level hover (False: ground tools give the targets)."""
        return bool(self.setpoints or self.gripper or any(not s.empty for s in (self.roll, self.pitch, self.yaw))
                    or any(not s.empty for s in self.q))

    def _setpoint_state(self, t: float) -> tuple[tuple[float, float, float], tuple[float, ...], bool]:
        euler, q, grip = _Z3, (0.0,) * len(self.q), False
        for sp in self.setpoints:
            if t < sp.at:
                break
            if sp.euler is not None:
                euler = sp.euler
            if sp.q is not None:
                q = sp.q
            if sp.gripper is not None:
                grip = sp.gripper
        return euler, q, grip

    def euler_command(self, t: float) -> tuple[tuple[float, float, float], ...]:
        """Raw Euler command (rad), its rate (rad/s) and acceleration (rad/s^2) at t (s), thesis frame.

        Setpoints: the target in force, rates zero. Channels in the mavlink frame: (roll, -pitch, -yaw), as
        plant.hil.contract.euler_from_mav (0.0 - x, so an empty channel stays +0.0).
        """
        if self.setpoints:
            return self._setpoint_state(t)[0], _Z3, _Z3
        (v0, d0, a0), (v1, d1, a1), (v2, d2, a2) = self.roll.all3(t), self.pitch.all3(t), self.yaw.all3(t)
        v, d, a = (v0, v1, v2), (d0, d1, d2), (a0, a1, a2)
        if self.frame == "mavlink":
            v, d, a = ((x[0], 0.0 - x[1], 0.0 - x[2]) for x in (v, d, a))
        return v, d, a

    def euler_value(self, t: float) -> tuple[float, float, float]:
        """`euler_command(t)[0]` alone: the raw Euler command (rad, thesis frame), without its derivatives."""
        if self.setpoints:
            return self._setpoint_state(t)[0]
        v = (self.roll.value(t), self.pitch.value(t), self.yaw.value(t))
        return (v[0], 0.0 - v[1], 0.0 - v[2]) if self.frame == "mavlink" else v

    def joint_command(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Joint targets (rad) and rates (rad/s) at t (s); setpoints: the targets in force, rates zero."""
        if self.setpoints:
            return self._setpoint_state(t)[1], (0.0,) * len(self.q)
        both = [s.all3(t) for s in self.q]
        return tuple(b[0] for b in both), tuple(b[1] for b in both)

    def gripper_command(self, t: float) -> bool:
        """Whether the gripper is commanded to hold at t (s) (open before the first step)."""
        if self.setpoints:
            return self._setpoint_state(t)[2]
        hold = False
        for at, h in self.gripper:
            if t < at:
                break
            hold = h
        return hold


@dataclass(frozen=True)
class Delta:
    """The unknown additive moment Delta(t) on the body (N m, thesis body frame), thesis Eq. (4.4)."""

    x: Signal = Signal()
    y: Signal = Signal()
    z: Signal = Signal()

    @property
    def empty(self) -> bool:
        """No term on any axis (fly it as no uncertainty at all: Plant(model, None))."""
        return self.x.empty and self.y.empty and self.z.empty

    def value(self, t: float) -> tuple[float, float, float]:
        """Delta(t) (N m, body)."""
        return self.x.value(t), self.y.value(t), self.z.value(t)

    def __call__(self, t: float) -> np.ndarray:
        """Delta(t) as a numpy array: a plant.payload.Uncertainty."""
        return np.array([self.x.value(t), self.y.value(t), self.z.value(t)])


@dataclass(frozen=True)
class Payload:
    """A payload held at the end effector: mass (kg), offset (m) and principal inertia (kg m^2), last link's frame.

    Held over `held` intervals [t0, t1) of simulated time, or while the gripper says hold (`by_gripper`).
    """

    mass: float
    offset: tuple[float, float, float] = _Z3
    inertia: tuple[float, float, float] = _Z3
    held: tuple[tuple[float, float], ...] = ()
    by_gripper: bool = False

    def held_at(self, t: float, gripper: bool = False) -> bool:
        """Whether it is held at t (s), given the gripper channel (used only with by_gripper)."""
        if self.by_gripper:
            return gripper
        return any(a <= t < b for a, b in self.held)


@dataclass(frozen=True)
class Vehicle:
    """The plant's vehicle relative to the thesis' (Tables 4.1-4.3): factors and the arm's links."""

    mass_scale: float = 1.0
    inertia_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    link_mass: tuple[float, ...] = (VALUES["m1"], VALUES["m2"])          # kg
    link_length: tuple[float, ...] = (VALUES["L1"], VALUES["L2"])        # m
    rotor_time_constant_scale: float = 1.0
    omega_max: float = VALUES["omega_max"]                             # rad/s

    @property
    def n_links(self) -> int:
        return len(self.link_mass)

    @property
    def is_thesis(self) -> bool:
        """Whether this is the thesis' vehicle unchanged (fly plant.model.default_model())."""
        return self == Vehicle()


@dataclass(frozen=True)
class Initial:
    """The initial condition: altitude (m), Euler angles (deg, thesis), body rates (rad/s), joints (deg)."""

    altitude: float = 10.0
    euler_deg: tuple[float, float, float] = _Z3
    rates: tuple[float, float, float] = _Z3
    joints_deg: tuple[float, ...] = (0.0, 0.0)
    on_ground: bool = False

    @property
    def euler(self) -> tuple[float, float, float]:
        """rad, thesis frame."""
        r, p, y = self.euler_deg
        return math.radians(r), math.radians(p), math.radians(y)

    @property
    def joints(self) -> tuple[float, ...]:
        """rad."""
        return tuple(math.radians(v) for v in self.joints_deg)

    @property
    def is_default(self) -> bool:
        """Level, at rest, arm at 0, 10 m up (fly plant.state.initial_state(model))."""
        return self == Initial(joints_deg=(0.0,) * len(self.joints_deg))


@dataclass(frozen=True)
class Drag:
    enabled: bool = False
    c_lin: float = 0.0                      # N s/m
    c_quad: float = 0.0                     # N s^2/m^2
    rotor_drag: float = 0.0                 # N s/m per rad/s


@dataclass(frozen=True)
class Wind:
    enabled: bool = False
    steady_ned: tuple[float, float, float] = _Z3     # m/s, NED
    turbulence: str = "none"
    w20: float = 0.0                                  # m/s at 20 ft


@dataclass(frozen=True)
class SensorNoise:
    enabled: bool = False
    scale: float = 1.0


@dataclass(frozen=True)
class RotorFault:
    rotor: int                              # 1-4
    at: float = 0.0                         # s
    efficiency: float = 1.0                 # thrust factor
    delay_steps: int = 0                    # control steps of added command delay


@dataclass(frozen=True)
class Realism:
    """Realism switches (placeholders: parsed and validated; the physics comes later)."""

    enabled: bool = False
    drag: Drag = Drag()
    wind: Wind = Wind()
    noise: SensorNoise = SensorNoise()
    faults: tuple[RotorFault, ...] = ()

    def active(self, part: str) -> bool:
        """Whether "drag", "wind", "noise" or "faults" acts (the master switch and its own)."""
        if not self.enabled:
            return False
        return bool(self.faults) if part == "faults" else getattr(self, part).enabled


@dataclass(frozen=True)
class Score:
    against: str = "raw"                    # "raw" | "filtered"
    window: tuple[float, float] = (0.0, math.inf)     # s, [t0, t1): the rows scored (default: every row)


@dataclass(frozen=True)
class Criteria:
    """Pass criteria (None: not asked)."""

    rms_deg_max: float | None = None
    max_err_deg_max: float | None = None
    no_fallback: bool | None = None
    holds: bool | None = None

    @property
    def empty(self) -> bool:
        return self == Criteria()


@dataclass(frozen=True)
class PassCriteria:
    """The criteria for every controller, and per-controller ones that win over them."""

    common: Criteria = Criteria()
    per_controller: tuple[tuple[str, Criteria], ...] = ()

    def for_controller(self, controller: str) -> Criteria:
        c = dict(self.per_controller).get(controller)
        if c is None:
            return self.common
        merged = {k: getattr(c, k) if getattr(c, k) is not None else getattr(self.common, k) for k in PASS_KEYS}
        return Criteria(**merged)


@dataclass(frozen=True)
class Scenario:
    """One resolved flight of a scenario file: every distribution drawn (or nominal), plain values only."""

    name: str
    description: str
    duration: float                          # s (inf: no end)
    seed: int
    sample: int | None                       # None: the nominal flight
    content_hash: str
    source: str
    controllers: tuple[str, ...]
    params: tuple[tuple[str, float], ...]    # for every controller
    controller_params: tuple[tuple[str, tuple[tuple[str, float], ...]], ...]
    vehicle: Vehicle
    initial: Initial
    commands: Commands
    delta: Delta
    payload: Payload | None
    realism: Realism
    score: Score
    criteria: PassCriteria
    reference: tuple[tuple[str, float], ...]  # controller -> the thesis' RMS (deg)
    sampled: dict[str, Any] = field(default_factory=dict)   # key path -> the value it took (drawn or nominal)
    format_version: int = FORMAT_VERSION

    def params_for(self, controller: str) -> dict[str, float]:
        """The parameter overrides `controller` flies with: [params], then [params.<controller>]."""
        if controller not in self.controllers:
            raise ScenarioError(f"{self.source}: controllers: scenario {self.name!r} is flown with "
                                f"{', '.join(self.controllers)}, not {controller!r}")
        out = dict(self.params)
        out.update(dict(self.controller_params).get(controller, ()))
        return out

    def meta(self) -> dict[str, Any]:
        """What every output records about the scenario flown."""
        return {"name": self.name, "content_hash": self.content_hash, "sample": self.sample, "seed": self.seed,
                "format_version": self.format_version}


# == validation ===================================================================================================

class _Check:
    """Validates a parsed TOML tree into a normalized tree whose distributed leaves are `Dist`s."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.dists: dict[str, Dist] = {}

    def err(self, path: str, msg: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {path}: {msg}" if path else f"{self.source}: {msg}")

    # -- generic --

    def keys(self, tbl: dict, allowed: Sequence[str], path: str) -> None:
        for k in tbl:
            if k not in allowed:
                raise self.err(_join(path, k), f"unknown key{_suggest(k, allowed)} (known: {', '.join(allowed)})")

    def table(self, v: Any, path: str) -> dict:
        if not isinstance(v, dict):
            raise self.err(path, f"expected a table ([{path}]), got {_show(v)}")
        return v

    def tables(self, v: Any, path: str) -> list[dict]:
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            got = "a table" if isinstance(v, dict) else _show(v)
            raise self.err(path, f"expected an array of tables ([[{path}]]), got {got}")
        return v

    def boolean(self, v: Any, path: str) -> bool:
        if not isinstance(v, bool):
            raise self.err(path, f"expected true or false, got {_show(v)}")
        return v

    def string(self, v: Any, path: str) -> str:
        if not isinstance(v, str):
            raise self.err(path, f"expected a string, got {_show(v)}")
        return v

    def one_of(self, v: Any, options: Sequence[str], path: str, dist: bool = False, what: str = "") -> Any:
        if dist and isinstance(v, dict):
            return self.dist(v, path, None, lambda x, p: self.one_of(x, options, p))
        if not isinstance(v, str) or v not in options:
            hint = _suggest(v, options) if isinstance(v, str) else ""
            opts = ", ".join(f'"{o}"' for o in options)
            raise self.err(path, f"expected {what or 'one of'} {opts}{' (or a {choice = [...]})' if dist else ''}, "
                                 f"got {_show(v)}{hint}")
        return v

    def plain(self, v: Any, spec: Num, path: str, expected: str) -> float | int:
        if isinstance(v, str) and spec.inf_ok and v == "inf":
            return math.inf
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (spec.integer and not isinstance(v, int)):
            raise self.err(path, f"expected {expected}, got {_show(v)}")
        x = v if spec.integer else float(v)
        if not spec.ok(x):
            raise self.err(path, f"expected {expected}, got {_show(v)}")
        return x

    def num(self, v: Any, spec: Num, path: str) -> Any:
        """A number key: a plain value or (if the key allows) a distribution."""
        if isinstance(v, dict):
            if not spec.dist:
                raise self.err(path, f"expected {spec.what()}, got {_show(v)} (this key cannot be a distribution)")
            return self.dist(v, path, spec, lambda x, p: self.plain(x, spec, p, spec.what()))
        return self.plain(v, spec, path, spec.expected())

    def vec(self, v: Any, specs: Sequence[Num], path: str, what: str) -> tuple:
        if not isinstance(v, list) or len(v) != len(specs):
            raise self.err(path, f"expected {len(specs)} numbers ({what}), got {_show(v)}")
        return tuple(self.num(x, s, f"{path}[{i}]") for i, (x, s) in enumerate(zip(v, specs, strict=True)))

    def dist(self, v: dict, path: str, spec: Num | None, scalar: Callable[[Any, str], Any]) -> Dist:
        """A distribution {uniform|normal|choice, nominal?, min?, max?} on a key of range `spec` (None: a string)."""
        for k in v:
            if k not in DIST_KEYS:
                raise self.err(_join(path, k), f"unknown key in a distribution{_suggest(k, DIST_KEYS)} ({_DIST_HELP})")
        kinds = [k for k in ("uniform", "normal", "choice") if k in v]
        if len(kinds) != 1:
            got = " and ".join(kinds) if kinds else _show(v)
            raise self.err(path, f"a distribution has exactly one of uniform, normal, choice; got {got}")
        kind = kinds[0]
        p = _join(path, kind)
        if kind != "choice" and (spec is None or spec.integer):
            what = "an integer" if spec is not None else "a string"
            raise self.err(p, f"{what} key takes only a {{choice = [...]}} distribution")
        for k in ("min", "max"):
            if k in v and kind != "normal":
                raise self.err(_join(path, k), "only a normal distribution takes min / max")
        if kind == "choice":
            args, lo, hi, nominal = self.choice(v["choice"], p, scalar)
        else:
            assert spec is not None
            args, lo, hi, nominal = (self.uniform if kind == "uniform" else self.normal)(v, path, spec)
        if "nominal" in v:
            nominal = self.nominal(v["nominal"], _join(path, "nominal"), kind, args, lo, hi, scalar)
        d = Dist(path, kind, args, nominal, lo, hi)
        self.dists[path] = d
        return d

    def pair(self, v: Any, p: str, names: str) -> tuple[float, float]:
        """The [a, b] or [mu, sigma] of a uniform or normal: two finite numbers."""
        if (not isinstance(v, list) or len(v) != 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in v)):
            raise self.err(p, f"expected {names} (two finite numbers), got {_show(v)}")
        return float(v[0]), float(v[1])

    def uniform(self, v: dict, path: str, spec: Num) -> tuple[tuple, float, float, Any]:
        """(args, support lo, hi, default nominal) of {uniform = [a, b]}: a < b, both in the key's range."""
        p = _join(path, "uniform")
        a, b = self.pair(v["uniform"], p, "[a, b]")
        if not a < b:
            raise self.err(p, f"expected a < b, got {_show(v['uniform'])}")
        for x in (a, b):
            if not spec.ok(x):
                raise self.err(p, f"bound {_n(x)} is outside the key's range: expected {spec.what()}")
        return (a, b), a, b, 0.5 * (a + b)

    def normal(self, v: dict, path: str, spec: Num) -> tuple[tuple, float, float, Any]:
        """(args, support lo, hi, default nominal) of {normal = [mu, sigma], min?, max?}: clipped inside the key's
        range (min / max required on each bounded side)."""
        p = _join(path, "normal")
        a, b = self.pair(v["normal"], p, "[mu, sigma]")
        if not b >= 0.0:
            raise self.err(p, f"sigma must be >= 0, got {_n(b)}")
        need = [k for k, bounded in (("min", spec.lo > -math.inf), ("max", spec.hi < math.inf)) if bounded]
        missing = [k for k in need if k not in v]
        if missing:
            raise self.err(path, f"a normal on a key with a range needs {' and '.join(missing)} within it "
                                 f"(expected {spec.what()})")
        lo = self.plain(v["min"], spec, _join(path, "min"), spec.what()) if "min" in v else -math.inf
        hi = self.plain(v["max"], spec, _join(path, "max"), spec.what()) if "max" in v else math.inf
        if not lo < hi:
            raise self.err(path, f"min must be < max, got min = {_n(lo)}, max = {_n(hi)}")
        if not lo <= a <= hi:
            raise self.err(p, f"mean {_n(a)} is outside [min, max] = [{_n(lo)}, {_n(hi)}]")
        return (a, b), lo, hi, a

    def choice(self, items: Any, p: str, scalar: Callable[[Any, str], Any]) -> tuple[tuple, float, float, Any]:
        """(the choices, their least and largest when all are numbers (else NaN), the first) of {choice = [...]}."""
        if not isinstance(items, list) or not items:
            raise self.err(p, f"expected a non-empty list of choices, got {_show(items)}")
        args = tuple(scalar(x, f"{p}[{i}]") for i, x in enumerate(items))
        nums = [x for x in args if isinstance(x, (int, float)) and not isinstance(x, bool)]
        lo, hi = (min(nums), max(nums)) if len(nums) == len(args) else (math.nan, math.nan)
        return args, lo, hi, args[0]

    def nominal(self, v: Any, np_: str, kind: str, args: tuple, lo: float, hi: float,
                scalar: Callable[[Any, str], Any]) -> Any:
        """A distribution's `nominal`: one of the choices, or inside the support."""
        nominal = scalar(v, np_)
        if kind == "choice":
            if not any(type(nominal) is type(c) and nominal == c for c in args):
                shown = ", ".join(_n(c) if isinstance(c, float) else _show(c) for c in args)
                raise self.err(np_, f"{_show(v)} is not one of the choices [{shown}]")
        elif not lo <= nominal <= hi:
            raise self.err(np_, f"{_n(nominal)} is outside the distribution's [{_n(lo)}, {_n(hi)}]")
        return nominal

    def before(self, a: Any, b: Any, path: str, what: str, strict: bool = True) -> None:
        """Require a < b (a <= b if not strict) for every value the two can take."""
        ok = _hi(a) < _lo(b) if strict else _hi(a) <= _lo(b)
        if not ok:
            both = f"got {_bounds(a)} and {_bounds(b)}"
            raise self.err(path, f"expected {what} for every draw, {both}" if isinstance(a, Dist) or isinstance(b, Dist)
                           else f"expected {what}, {both}")

    # -- sections --

    def top(self, raw: dict) -> dict:
        self.keys(raw, TOP_KEYS, "")
        if "format" in raw:
            f = raw["format"]
            if isinstance(f, bool) or f != FORMAT_VERSION or not isinstance(f, int):
                raise self.err("format", f"this reader knows format {FORMAT_VERSION}, got {_show(f)}")
        if "name" not in raw:
            raise self.err("name", 'missing: every scenario has a name (name = "...")')
        name = self.string(raw["name"], "name")
        if not _NAME_RE.match(name):
            raise self.err("name", f"expected letters, digits and _ . + - (starting with a letter or digit), "
                                   f"got {_show(name)}")
        out: dict[str, Any] = {"name": name, "description": self.string(raw.get("description", ""), "description")}
        out["duration"] = self.num(raw.get("duration", 20.0), Num("s", lo=0.0, lo_open=True, dist=False,
                                                                 inf_ok=True), "duration")
        out["seed"] = self.num(raw.get("seed", 0), Num(lo=0, integer=True, dist=False), "seed")
        out["controllers"] = self.controllers(raw.get("controllers", ["baseline"]))
        out["vehicle"] = self.vehicle(self.table(raw.get("vehicle", {}), "vehicle"))
        n = len(out["vehicle"]["link_mass"])
        out["initial"] = self.initial(self.table(raw.get("initial", {}), "initial"), n)
        out["commands"] = self.commands(self.table(raw.get("commands", {}), "commands"), n)
        out["delta"] = self.delta(self.table(raw.get("delta", {}), "delta"))
        out["payload"] = self.payload(self.table(raw["payload"], "payload")) if "payload" in raw else None
        out["realism"] = self.realism(self.table(raw.get("realism", {}), "realism"))
        out["score"] = self.score(self.table(raw.get("score", {}), "score"), out["duration"])
        flown = out["controllers"]
        out["criteria"] = self.criteria(self.table(raw.get("pass", {}), "pass"), flown)
        out["reference"] = self.reference(self.table(raw.get("reference", {}), "reference"), flown)
        out["params"], out["controller_params"] = self.params(self.table(raw.get("params", {}), "params"), flown)
        self.in_flight(out)
        return out

    def in_flight(self, out: dict) -> None:
        """Every event time (steps, ramp starts, setpoints, gripper steps, faults, grasps) lies inside the flight."""
        end = out["duration"]
        events: list[tuple[str, Any]] = []
        for c in ("roll", "pitch", "yaw") + tuple(k for k in out["commands"] if re.fullmatch(r"q\d+", k)):
            events += [(_join(t["_path"], k), t[k]) for t in out["commands"][c] for k in ("at", "from") if k in t]
        events += [(_join(t["_path"], "at"), t["at"]) for a in DELTA_KEYS for t in out["delta"][a] if "at" in t]
        events += [(f"commands.gripper[{i}].at", g["at"]) for i, g in enumerate(out["commands"]["gripper"])]
        events += [(f"commands.setpoints[{i}].at", g["at"]) for i, g in enumerate(out["commands"]["setpoints"])]
        events += [(f"realism.faults.rotor[{i}].at", f["at"]) for i, f in enumerate(out["realism"]["faults"])]
        if out["payload"] is not None:
            events += [(f"payload.held[{i}][0]", iv[0]) for i, iv in enumerate(out["payload"]["held"])]
        for path, t in events:
            if not _hi(t) < end:
                raise self.err(path, f"{_bounds(t)} s is at or after the end of the flight (duration = {_n(end)} s): "
                                     "it would never act")

    def controllers(self, fly: Any) -> tuple[str, ...]:
        if not isinstance(fly, list) or not fly:
            raise self.err("controllers", f"expected a non-empty list of controller names, e.g. "
                                          f'["baseline", "adaptive"], got {_show(fly)}')
        for i, c in enumerate(fly):
            if not isinstance(c, str) or not _CONTROLLER_RE.match(c):
                raise self.err(f"controllers[{i}]", f"expected a controller's name (lower case letters, digits, _ "
                                                    f"and -, e.g. \"adaptive\"), got {_show(c)}")
        names = tuple(fly)
        if len(set(names)) != len(names):
            raise self.err("controllers", f"a controller is named twice: {_show(list(names))}")
        return names

    def flown(self, k: str, path: str, flown: tuple[str, ...]) -> None:
        """A per-controller table names a flown controller."""
        if k not in flown:
            hint = _suggest(k, flown)
            raise self.err(path, f'controller "{k}" is not flown{hint} (controllers = {_show(list(flown))})')

    def params(self, tbl: dict, flown: tuple[str, ...]) -> tuple[dict, dict]:
        common: dict[str, Any] = {}
        per: dict[str, dict[str, Any]] = {}
        for k, v in tbl.items():
            p = _join("params", k)
            if _CONTROLLER_RE.match(k) and isinstance(v, dict) and not any(d in v for d in DIST_KEYS):
                self.flown(k, p, flown)
                per[k] = {n: self.param(n, x, _join(p, n), flown) for n, x in v.items()}
            else:
                common[k] = self.param(k, v, p, flown)
        return common, per

    def param(self, name: str, v: Any, path: str, flown: tuple[str, ...]) -> Any:
        if not _PARAM_RE.match(name) or len(name) > 16:
            if isinstance(v, dict) and not any(k in v for k in DIST_KEYS):
                hint = _suggest(name, flown)
                raise self.err(path, f"not a flown controller{hint} (controllers = {_show(list(flown))})")
            hint = f'; did you mean "{name.upper()}"?' if _PARAM_RE.match(name.upper()) and len(name) <= 16 else ""
            raise self.err(path, f"a parameter name is UPPERCASE letters, digits and _, at most 16 characters{hint}")
        if name in RESERVED_PARAMS:
            raise self.err(path, f"not set here: {RESERVED_PARAMS[name]} says it")
        return self.num(v, _ANY, path)

    def vehicle(self, tbl: dict) -> dict:
        self.keys(tbl, VEHICLE_KEYS, "vehicle")
        pos = Num(lo=0.0, lo_open=True)
        out = {"mass_scale": self.num(tbl.get("mass_scale", 1.0), pos, "vehicle.mass_scale"),
               "inertia_scale": self.vec(tbl.get("inertia_scale", [1.0, 1.0, 1.0]), [pos] * 3,
                                         "vehicle.inertia_scale", "x, y, z factors > 0")}
        lm, ll = tbl.get("link_mass"), tbl.get("link_length")
        for k, v in (("link_mass", lm), ("link_length", ll)):
            if v is not None and (not isinstance(v, list) or not 1 <= len(v) <= MAX_LINKS):
                raise self.err(f"vehicle.{k}", f"expected a list of 1 to {MAX_LINKS} numbers > 0, got {_show(v)}")
        n = len(lm) if lm is not None else len(ll) if ll is not None else 2
        for k, v, default, unit in (("link_mass", lm, VALUES["m1"], "kg"), ("link_length", ll, VALUES["L1"], "m")):
            if v is None:
                if n != 2:
                    other = "link_length" if k == "link_mass" else "link_mass"
                    raise self.err(f"vehicle.{k}", f"missing: vehicle.{other} has {n} links, give {k} for each")
                v = [default, VALUES["m2"] if k == "link_mass" else VALUES["L2"]]
            if len(v) != n:
                raise self.err(f"vehicle.{k}", f"expected {n} numbers (one per link, as the other link list), "
                                               f"got {_show(v)}")
            out[k] = self.vec(v, [Num(unit, lo=0.0, lo_open=True)] * n, f"vehicle.{k}", f"{unit} > 0 per link")
        out["rotor_time_constant_scale"] = self.num(tbl.get("rotor_time_constant_scale", 1.0), pos,
                                                    "vehicle.rotor_time_constant_scale")
        out["omega_max"] = self.num(tbl.get("omega_max", VALUES["omega_max"]), Num("rad/s", lo=0.0, lo_open=True),
                                    "vehicle.omega_max")
        return out

    def initial(self, tbl: dict, n: int) -> dict:
        self.keys(tbl, INITIAL_KEYS, "initial")
        on_ground = self.boolean(tbl.get("on_ground", False), "initial.on_ground")
        if on_ground and "altitude" in tbl:
            raise self.err("initial.altitude", "not used with on_ground = true (the base rests on its gear)")
        roll, pitch = Num("deg", lo=-180.0, hi=180.0), Num("deg", lo=-90.0, hi=90.0, lo_open=True, hi_open=True)
        return {
            "altitude": self.num(tbl.get("altitude", 10.0), Num("m", lo=GEAR_H_M), "initial.altitude"),
            "euler_deg": self.vec(tbl.get("euler_deg", [0.0] * 3), [roll, pitch, roll], "initial.euler_deg",
                                  "roll, pitch, yaw: deg, thesis frame"),
            "rates": self.vec(tbl.get("rates", [0.0] * 3), [Num("rad/s")] * 3, "initial.rates",
                              "x, y, z body rates: rad/s"),
            "joints_deg": self.vec(tbl.get("joints_deg", [0.0] * n), [roll] * n, "initial.joints_deg",
                                   "deg, one per link"),
            "on_ground": on_ground,
        }

    def omega(self, v: Any, path: str) -> Any:
        if isinstance(v, str):
            m = _FRAC_RE.match(v)
            if m and float(m.group(1)) > 0 and float(m.group(2)) > 0:
                return _Frac(float(m.group(1)), float(m.group(2)))
            raise self.err(path, f'expected a number of rad/s > 0, a fraction "p/q" or a distribution, got {_show(v)}')
        return self.num(v, Num("rad/s", lo=0.0, lo_open=True), path)

    def terms(self, v: Any, path: str, kinds: dict[str, tuple[str, ...]], unit: str) -> list[dict]:
        out = []
        for i, t in enumerate(self.tables(v, path)):
            p = f"{path}[{i}]"
            if "kind" not in t:
                raise self.err(_join(p, "kind"), f"missing; expected one of {', '.join(kinds)}")
            kind = t["kind"]
            if not isinstance(kind, str) or kind not in kinds:
                hint = _suggest(kind, list(kinds)) if isinstance(kind, str) else ""
                raise self.err(_join(p, "kind"), f"unknown term {_show(kind)}; expected one of "
                                                 f"{', '.join(kinds)}{hint.replace('; ', ' (') + ')' if hint else ''}")
            allowed = kinds[kind]
            self.keys(t, ("kind",) + allowed, p)
            for k in allowed[:_REQUIRED[kind]]:
                if k not in t:
                    raise self.err(_join(p, k), f"missing: a {kind} term needs {', '.join(allowed[:_REQUIRED[kind]])}")
            term: dict[str, Any] = {"kind": kind, "_path": p}
            for k in allowed:
                if k in t:
                    kp = _join(p, k)
                    term[k] = self.omega(t[k], kp) if k == "omega" else self.num(t[k], _TERM_KEYS.get(k, Num(unit)), kp)
            if kind == "ramp" and "to" in term:
                self.before(term.get("from", 0.0), term["to"], p, "from < to")
            out.append(term)
        return out

    def commands(self, tbl: dict, n: int) -> dict:
        joint_keys = tuple(f"q{i + 1}" for i in range(n))
        allowed = COMMANDS_KEYS[:6] + joint_keys + COMMANDS_KEYS[6:]
        for k in tbl:
            if re.fullmatch(r"q\d+", k) and k not in joint_keys:
                raise self.err(_join("commands", k), f"the arm has {n} links (vehicle.link_mass): channels "
                                                     f"{', '.join(joint_keys)}")
        self.keys(tbl, allowed, "commands")
        out: dict[str, Any] = {
            "frame": self.one_of(tbl.get("frame", "thesis"), FRAMES, "commands.frame"),
            "filtered": self.boolean(tbl.get("filtered", True), "commands.filtered"),
            "thrust": self.thrust(tbl.get("thrust", "hold")),
        }
        channels = ("roll", "pitch", "yaw") + joint_keys
        if "setpoints" in tbl:
            clash = [k for k in channels + ("gripper",) if k in tbl]
            if clash:
                raise self.err(_join("commands", clash[0]), "commands.setpoints and per-channel terms are mutually "
                                                             "exclusive: give one or the other")
        for c in channels:
            out[c] = self.terms(tbl.get(c, []), _join("commands", c), COMMAND_TERMS, "deg")
        out["gripper"] = self.gripper(tbl.get("gripper", []))
        out["setpoints"] = self.setpoints(tbl.get("setpoints", []), n, out["frame"])
        return out

    def thrust(self, thrust: Any) -> Any:
        """commands.thrust: "hold", "trim", a fraction of the maximum thrust in [0, 1], or a distribution of them."""
        frac = Num(lo=0.0, hi=1.0)
        if isinstance(thrust, dict):
            def scalar(x: Any, p: str) -> Any:
                if isinstance(x, str) and x not in THRUST_MODES:
                    raise self.err(p, f'expected "hold", "trim" or a number in [0, 1], got {_show(x)}'
                                      f'{_suggest(x, THRUST_MODES)}')
                if isinstance(x, str):
                    return x
                return self.plain(x, frac, p, 'a number in [0, 1] (fraction of maximum thrust), "hold" or "trim"')
            return self.dist(thrust, "commands.thrust", frac, scalar)
        if isinstance(thrust, str):
            if thrust not in THRUST_MODES:
                raise self.err("commands.thrust", f'expected "hold", "trim", a number in [0, 1] or a distribution, '
                                                  f'got {_show(thrust)}{_suggest(thrust, THRUST_MODES)}')
            return thrust
        return self.plain(thrust, frac, "commands.thrust",
                          'a number in [0, 1] (fraction of maximum thrust), "hold", "trim" or a distribution')

    def gripper(self, v: Any) -> list[dict]:
        """[[commands.gripper]]: {at, hold} steps in increasing time."""
        grip: list[dict] = []
        for i, g in enumerate(self.tables(v, "commands.gripper")):
            p = f"commands.gripper[{i}]"
            self.keys(g, GRIPPER_KEYS, p)
            for k in GRIPPER_KEYS:
                if k not in g:
                    raise self.err(_join(p, k), "missing: a gripper step is {at = s, hold = true|false}")
            grip.append({"at": self.num(g["at"], _S, _join(p, "at")),
                         "hold": self.boolean(g["hold"], _join(p, "hold"))})
            if i:
                self.before(grip[i - 1]["at"], grip[i]["at"], _join(p, "at"), "times in increasing order")
        return grip

    def setpoints(self, v: Any, n: int, frame: str) -> list[dict]:
        """[[commands.setpoints]]: what a ground tool sends when, in increasing time."""
        sps: list[dict] = []
        pitch = Num("deg", lo=-90.0, hi=90.0)
        for i, s in enumerate(self.tables(v, "commands.setpoints")):
            p = f"commands.setpoints[{i}]"
            self.keys(s, SETPOINT_KEYS, p)
            if "at" not in s:
                raise self.err(_join(p, "at"), "missing: a setpoint says when (at = s)")
            if not any(k in s for k in ("rpy_deg", "joints_deg", "gripper")):
                raise self.err(p, "a setpoint sets at least one of rpy_deg, joints_deg, gripper")
            sp: dict[str, Any] = {"at": self.num(s["at"], _S, _join(p, "at")),
                                  "note": self.string(s.get("note", ""), _join(p, "note"))}
            if "rpy_deg" in s:
                sp["rpy_deg"] = self.vec(s["rpy_deg"], [_DEG, pitch, _DEG], _join(p, "rpy_deg"),
                                         f"roll, pitch, yaw: deg, {frame} frame")
            if "joints_deg" in s:
                sp["joints_deg"] = self.vec(s["joints_deg"], [_DEG] * n, _join(p, "joints_deg"),
                                            "deg, one per link")
            if "gripper" in s:
                sp["gripper"] = self.boolean(s["gripper"], _join(p, "gripper"))
            if i:
                self.before(sps[i - 1]["at"], sp["at"], _join(p, "at"), "times in increasing order")
            sps.append(sp)
        return sps

    def delta(self, tbl: dict) -> dict:
        self.keys(tbl, DELTA_KEYS, "delta")
        return {k: self.terms(tbl.get(k, []), _join("delta", k), DELTA_TERMS, "N m") for k in DELTA_KEYS}

    def payload(self, tbl: dict) -> dict:
        self.keys(tbl, PAYLOAD_KEYS, "payload")
        if "mass" not in tbl:
            raise self.err("payload.mass", "missing: a payload has a mass (kg)")
        out: dict[str, Any] = {
            "mass": self.num(tbl["mass"], Num("kg", lo=0.0), "payload.mass"),
            "offset": self.vec(tbl.get("offset", [0.0] * 3), [Num("m")] * 3, "payload.offset",
                               "x, y, z: m, last link's frame"),
            "inertia": self.vec(tbl.get("inertia", [0.0] * 3), [Num("kg m^2", lo=0.0)] * 3, "payload.inertia",
                                "principal moments: kg m^2 >= 0"),
            "by_gripper": self.boolean(tbl.get("by_gripper", False), "payload.by_gripper"),
        }
        if "held" in tbl and out["by_gripper"]:
            raise self.err("payload.held", "payload.held and payload.by_gripper = true are mutually exclusive")
        if "held" not in tbl and not out["by_gripper"]:
            raise self.err("payload", "never held: give held = [[t0, t1], ...] (s) or by_gripper = true")
        held: list[tuple[Any, Any]] = []
        raw = tbl.get("held", [])
        if not isinstance(raw, list) or ("held" in tbl and not raw):
            raise self.err("payload.held", f"expected a list of [t0, t1] intervals (s), got {_show(raw)}")
        t1_spec = Num("s", lo=0.0, inf_ok=True)
        for i, iv in enumerate(raw):
            p = f"payload.held[{i}]"
            if not isinstance(iv, list) or len(iv) != 2:
                raise self.err(p, f'expected [t0, t1] (s; t1 may be "inf"), got {_show(iv)}')
            a = self.num(iv[0], _S, f"{p}[0]")
            b = self.num(iv[1], t1_spec, f"{p}[1]")
            self.before(a, b, p, "t0 < t1")
            if held:
                self.before(held[-1][1], a, p, "intervals in increasing order, not overlapping", strict=False)
            held.append((a, b))
        out["held"] = held
        return out

    def realism(self, tbl: dict) -> dict:
        self.keys(tbl, REALISM_KEYS, "realism")
        subs = [k for k in ("drag", "wind", "noise", "faults") if k in tbl]
        if subs and "enabled" not in tbl:
            raise self.err("realism.enabled", f"missing: [realism.{subs[0]}] is given, so say whether realism acts "
                                              "(enabled = true or false; it is the master switch)")
        nonneg = Num(lo=0.0)
        out: dict[str, Any] = {"enabled": self.boolean(tbl.get("enabled", False), "realism.enabled")}
        d = self.table(tbl.get("drag", {}), "realism.drag")
        self.keys(d, DRAG_KEYS, "realism.drag")
        out["drag"] = {"enabled": self.boolean(d.get("enabled", "drag" in tbl), "realism.drag.enabled"),
                       "c_lin": self.num(d.get("c_lin", 0.0), Num("N s/m", lo=0.0), "realism.drag.c_lin"),
                       "c_quad": self.num(d.get("c_quad", 0.0), Num("N s^2/m^2", lo=0.0), "realism.drag.c_quad"),
                       "rotor_drag": self.num(d.get("rotor_drag", 0.0), Num("N s/m per rad/s", lo=0.0),
                                              "realism.drag.rotor_drag")}
        w = self.table(tbl.get("wind", {}), "realism.wind")
        self.keys(w, WIND_KEYS, "realism.wind")
        turb = self.one_of(w.get("turbulence", "none"), TURBULENCE, "realism.wind.turbulence", dist=True)
        if "w20" in w:
            w20 = self.num(w["w20"], Num("m/s", lo=0.0), "realism.wind.w20")
        else:
            w20 = None                                  # by the turbulence level, when sampled
        out["wind"] = {"enabled": self.boolean(w.get("enabled", "wind" in tbl), "realism.wind.enabled"),
                       "steady_ned": self.vec(w.get("steady_ned", [0.0] * 3), [Num("m/s")] * 3,
                                              "realism.wind.steady_ned", "north, east, down: m/s"),
                       "turbulence": turb, "w20": w20}
        s = self.table(tbl.get("noise", {}), "realism.noise")
        self.keys(s, NOISE_KEYS, "realism.noise")
        out["noise"] = {"enabled": self.boolean(s.get("enabled", "noise" in tbl), "realism.noise.enabled"),
                        "scale": self.num(s.get("scale", 1.0), nonneg, "realism.noise.scale")}
        f = self.table(tbl.get("faults", {}), "realism.faults")
        self.keys(f, FAULTS_KEYS, "realism.faults")
        faults = []
        for i, r in enumerate(self.tables(f.get("rotor", []), "realism.faults.rotor")):
            p = f"realism.faults.rotor[{i}]"
            self.keys(r, ROTOR_FAULT_KEYS, p)
            if "rotor" not in r:
                raise self.err(_join(p, "rotor"), "missing: which rotor (1-4)")
            if "efficiency" not in r and "delay_steps" not in r:
                raise self.err(p, "a rotor fault sets efficiency and/or delay_steps")
            faults.append({
                "rotor": self.num(r["rotor"], Num(lo=1, hi=4, integer=True), _join(p, "rotor")),
                "at": self.num(r.get("at", 0.0), _S, _join(p, "at")),
                "efficiency": self.num(r.get("efficiency", 1.0), Num(lo=0.0, hi=1.0), _join(p, "efficiency")),
                "delay_steps": self.num(r.get("delay_steps", 0), Num("steps", lo=0, hi=10000, integer=True),
                                        _join(p, "delay_steps")),
            })
        out["faults"] = faults
        return out

    def score(self, tbl: dict, duration: float) -> dict:
        self.keys(tbl, SCORE_KEYS, "score")
        against = self.one_of(tbl.get("against", "raw"), SCORE_AGAINST, "score.against")
        if "window" not in tbl:
            return {"against": against, "window": (0.0, math.inf)}           # the whole flight, however long
        s = Num("s", lo=0.0, dist=False)
        w = self.vec(tbl["window"], [s, Num("s", lo=0.0, dist=False, inf_ok=True)], "score.window", "t0, t1: s")
        self.before(w[0], w[1], "score.window", "t0 < t1")
        if w[1] > duration:
            raise self.err("score.window", f"t1 = {_n(w[1])} is beyond the flight's duration {_n(duration)} s")
        return {"against": against, "window": w}

    def crit(self, tbl: dict, path: str) -> dict:
        out: dict[str, Any] = {}
        pos = Num("deg", lo=0.0, lo_open=True, dist=False)
        for k in ("rms_deg_max", "max_err_deg_max"):
            if k in tbl:
                out[k] = self.num(tbl[k], pos, _join(path, k))
        for k in ("no_fallback", "holds"):
            if k in tbl:
                out[k] = self.boolean(tbl[k], _join(path, k))
        return out

    def criteria(self, tbl: dict, flown: tuple[str, ...]) -> dict:
        per = {}
        for k, v in tbl.items():
            if k not in PASS_KEYS and isinstance(v, dict):
                p = _join("pass", k)
                self.flown(k, p, flown)
                sub = self.table(v, p)
                self.keys(sub, PASS_KEYS, p)
                per[k] = self.crit(sub, p)
            elif k not in PASS_KEYS:
                raise self.err(_join("pass", k), f"unknown key{_suggest(k, PASS_KEYS + flown)} "
                                                 f"(known: {', '.join(PASS_KEYS)} or a [pass.<controller>] table)")
        return {"common": self.crit({k: v for k, v in tbl.items() if k in PASS_KEYS}, "pass"), "per": per}

    def reference(self, tbl: dict, flown: tuple[str, ...]) -> dict:
        out = {}
        for k, v in tbl.items():
            self.flown(k, _join("reference", k), flown)
            out[k] = self.num(v, Num("deg", lo=0.0, lo_open=True, dist=False), _join("reference", k))
        return out


# == building a flight ==============================================================================================

def _resolve(node: Any, draw: Callable[[Dist], Any]) -> Any:
    if isinstance(node, Dist):
        return draw(node)
    if isinstance(node, dict):
        return {k: _resolve(v, draw) for k, v in node.items()}
    if isinstance(node, list):
        return [_resolve(v, draw) for v in node]
    if isinstance(node, tuple):
        return tuple(_resolve(v, draw) for v in node)
    return node


def _term(t: dict, angle: bool, seed: int, stream: int) -> Term:
    """A resolved term; angles in degrees become radians once (math.radians), N m stays."""
    conv: Callable[[float], float] = math.radians if angle else float
    kind = t["kind"]
    level_key = "deg" if angle else "nm"
    amp_key = "amplitude_deg" if angle else "amplitude_nm"
    if kind == "const":
        return Const(conv(t[level_key]))
    if kind == "step":
        return Step(conv(t[level_key]), t["at"])
    if kind == "ramp":
        return Ramp(conv(t["deg_per_s"]), t.get("from", 0.0), t.get("to", math.inf))
    if kind in ("sine", "cosine"):
        cls = Sine if kind == "sine" else Cosine
        om = t["omega"]
        phase = t.get("phase", 0.0)
        if isinstance(om, _Frac):
            return cls(conv(t[amp_key]), om.num / om.den, phase, om.num, om.den)
        return cls(conv(t[amp_key]), om, phase)
    if kind == "square":
        return Square(conv(t[amp_key]), t["period"], t.get("duty", 0.5))
    # noise: frequencies and phases from (seed, sample, the term's key path): deterministic in t
    n = t.get("terms", 32)
    rng = _rng(seed, stream, t["_path"])
    f = rng.uniform(0.0, t["cutoff_hz"], n)
    ph = rng.uniform(0.0, 2.0 * math.pi, n)
    a = t["rms_nm"] * math.sqrt(2.0 / n)
    comps = tuple((a, 2.0 * math.pi * float(fi), float(p)) for fi, p in zip(f, ph, strict=True))
    return Noise(t["rms_nm"], t["cutoff_hz"], comps)


def _signal(terms: list[dict], angle: bool, seed: int, stream: int) -> Signal:
    return Signal(tuple(_term(t, angle, seed, stream) for t in terms))


def _pairs(d: dict) -> tuple[tuple[str, Any], ...]:
    return tuple(d.items())


def _build(r: dict, file: ScenarioFile, k: int | None, sampled: dict[str, Any]) -> Scenario:
    seed = r["seed"]
    stream = NOMINAL_STREAM if k is None else k
    v = r["vehicle"]
    vehicle = Vehicle(v["mass_scale"], v["inertia_scale"], v["link_mass"], v["link_length"],
                      v["rotor_time_constant_scale"], v["omega_max"])
    i = r["initial"]
    initial = Initial(i["altitude"], i["euler_deg"], i["rates"], i["joints_deg"], i["on_ground"])
    c = r["commands"]
    frame = c["frame"]
    sps: list[Setpoint] = []
    for s in c["setpoints"]:
        rpy, joints = s.get("rpy_deg"), s.get("joints_deg")
        euler = None
        if rpy is not None:
            euler = (mavlink_rpy_to_thesis(rpy) if frame == "mavlink"
                     else (math.radians(rpy[0]), math.radians(rpy[1]), math.radians(rpy[2])))
        q = None if joints is None else tuple(math.radians(x) for x in joints)
        sps.append(Setpoint(s["at"], rpy, joints, s.get("gripper"), s["note"], euler, q))
    n = vehicle.n_links
    commands = Commands(frame=frame, filtered=c["filtered"], thrust=c["thrust"],
                        roll=_signal(c["roll"], True, seed, stream), pitch=_signal(c["pitch"], True, seed, stream),
                        yaw=_signal(c["yaw"], True, seed, stream),
                        q=tuple(_signal(c[f"q{j + 1}"], True, seed, stream) for j in range(n)),
                        gripper=tuple((g["at"], g["hold"]) for g in c["gripper"]), setpoints=tuple(sps))
    d = r["delta"]
    delta = Delta(*(_signal(d[a], False, seed, stream) for a in DELTA_KEYS))
    p = r["payload"]
    payload = None if p is None else Payload(p["mass"], p["offset"], p["inertia"], tuple(p["held"]), p["by_gripper"])
    re_ = r["realism"]
    w = re_["wind"]
    w20 = TURBULENCE_W20[w["turbulence"]] if w["w20"] is None else w["w20"]
    realism = Realism(re_["enabled"], Drag(**re_["drag"]), Wind(w["enabled"], w["steady_ned"], w["turbulence"], w20),
                      SensorNoise(**re_["noise"]), tuple(RotorFault(**f) for f in re_["faults"]))
    sc = r["score"]
    crit = r["criteria"]
    criteria = PassCriteria(Criteria(**crit["common"]), tuple((name, Criteria(**x)) for name, x in crit["per"].items()))
    return Scenario(
        name=r["name"], description=r["description"], duration=r["duration"], seed=seed, sample=k,
        content_hash=file.content_hash, source=file.source, controllers=r["controllers"],
        params=_pairs(r["params"]),
        controller_params=tuple((name, _pairs(x)) for name, x in r["controller_params"].items()),
        vehicle=vehicle, initial=initial, commands=commands, delta=delta, payload=payload, realism=realism,
        score=Score(sc["against"], tuple(sc["window"])), criteria=criteria, reference=_pairs(r["reference"]),
        sampled=sampled)


@dataclass(frozen=True)
class ScenarioFile:
    """A parsed, validated scenario file: the raw tree, its hash and source, and its flights (`sample`)."""

    source: str
    content_hash: str                       # sha256 of the file's bytes, hex
    tree: dict                              # the TOML as parsed (validated)
    spec: dict = field(repr=False)          # the normalized tree (defaults filled, distributions as Dist)
    distributions: dict[str, Dist] = field(repr=False)   # key path -> its distribution

    @property
    def name(self) -> str:
        return self.spec["name"]

    @property
    def seed(self) -> int:
        return self.spec["seed"]

    @property
    def controllers(self) -> tuple[str, ...]:
        return self.spec["controllers"]

    @property
    def format_version(self) -> int:
        return FORMAT_VERSION

    def sample(self, k: int | None = None) -> Scenario:
        """The flight of sample k: None = nominal; k >= 0 draws each distribution from (seed, k, its key path)."""
        if k is not None and (isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= MAX_SAMPLE):
            raise ScenarioError(f"{self.source}: sample index must be None or an integer in [0, 2^63), got {k!r}")
        k = None if k is None else int(k)
        sampled: dict[str, Any] = {}

        def draw(d: Dist) -> Any:
            x = d.nominal if k is None else d.draw(_rng(self.seed, k, d.path))
            sampled[d.path] = x
            return x
        return _build(_resolve(self.spec, draw), self, k, sampled)

    def nominal(self) -> Scenario:
        """The nominal flight (sample(None))."""
        return self.sample(None)


def loads(text: str, source: str = "<string>") -> ScenarioFile:
    """Parse and validate a scenario from TOML text; source names it in error messages."""
    return _parse(text, source, hashlib.sha256(text.encode("utf-8")).hexdigest())


def _parse(text: str, source: str, content_hash: str) -> ScenarioFile:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{source}: TOML syntax error: {e}") from None
    chk = _Check(source)
    spec = chk.top(raw)
    return ScenarioFile(source=source, content_hash=content_hash, tree=raw, spec=spec, distributions=dict(chk.dists))


def load(path: str | Path) -> ScenarioFile:
    """Read, parse and validate a scenario file."""
    src = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise ScenarioError(f"{src}: cannot read: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{src}: not UTF-8 text (byte {e.start})") from None
    return _parse(text, src, hashlib.sha256(data).hexdigest())


# == the shipped files ==============================================================================================

_SHIPPED = {**{str(i): f"case{i}" for i in range(1, 8)},
            **{n: n for n in ("payload", "stress-10xd2", "stress-dstep", "stress-dstep2", "stress-payload0",
                              "demo", "free")}}


def shipped_names() -> tuple[str, ...]:
    """The names of the shipped scenarios: "1".."7" (case1..case7.toml), "payload", the stress cases, "demo", "free"."""
    return tuple(_SHIPPED)


def shipped(name: str) -> Path:
    """The path of a shipped scenario file by name ("5" or "case5", "payload", "demo", ...)."""
    key = str(name)
    if key.startswith("case") and key[4:] in _SHIPPED and key[4:].isdigit():
        key = key[4:]
    if key not in _SHIPPED:
        raise ScenarioError(f"unknown shipped scenario {name!r}{_suggest(key, list(_SHIPPED))}; "
                            f"shipped: {', '.join(_SHIPPED)}")
    return SCENARIO_DIR / f"{_SHIPPED[key]}.toml"


def resolve(name_or_path: str | Path) -> Path:
    """A shipped scenario's name or a path to a scenario file -> the file's path (then `load` it)."""
    s = str(name_or_path)
    key = s[4:] if s.startswith("case") and s[4:].isdigit() else s
    if not isinstance(name_or_path, Path) and key in _SHIPPED:
        return shipped(key)
    p = Path(name_or_path)
    if p.is_file():
        return p
    what = "no such file" if (p.suffix or len(p.parts) > 1) else "neither a shipped scenario nor a file"
    raise ScenarioError(f"{s}: {what}; shipped scenarios: {', '.join(_SHIPPED)}")
