"""Recordings of in-process runs: a `gcs.sim.RunResult` logged into rerun (truth, controller side, raw command)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from fcu.record import ControlLogger
from plant import scenarios as pscen
from plant.hil import contract as hil
from plant.model import Model
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn
from plant.runtime.recording import Recorder, Series, send_series
from plant.sim.record import TruthLogger

if TYPE_CHECKING:
    from gcs.sim import RunResult


def raw_command_series() -> tuple[Series, ...]:
    """The raw (unfiltered) Euler command that the score is taken against."""
    return tuple(Series(rn.euler_path(a, "raw"), ("raw cmd (scored)",), "deg", rn.CMD, ((160, 160, 160),))
                 for a in rn.EULER_AXES)


def log_run(recorder: Recorder, res: RunResult | SimpleNamespace, model: Model | None = None,
            plant: pscen.PlantScenario | None = None) -> None:
    """Log one in-process run (a `gcs.sim.RunResult`) at full rate: one row per control step on `sim_time`.

    Traces the result does not carry (the body-rate command `Omega_c`, the compute `load`) are logged as NaN
    (a gap in the plot) until `gcs.sim` records them. plant: the run's plant half (Delta, payload; default: the
    shipped scenario of the run's name). With plant realism on (`res.realism["enabled"]`) the wind and the body
    rates the fcu received are logged beside the truth.
    """
    ps = plant or pscen.get(res.scenario)
    model = model or ps.model()
    on = bool((getattr(res, "realism", None) or {}).get("enabled", False))
    truth = recorder.attach(TruthLogger, model, realism=on)
    ctrl = recorder.attach(ControlLogger, model.n_links)
    K = int(res.time_us.size)
    nan3 = np.full((K, 3), np.nan)
    omega_cmd = getattr(res, "Omega_c", None)
    omega_cmd = nan3 if omega_cmd is None else omega_cmd
    load = getattr(res, "load", None)
    load = np.full(K, np.nan) if load is None else load
    wind = getattr(res, "wind_ned", None) if on else None
    rates = hil.vec_to_mav(res.w_B_meas) if on else None
    for k in range(K):
        t_us = int(res.time_us[k])
        t = t_us * 1e-6
        delta = None if ps.delta is None else ps.delta(t)
        held = ps.payload is not None and not ps.grasp_by_gripper and ps.payload.held(t)
        truth.log_step(t_us, res.x[k], delta, held, None if wind is None else wind[k],
                       None if rates is None else rates[k])
        ctrl.log_step(t_us, res.euler_cmd_filtered[k], omega_cmd[k], res.q_cmd[k], res.tau_c[k], res.omega_c[k],
                      res.nn_delta[k], res.sigma1[k], res.sigma2[k], float(load[k]))
    series = raw_command_series()
    rrlog.log_styles(recorder.rec, series)
    send_series(recorder.rec, series, res.time_us, np.degrees(hil.euler_to_mav(res.euler_cmd)))
    truth.flush()
    ctrl.flush()


def log_trace_file(recorder: Recorder, path: str, scenario: str, model: Model | None = None,
                   plant: pscen.PlantScenario | None = None) -> None:
    """Log a run saved by `RunResult.save` (.npz) — what `gcs reproduce`'s and `gcs run`'s workers leave behind."""
    import json

    with np.load(path) as d:
        meta = json.loads(str(d["meta"])) if "meta" in d.files else {}
        res = SimpleNamespace(**{k: d[k] for k in d.files if k != "meta"}, scenario=str(scenario),
                              realism=meta.get("realism", {}))
    log_run(recorder, res, model, plant)
