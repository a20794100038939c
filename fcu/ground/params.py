"""The parameters a vehicle serves: the controller's table then the ground link's, with file I/O (.params)."""

from __future__ import annotations

import struct
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from fcu import params as ctl_params
from fcu.params import ParamDef, check, f32
from plant.hil.ids import COMP_FCU

#: Parameters of the ground link (served with the controller's table, after it).
GROUND_PARAMS: tuple[ParamDef, ...] = (
    ParamDef("COM_OF_LOSS_T", 1.0, 0.1, 60.0, "s", "offboard setpoint loss timeout (wall): then STABILIZED level",
             "PX4"),
    ParamDef("GND_PEER_T", 5.0, 1.0, 600.0, "s", "a ground peer silent this long stops getting streams (wall)",
             "docs/spec/wire.md"),
)


def wire_type(p: ParamDef) -> int:
    """The MAV_PARAM_TYPE a parameter is served as: INT32 for switches, modes and whole numbers (as PX4), else
    REAL32."""
    return mav.MAV_PARAM_TYPE_INT32 if p.integer else mav.MAV_PARAM_TYPE_REAL32


def encode(p: ParamDef, value: float) -> float:
    """PARAM_VALUE.param_value of a value: an INT32 parameter's int32 bytes read as a float (PX4's bytewise
    encoding, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE, what MAVSDK and QGroundControl decode), a REAL32 one
    as it is."""
    if not p.integer:
        return value
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def decode(param_type: int, param_value: float) -> float | None:
    """A PARAM_SET's or PARAM_VALUE's value (bytewise: an INT32's bytes are the int), or None for a type this
    vehicle does not take (anything but REAL32 and INT32)."""
    if param_type == mav.MAV_PARAM_TYPE_REAL32:
        return float(param_value)
    if param_type == mav.MAV_PARAM_TYPE_INT32:
        return float(struct.unpack("<i", struct.pack("<f", param_value))[0])
    return None


class ParamStore:
    """The served parameters: the controller's table then the ground link's, stable order; values as floats
    (`wire_type` and `encode` say how each crosses the wire)."""

    def __init__(self, defs: tuple[ParamDef, ...] = ctl_params.PARAMS + GROUND_PARAMS) -> None:
        self.defs = defs
        self.index = {p.name: i for i, p in enumerate(defs)}
        self.values: dict[str, float] = {p.name: f32(p.default) for p in defs}
        self.version = 0          # bumped on every accepted change (the shell rebuilds the gains)

    def __len__(self) -> int:
        return len(self.defs)

    def validate(self, name: str, value: float) -> float:
        """The accepted float32 value, or ValueError saying why not (the table's own rules, `fcu.params.check`)."""
        if name not in self.index:
            raise ValueError(f"unknown parameter {name!r}")
        return check(self.defs[self.index[name]], value)

    def set(self, name: str, value: float) -> float:
        """Set one parameter (ValueError if refused); returns the value in force."""
        v = self.validate(name, value)
        if v != self.values[name]:
            self.values[name] = v
            self.version += 1
        return v

    def controller_values(self) -> dict[str, float]:
        """The controller's parameters (for `gains_from_params`)."""
        return {n: v for n, v in self.values.items() if n in ctl_params.BY_NAME}

    def save(self, path: str | Path, sysid: int = 1) -> None:
        """Write every parameter in QGroundControl's .params format (tab-separated; type 6 INT32, 9 REAL32)."""
        lines = ["# quadarm fcu parameters", "# Vehicle-Id\tComponent-Id\tName\tValue\tType"]
        lines += [f"{sysid}\t{COMP_FCU}\t{p.name}\t"
                  + (f"{int(self.values[p.name])}" if p.integer else f"{self.values[p.name]!r}")
                  + f"\t{wire_type(p)}" for p in self.defs]
        Path(path).write_text("\n".join(lines) + "\n")

    def load(self, path: str | Path) -> list[str]:
        """Read a .params file (QGroundControl's 5 columns, or `NAME VALUE` lines); all-or-nothing.

        Returns the names set; raises ValueError naming the first bad line.
        """
        new = {}
        for i, line in enumerate(Path(path).read_text().splitlines(), 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            f = s.split()
            name, value = (f[2], f[3]) if len(f) >= 5 else (f[0], f[1]) if len(f) == 2 else (None, None)
            if name is None or value is None:
                raise ValueError(f"{path}:{i}: expected 'NAME VALUE' or QGroundControl's 5 columns")
            try:
                new[name] = self.validate(name, float(value))
            except ValueError as exc:
                raise ValueError(f"{path}:{i}: {exc}") from None
        for n, v in new.items():
            self.set(n, v)
        return list(new)
