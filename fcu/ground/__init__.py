"""The vehicle's ground-station contract (docs/spec/wire.md, fcu <-> ground tools): `contract` (ports, ids, modes,
results), `params` (the served parameters), `state` (the vehicle's state and its changes), `commands`, `streams`
(when each is due), `reports` (the messages), `ftp`, `signing`, and `core.Ground`, which ties them together
without I/O."""
