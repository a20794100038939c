"""The HIL contract between the plant and the fcu (docs/spec/wire.md): `contract` (ids, ports, frames, units, rounding;
no I/O), `messages` (the lockstep's MAVLink 2 frames) and `codec` (their struct codec)."""
