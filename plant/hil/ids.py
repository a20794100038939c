"""MAVLink ids and ports of the vehicle (docs/spec/wire.md): plain constants, importable without numpy or numba."""

from __future__ import annotations

HIL_PORT = 4560                    # the plant binds 127.0.0.1:HIL_PORT + N (PX4 SITL's lockstep port)
COMP_FCU = 1                       # MAV_COMP_ID_AUTOPILOT1
COMP_PLANT = 25                    # MAV_COMP_ID_USER1
GCS_SYSTEM, GCS_COMPONENT = 255, 190


def system_id(instance: int = 0) -> int:
    """The vehicle's MAVLink system id for `--instance N` (fcu and plant share it): 1 + N."""
    return 1 + int(instance)
