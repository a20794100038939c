"""quadarm's plant: the physics of a quadrotor carrying a serial robot arm (thesis Ch. 2, Sec. 4.1).

| part | what it holds |
|---|---|
| `params`, `model`, `layout`, `state`, `frames`, `euler321`, `kernels`, `dynamics`, `payload` | the physics core: pure; no transport, recording or environment side effects |
| `scenario_file`, `scenarios` | the scenario-file format (its shipped files in `scenario_files/`) and the plant's interpreter of it |
| `realism` | plant realism: drag, wind and turbulence, sensor errors, rotor faults, their seeded random numbers |
| `hil` | the HIL contract between plant and fcu: ids, ports, units, rounding, frames, messages, codec |
| `runtime` | what both process shells use: UDP link, peer watchdog, stop and pacing, kernel cache, recording |
| `sim` | the lockstep step without I/O (`PlantCore`), the trajectory file, the plant's recording: the shell and gcs use them |
| `process` | the `plant` process shell |
"""  # noqa: E501

__version__ = "0.1.0"
