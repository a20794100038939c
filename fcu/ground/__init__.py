"""The vehicle's ground-station contract (docs/spec/wire.md, fcu <-> ground tools): `contract` (ports, ids, modes,
results), `params` (the served parameters), `commands`, `streams`, `ftp`, `signing`, and `core.Ground`, which ties
them together without I/O."""
