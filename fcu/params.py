"""The flight controller's parameter table and the one function that turns parameter values into gains.

Every gain and setting of the control core is a parameter: name (<= 16 chars, the MAVLink param_id), default
(thesis Eq. 4.5 / Table 4.6, or `docs/spec/control.md` where the thesis is silent), min, max, unit, one-line
description and the thesis equation. Values are floats here; on the wire switches, modes and whole numbers are
INT32 (PX4's bytewise encoding, `fcu.ground.params`) and the rest REAL32. The control laws
never see a parameter name: `gains_from_params` is the only place names become gains. The kernels' gain vector
is this table in its order, in SI units (a "deg" parameter is converted to rad): `fcu.layouts.GI` names its
entries, so a new gain is one line here.

| prefix | subsystem | equations |
|---|---|---|
| SMC_ | outer and inner sliding-mode loops, atan width, command filter | 3.13-3.16, 3.21-3.24, Sec. 4.1 |
| ARM_ | arm PID and joint target limits | 3.32 |
| NN_ | adaptive neural network | 3.38-3.44, Assumption 4 |
| NN_SUP_ | supervisor of the NN: the switch-off to the baseline (beyond the thesis) | 3.46, 3.55 |
| ALT_ | trim thrust and the altitude hold (beyond the thesis) | docs/spec/control.md |
| SAF_ | safety envelope: target tilt limit, pre-arm tilt, failure detector (PX4, ArduCopter) | - |
| CTL_MODE | which attitude law flies: the thesis' (0) or the robust one (1) | - |
| RB_ | the robust law (`fcu.robust`): its SMC gains, composite adaptation, mixer (beyond the thesis) | R.0-R.12 |
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np



@dataclass(frozen=True, slots=True)
class ParamDef:
    """One controller parameter: what it is, its default and its allowed range (inclusive)."""

    name: str
    default: float
    min: float
    max: float
    unit: str
    description: str
    equation: str
    whole: bool = False          # a whole number that is not a switch or a mode (a seed)

    @property
    def integer(self) -> bool:
        """Served as MAV_PARAM_TYPE_INT32 (as PX4 serves its integer parameters): switches, modes, whole numbers;
        every other parameter is REAL32."""
        return self.whole or self.unit in ("bool", "enum")


_AX_E = ("R", "P", "Y")        # outer loop: Euler roll, pitch, yaw
_AX_B = ("X", "Y", "Z")        # inner loop: body axes (p, q, r)


def _triple(prefix: str, axes: tuple[str, str, str], values: tuple[float, float, float], lo: float, hi: float,
            unit: str, what: str, eq: str) -> tuple[ParamDef, ...]:
    return tuple(ParamDef(f"{prefix}_{a}", v, lo, hi, unit, f"{what}, {a.lower()} axis", eq)
                 for a, v in zip(axes, values, strict=True))


#: The table, in its stable order (PARAM_REQUEST_LIST indices follow it).
PARAMS: tuple[ParamDef, ...] = (
    *_triple("SMC_LAM1", _AX_E, (20.0, 5.0, 8.0), 0.0, 200.0, "1/s", "outer sliding surface Lambda1",
             "3.13, 4.5"),
    *_triple("SMC_KP1", _AX_E, (1.0, 1.0, 0.1), 0.0, 100.0, "1/s", "outer proportional reaching gain Kp1",
             "3.16, 4.5"),
    *_triple("SMC_KS1", _AX_E, (5.0, 5.0, 0.1), 0.0, 100.0, "rad/s", "outer switching gain Ks1", "3.16, 4.5"),
    *_triple("SMC_LAM2", _AX_B, (0.5, 0.1, 0.5), 0.0, 200.0, "1/s", "inner sliding surface Lambda2",
             "3.21, 4.5"),
    *_triple("SMC_KP2", _AX_B, (1.0, 1.0, 0.1), 0.0, 100.0, "1/s", "inner proportional reaching gain Kp2",
             "3.24, 4.5"),
    *_triple("SMC_KS2", _AX_B, (1.0, 1.0, 0.1), 0.0, 100.0, "rad/s^2", "inner switching gain Ks2", "3.24, 4.5"),
    ParamDef("SMC_EPS", 0.05, 1e-4, 10.0, "-", "width of sat = (2/pi) atan(sigma/eps) replacing sign(), "
             "both loops", "Sec. 4.1"),
    ParamDef("SMC_TAU_F", 0.5, 0.01, 10.0, "s", "time constant of the first-order attitude command filter",
             "Sec. 4.2.1"),
    ParamDef("ARM_KP_1", 0.4, 0.0, 50.0, "N m/rad", "arm PID proportional gain Kp, joint 1", "3.32, 4.5"),
    ParamDef("ARM_KP_2", 0.5, 0.0, 50.0, "N m/rad", "arm PID proportional gain Kp, joint 2", "3.32, 4.5"),
    ParamDef("ARM_KI_1", 2.0, 0.0, 50.0, "N m/(rad s)", "arm PID integral gain Ki, joint 1", "3.32, 4.5"),
    ParamDef("ARM_KI_2", 1.8, 0.0, 50.0, "N m/(rad s)", "arm PID integral gain Ki, joint 2", "3.32, 4.5"),
    ParamDef("ARM_KD_1", 0.3, 0.0, 50.0, "N m s/rad", "arm PID derivative gain Kd, joint 1", "3.32, 4.5"),
    ParamDef("ARM_KD_2", 0.1, 0.0, 50.0, "N m s/rad", "arm PID derivative gain Kd, joint 2", "3.32, 4.5"),
    ParamDef("ARM_Z0_1", 0.0, -5.0, 5.0, "N m", "arm PID constant torque zeta0, joint 1", "3.32, 4.5"),
    ParamDef("ARM_Z0_2", 0.0, -5.0, 5.0, "N m", "arm PID constant torque zeta0, joint 2", "3.32, 4.5"),
    ParamDef("ARM_QMAX", math.radians(120.0), 0.0, math.pi, "rad", "joint target limit |q_c|, both joints",
             "docs/spec/dynamics.md"),
    ParamDef("NN_ENABLE", 0.0, 0.0, 1.0, "bool", "adaptive NN on (1) or baseline only (0); switch-on starts "
             "from the initial weights", "3.43"),
    ParamDef("NN_GAMMA_W", 0.05, 0.0, 10.0, "-", "adaptive gain gamma_w of the output weights W", "3.44, T4.6"),
    ParamDef("NN_GAMMA_V", 0.05, 0.0, 10.0, "-", "adaptive gain gamma_v of the hidden weights V", "3.44, T4.6"),
    ParamDef("NN_KAPPA", 0.1, 0.0, 10.0, "-", "sigma-modification leakage kappa (not given in the thesis)",
             "3.44"),
    ParamDef("NN_WMAX", 10.0, 1e-3, 1e4, "-", "projection bound W_M on ||W||_F", "3.42"),
    ParamDef("NN_VMAX", 10.0, 1e-3, 1e4, "-", "projection bound V_M on ||V||_F", "3.42"),
    ParamDef("NN_SEED", 0.0, 0.0, 16777216.0, "-", "seed of the initial hidden weights (an integer)",
             "docs/spec/control.md", whole=True),
    ParamDef("ALT_HOLD", 1.0, 0.0, 1.0, "bool", "a target without thrust holds altitude (1) or flies the "
             "open-loop trim thrust (0)", "docs/spec/control.md"),
    ParamDef("ALT_COS_MIN", 0.5, 0.1, 1.0, "-", "floor on cos(phi) cos(theta) in the trim thrust "
             "T = m g / max(cos phi cos theta, floor)", "docs/spec/control.md"),
    ParamDef("ALT_KP", 1.0, 0.0, 20.0, "1/s", "altitude hold: vertical speed setpoint per metre of error",
             "docs/spec/control.md"),
    ParamDef("ALT_VEL_KP", 3.0, 0.0, 50.0, "1/s", "altitude hold: vertical acceleration per m/s of speed error",
             "docs/spec/control.md"),
    ParamDef("ALT_VEL_KI", 1.0, 0.0, 50.0, "1/s^2", "altitude hold: integral gain on the speed error",
             "docs/spec/control.md"),
    ParamDef("ALT_VZ_MAX", 2.0, 0.1, 10.0, "m/s", "altitude hold: largest vertical speed setpoint",
             "docs/spec/control.md"),
    ParamDef("ALT_ACC_MAX", 5.0, 0.1, 20.0, "m/s^2", "altitude hold: largest vertical acceleration command "
             "(also bounds the integral)", "docs/spec/control.md"),
    # Appended after ALT_ so that the older parameters keep their PARAM_REQUEST_LIST indices.
    ParamDef("NN_SUP_EN", 1.0, 0.0, 1.0, "bool", "supervisor of the NN on (1): switch it off, latched, when it "
             "makes things worse", "3.46, 3.55"),
    ParamDef("NN_SUP_V_MIN", 10.0, 0.0, 1e6, "-", "supervisor: V3m = (|sigma1|^2 + |sigma2|^2)/2 above which "
             "growth trips it (thesis cases <= 9.5)", "3.46"),
    ParamDef("NN_SUP_RATE", 2.0, 0.0, 1e3, "1/s", "supervisor: growth rate d ln V3m/dt that trips it above "
             "NN_SUP_V_MIN", "3.55"),
    ParamDef("NN_SUP_TAU", 0.1, 0.01, 10.0, "s", "supervisor: time constant of the growth-rate estimate",
             "3.55"),
    ParamDef("NN_SUP_WFRAC", 0.95, 0.0, 1.0, "-", "supervisor: weight norm / bound at which a growing error trips "
             "it", "3.42, Assumption 4"),
    ParamDef("NN_SUP_E_MAX", math.radians(15.0), 0.0, math.pi, "rad", "supervisor: attitude error |e1| that "
             "trips it (a backstop, well below 30 deg)", "3.9"),
    ParamDef("NN_SUP_V_STEP", 500.0, 0.0, 1e5, "1/rad", "supervisor: V3m floor added per rad of a ground step the "
             "command filter has yet to deliver", "3.46"),
    ParamDef("NN_SAT_FREEZE", 1.0, 0.0, 1.0, "bool", "NN weights not updated on a step whose rotor commands the "
             "mixer clipped (1; 0: the thesis' law on every step)", "3.44 (beyond the thesis)"),
    # The safety envelope (beyond the thesis): on for ground-tool flights, off in every scripted experiment.
    ParamDef("SAF_EN", 1.0, 0.0, 1.0, "bool", "safety envelope on (1): target tilt limit, pre-arm tilt check, "
             "failure detector (scripted experiments fly 0)", "PX4 / ArduCopter"),
    ParamDef("SAF_TILT_MAX", 35.0, 1.0, 90.0, "deg", "largest tilt of an attitude target; beyond it the target is "
             "flown at this tilt", "PX4 MPC_MAN_TILT_MAX"),
    ParamDef("SAF_PREARM_TILT", 30.0, 1.0, 180.0, "deg", "arming is refused while the vehicle is tilted more",
             "pre-arm check"),
    ParamDef("SAF_FAIL_TILT", 60.0, 1.0, 180.0, "deg", "failure detector: tilt beyond this for SAF_FAIL_T cuts "
             "the motors", "PX4 FD_FAIL_R / FD_FAIL_P"),
    ParamDef("SAF_FAIL_T", 0.3, 0.0025, 10.0, "s", "failure detector: how long the tilt must stay beyond "
             "SAF_FAIL_TILT", "PX4 FD_FAIL_R_TTRI"),
    ParamDef("SAF_CRASH_ERR", 30.0, 1.0, 180.0, "deg", "crash check: tilt error (commanded vs actual body z) "
             "beyond this ...", "ArduCopter crash_check"),
    ParamDef("SAF_CRASH_T", 2.0, 0.0025, 60.0, "s", "crash check: ... for this long, slower than SAF_CRASH_VMAX, "
             "cuts the motors", "ArduCopter crash_check"),
    ParamDef("SAF_CRASH_VMAX", 10.0, 0.0, 1000.0, "m/s", "crash check: only while the vehicle is slower than this",
             "ArduCopter crash_check"),
    # Appended after SAF_: the robust law (fcu.robust), in the law's order. CTL_MODE 0 leaves the thesis' law bit
    # for bit, whatever the RB_ values.
    ParamDef("CTL_MODE", 0.0, 0.0, 1.0, "enum", "attitude law: 0 the thesis' (NN_ENABLE picks baseline or "
             "adaptive), 1 the robust law of fcu.robust", "3.24 / R.1-R.12"),
    *_triple("RB_LAM1", _AX_E, (5.0, 5.0, 3.0), 0.0, 200.0, "1/s", "robust law: outer sliding surface Lambda1",
             "3.13, R.1"),
    *_triple("RB_KP1", _AX_E, (5.0, 5.0, 3.0), 0.0, 100.0, "1/s", "robust law: outer proportional gain Kp1",
             "3.16, R.1"),
    *_triple("RB_KS1", _AX_E, (0.0, 0.0, 0.0), 0.0, 100.0, "rad/s", "robust law: outer switching gain Ks1",
             "3.16, R.1"),
    ParamDef("RB_YAW_RMAX", 2.0, 0.01, 50.0, "rad/s", "robust law: bound on the yaw Euler-rate command of the "
             "outer loop", "R.1"),
    ParamDef("RB_T_PRE", 0.005, 0.0, 0.5, "s", "robust law: the filtered command is tracked this far ahead (its "
             "exact value with the raw command held)", "R.0"),
    *_triple("RB_LAM2", _AX_B, (0.5, 0.5, 0.5), 0.0, 200.0, "1/s", "robust law: inner sliding surface Lambda2",
             "3.21, R.4"),
    *_triple("RB_KP2", _AX_B, (30.0, 30.0, 8.0), 0.0, 200.0, "1/s", "robust law: inner proportional gain Kp2",
             "3.24, R.4"),
    *_triple("RB_KS2", _AX_B, (0.0, 0.0, 0.0), 0.0, 200.0, "rad/s^2", "robust law: inner switching gain Ks2",
             "3.24, R.4"),
    ParamDef("RB_EPS", 0.05, 1e-4, 10.0, "-", "robust law: width of sat = (2/pi) atan(sigma/eps), both loops",
             "Sec. 4.1, R.1, R.4"),
    ParamDef("RB_FULL_AB", 1.0, 0.0, 1.0, "bool", "robust law: invert the whole nominal AB model (inertia S, "
             "thrust coupling) instead of I0 (Assumption 1)", "R.2-R.4"),
    *_triple("RB_JSCL", _AX_B, (2.0, 2.0, 1.5), 0.1, 10.0, "-", "robust law: margin c on the nominal inertia S "
             "the law inverts, J = c S", "R.3"),
    ParamDef("RB_PRED_W", 60.0, 1.0, 400.0, "rad/s", "robust law: corner of the 2nd-order filter H of the "
             "moment prediction error", "R.6-R.8"),
    ParamDef("RB_GAM_P", 1000.0, 0.0, 1e3, "1/s", "robust law: prediction-error gain of the composite adaptation "
             "of Delta_hat (0: off)", "R.9"),
    ParamDef("RB_GAM_S", 1.0, 0.0, 1e3, "N m/rad", "robust law: tracking (sigma2) gain of the composite "
             "adaptation of Delta_hat", "R.9"),
    ParamDef("RB_D_MAX", 5.0, 0.0, 50.0, "N m", "robust law: bound on each component of Delta_hat "
             "(projection)", "R.9"),
    ParamDef("RB_LEAD", 1.0, 0.0, 5.0, "-", "robust law: rotor-lag lead kappa, wrench command u + kappa (u - "
             "u_model) (0: none)", "R.10"),
    ParamDef("RB_PRIO_MIX", 1.0, 0.0, 1.0, "bool", "robust law: roll/pitch-priority mixer (1) or the per-rotor "
             "clipping inverse (0)", "R.11"),
    ParamDef("RB_BOOST", 0.2, 0.0, 1.0, "-", "robust law: largest collective boost (fraction of the thrust) "
             "spent on a saturated yaw moment", "R.11"),
    ParamDef("RB_AW", 1.0, 0.0, 1.0, "bool", "robust law: SMC integrals and the sigma2 term of the adaptation "
             "held on an axis the mixer saturated", "R.12"),
)

#: The safety envelope's own parameters (never drawn by the hostile-input property test).
SAFETY_PARAMS: tuple[str, ...] = tuple(p.name for p in PARAMS if p.name.startswith("SAF_"))

#: V(0) = V0_SCALE * default_rng(NN_SEED).standard_normal((7, 3)) (docs/spec/control.md). A constant, not a parameter,
#: so it is exactly 0.1 (a REAL32 parameter would be 0.1000000015).
V0_SCALE = 0.1

BY_NAME: dict[str, ParamDef] = {p.name: p for p in PARAMS}
assert len(BY_NAME) == len(PARAMS) and all(len(p.name) <= 16 for p in PARAMS)


def f32(v: float) -> float:
    """A value rounded as it crosses the wire (REAL32), back as a Python float (beyond float32's range: +-inf)."""
    try:
        return struct.unpack("<f", struct.pack("<f", v))[0]
    except OverflowError:
        return math.copysign(math.inf, v)


def f32_text(v: float) -> str:
    """The shortest decimal that reads back as the same float32 (0.1, not 0.100000001): how a value is shown."""
    if not math.isfinite(v):
        return repr(v)
    x = f32(v)
    if not math.isfinite(x):
        return repr(x)
    for digits in range(1, 10):
        s = f"{x:.{digits}g}"
        if f32(float(s)) == x:
            r = repr(float(s))                  # positional where Python's repr is (90, not 9e+01)
            return r[:-2] if r.endswith(".0") else r
    return repr(x)


#: Units shown as nothing: a plain number, a switch, a mode.
UNITLESS = ("-", "bool", "enum")


def _deg(rad: float) -> str:
    return f"{math.degrees(rad):.4g}°"


def span(p: ParamDef) -> str:
    """A parameter's range as a person reads it: [0, 3.14159] rad (0° to 180°) for an angle in rad."""
    unit = f" {p.unit}" if p.unit not in UNITLESS else ""
    return f"[{p.min:g}, {p.max:g}]{unit}" + (f" ({_deg(p.min)} to {_deg(p.max)})" if p.unit == "rad" else "")


def shown(p: ParamDef, value: float) -> str:
    """A value as every command shows it: with its unit, and an angle in rad also in degrees (2.0943952 rad (120°))."""
    text = f32_text(value)
    if p.unit in UNITLESS:
        return text
    return f"{text} {p.unit}" + (f" ({_deg(value)})" if p.unit == "rad" else "")


def defaults(float32: bool = True) -> dict[str, float]:
    """Every parameter at its default, float32-rounded as on the wire unless told otherwise."""
    return {p.name: (f32(p.default) if float32 else p.default) for p in PARAMS}


def check(p: ParamDef, value: float | str) -> float:
    """The accepted value of parameter p (float32-rounded), or a ValueError saying why it is refused."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{p.name}: expected a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{p.name}: refused non-finite value {v!r}")
    v = f32(v)
    if not (f32(p.min) <= v <= f32(p.max)):
        unit = f" {p.unit}" if p.unit not in UNITLESS else ""       # ASCII, short: a STATUSTEXT holds 50 chars
        raise ValueError(f"{p.name}: {v:g} is out of range [{p.min:g}, {p.max:g}]{unit}")
    if p.unit == "bool" and v not in (0.0, 1.0):
        raise ValueError(f"{p.name}: a switch takes 0 or 1, got {v:g}")
    if p.whole and v != int(v):
        raise ValueError(f"{p.name}: a seed is an integer, got {v:g}")
    if p.unit == "enum" and v != int(v):
        raise ValueError(f"{p.name}: a mode is an integer, got {v:g}")
    return v


def validate(name: str, value: float | str) -> float:
    """The accepted value of the controller parameter `name` (float32-rounded), or a ValueError saying why not.

    Used by PARAM_SET and by `gains_from_params`.
    """
    p = BY_NAME.get(name)
    if p is None:
        raise ValueError(f"unknown parameter {name!r}")
    return check(p, value)


def si(p: ParamDef, value: float) -> float:
    """A parameter's value in the kernels' units: a "deg" parameter in rad, every other one as it is."""
    return math.radians(value) if p.unit == "deg" else value


def pack_gains(values: Mapping[str, float]) -> np.ndarray:
    """The kernels' gain vector: every parameter of the table, in its order, in SI units (read-only)."""
    import numpy as np  # here, not at the top: a ground tool reads the table without numpy

    G = np.array([si(p, values[p.name]) for p in PARAMS])
    G.setflags(write=False)
    return G


#: The suffixes of a parameter group, in vector order: Euler axes, body axes, joints.
AXES = {"E": ("R", "P", "Y"), "B": ("X", "Y", "Z"), "J": ("1", "2")}


@dataclass(frozen=True)
class Gains:
    """Everything the control core takes from the parameter table: the values, the packed vector, V(0)."""

    values: Mapping[str, float]     # the (float32-rounded) parameter values these gains came from
    packed: np.ndarray = field(init=False, repr=False, compare=False)   # the kernels' gain vector
    V0: np.ndarray = field(init=False, repr=False, compare=False)       # (7, 3) initial hidden weights

    def __post_init__(self) -> None:
        import numpy as np

        object.__setattr__(self, "packed", pack_gains(self.values))
        V0 = V0_SCALE * np.random.default_rng(self.seed).standard_normal((7, 3))
        V0.setflags(write=False)
        object.__setattr__(self, "V0", V0)

    def __getitem__(self, name: str) -> float:
        """One gain in the kernels' units (SI; rad for a "deg" parameter)."""
        return si(BY_NAME[name], self.values[name])

    def axes(self, prefix: str) -> np.ndarray:
        """A group of gains by the prefix of their names, e.g. "SMC_LAM1" -> Lambda1 (3), "ARM_KP" -> Kp (2)."""
        for suffixes in AXES.values():
            names = [f"{prefix}_{a}" for a in suffixes]
            if all(n in BY_NAME for n in names):
                import numpy as np

                return np.array([self[n] for n in names])
        raise KeyError(f"no parameter group {prefix!r}")

    @property
    def seed(self) -> int:
        """NN_SEED: the seed of the initial hidden weights V(0)."""
        return int(self.values["NN_SEED"])


def gains_from_params(values: Mapping[str, float] | None = None) -> Gains:
    """The gains for a set of parameter values (missing names take their defaults).

    The only place parameter names become gains. Every value is checked (`validate`) and float32-rounded, as it
    would be on the wire; an unknown name, a non-finite or an out-of-range value raises a ValueError naming it.
    """
    v = defaults()
    for name, value in (values or {}).items():
        v[name] = validate(name, value)
    return Gains(v)
