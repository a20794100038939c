"""quadarm's flight controller: the thesis' control laws (Ch. 3), the ground-station contract, the fcu process.

| part | what it holds |
|---|---|
| `params`, `layouts`, `target`, `kernels`, `robust`, `controller`, `scenarios` | the control core: pure, compiled |
| `ground` | the vehicle's ground-station contract (modes, commands, parameters, streams, signing); no I/O |
| `record` | the fcu's recording: what the controller computes, at full rate (the shell and gcs write it) |
| `process` | the `fcu` process shell, its ground links and MAVLink log |
"""
