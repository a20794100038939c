"""The fast in-process simulation path: plant core + fcu core at 400 Hz, rounded exactly as on the wire.

Each control step k (t_k = k * 2500 µs) does what the two processes do over MAVLink, with the same functions:
true state x -> the plant's measurement (`plant.hil.contract.measure_into`, with the realism's sensor errors when
they are on) -> `fcu.kernels.wire_kernel` (the measurement's core vector, the control step, the controls'
encoding: the one compiled call the fcu process makes) -> decode -> one RK4 plant step with the commands held.
With the plant's realism off (every scripted flight) the whole flight is one compiled call (`gcs.flight`); with
it on, the plant process's own core steps it (`plant.sim.lockstep.PlantCore`: wind, rotor faults, noise from
the seed). The score sample (Euler error against the raw command) is taken from the true state at the start of
the step. So a trajectory recorded by the plant process over the wire must match `run(...).x` step for step, bit
for bit, with realism off or on (from the same seed).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from fcu import controller as ctl
from fcu import scenarios as fscen
from fcu.layouts import DIAG, D
from fcu.params import Gains, gains_from_params
from gcs import flight as compiled
from gcs import scoring
from plant import scenario_file as sf
from plant import scenarios as pscen
from plant.dynamics import DT_US
from plant.frames import euler_from_quat
from plant.hil import contract as hil
from plant.model import Model
from plant.params import VALUES
from plant.realism.config import Realism
from plant.sim.lockstep import PlantCore
from plant.state import Layout

#: What `run` flies: a shipped scenario's name or a scenario file's path (its nominal flight, or sample k), a
#: resolved flight (`plant.scenario_file.Scenario`, e.g. `fcu.scenarios.load_file(path).sample(k)`: what a sweep's
#: worker draws), or the fcu's half of one (`fcu.scenarios.FlightScenario`; the plant half is then its file's).
Flyable = str | Path | sf.Scenario | fscen.FlightScenario


def version() -> str:
    """The installed quadarm version."""
    try:
        return metadata.version("quadarm")
    except metadata.PackageNotFoundError:
        return "unknown"


@dataclass
class RunResult:
    """One in-process run: per-step traces (index k = control step, sampled at the start of the step) and scores.

    Angles in the thesis' frame, radians, unless a name says `_deg`.
    """

    scenario: str
    controller: str
    params: dict[str, float]                  # the float32-rounded parameter values flown
    seed: int                                 # NN_SEED (initial hidden weights)
    gamma: float | None
    time_us: np.ndarray                       # (K,) int64
    x: np.ndarray                             # (K, nx) true plant state at t_k
    euler: np.ndarray                         # (K, 3) true Euler angles at t_k
    euler_cmd: np.ndarray                     # (K, 3) raw command at t_k
    euler_cmd_filtered: np.ndarray            # (K, 3) the command the loops tracked (after the filter)
    q_cmd: np.ndarray                         # (K, n) joint commands
    omega_c: np.ndarray                       # (K, 4) rotor speed commands as the rotors received them (rad/s;
                                              #        a rotor fault's delay or stop applied, before clipping)
    tau_c: np.ndarray                         # (K, n) joint torque commands as applied (N m)
    sigma1: np.ndarray                        # (K, 3)
    sigma2: np.ndarray                        # (K, 3)
    nn_delta: np.ndarray                      # (K, 3) NN estimate of Delta (N m, body)
    W_norm: np.ndarray                        # (K,)
    V_norm: np.ndarray                        # (K,)
    counts: dict[str, int] = field(default_factory=dict)   # saturations, projections, fallback, contact
    version: str = ""
    fallback_reason: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))  # (K,) latched code
    Omega_c: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))   # (K, 3) body-rate command (rad/s, body)
    load: np.ndarray = field(default_factory=lambda: np.zeros(0))           # (K,) control-step time / 2.5 ms (wall)
    file: dict = field(default_factory=dict)        # the scenario file: name, content_hash, sample, seed, source
    sampled: dict = field(default_factory=dict)     # key path -> the value each distributed key took
    score_against: str = "raw"                      # the file's [score]: "raw" or "filtered" command
    score_window: tuple[float, float] = (0.0, math.inf)   # s, [t0, t1) of the rows scored
    gear_h: float = VALUES["gear_h"]                # m: the plant's ground height (lost when the body is down)
    w_B_meas: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3) body rates the fcu received
                                                                            #   (rad/s, body FLU, after the wire)
    wind_ned: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3) wind over step k (m/s, NED)
    realism: dict[str, object] = field(default_factory=dict)                 # the plant's realism report

    @property
    def fallback_step(self) -> int | None:
        """The first step flown on the baseline after the NN was switched off, or None (never)."""
        on = np.flatnonzero(self.fallback_reason)
        return int(on[0]) if on.size else None

    @property
    def err(self) -> np.ndarray:
        """Euler error against the raw command, yaw wrapped (K, 3), rad."""
        return scoring.euler_error(self.euler, self.euler_cmd)

    @property
    def q(self) -> np.ndarray:
        lay = Layout(self.q_cmd.shape[1])
        return self.x[:, lay.q]

    def metrics(self) -> dict[str, object]:
        """The scores of docs/spec/control.md (`gcs.scoring.scores`: against the file's [score] command over its window;
        lost or holds over the whole flight against the filtered command) and the NN weights' largest norms."""
        m = scoring.flight_scores(self.time_us, self.x, self.euler, self.euler_cmd, self.euler_cmd_filtered, self.q,
                                  self.q_cmd, against=self.score_against, window=self.score_window,
                                  ground_m=self.gear_h)
        return {**m, "W_norm_max": float(np.max(self.W_norm)), "V_norm_max": float(np.max(self.V_norm))}

    def meta(self) -> dict[str, object]:
        """What every output records: version, seed, scenario (its file: content hash, sample, seed), controller
        and the parameter values."""
        return {"version": self.version, "scenario": self.scenario, "controller": self.controller,
                "seed": self.seed, "gamma": self.gamma, "steps": int(self.time_us.size), "dt_us": DT_US,
                "counts": self.counts, "params": self.params, "file": self.file, "sampled": self.sampled,
                "realism": self.realism}

    def save(self, path: str | Path) -> Path:
        """Write the traces and the metadata (JSON string `meta`) as a compressed .npz."""
        path = Path(path)
        arrays = {k: getattr(self, k) for k in ("time_us", "x", "euler", "euler_cmd", "euler_cmd_filtered",
                                                "q_cmd", "omega_c", "tau_c", "sigma1", "sigma2", "nn_delta",
                                                "W_norm", "V_norm", "Omega_c", "load", "w_B_meas", "wind_ned")}
        np.savez_compressed(path, meta=json.dumps({**self.meta(), "metrics": self.metrics()}), **arrays)
        return path


def filtered_commands(fs: fscen.FlightScenario, controller: str, time_us: np.ndarray, x0: np.ndarray,
                      params: dict[str, float] | None = None) -> np.ndarray:
    """The command the loops tracked at each step of a flight of fs by `controller` that started from state x0
    (`fcu.controller.tracked_commands` from the first measurement's attitude): for a run over the wire, where
    only the plant's states are recorded. (K, 3) rad, the same numbers as `RunResult.euler_cmd_filtered`."""
    gains = gains_from_params({**fs.params(controller), **(params or {})})
    raw = np.array([fs.raw_command(int(t)) for t in time_us])
    core = hil.measure(np.asarray(x0, dtype=float), int(time_us[0]), len(fs.commands.q)).core_vector()
    euler0 = euler_from_quat(core[hil.M.QUAT:hil.M.QUAT + 4])
    return ctl.tracked_commands(gains, raw, fs.filtered, euler0)


def flight(scenario: Flyable, sample: int | None = None) -> tuple[fscen.FlightScenario, pscen.PlantScenario]:
    """The fcu's and the plant's halves of what `run` flies (a name or a path: sample `sample`, None: nominal)."""
    if isinstance(scenario, sf.Scenario):
        return fscen.of(scenario), pscen.of(scenario)
    if isinstance(scenario, fscen.FlightScenario):
        return scenario, pscen.of(scenario.scenario)
    if sample is None and not isinstance(scenario, Path) and str(scenario) in sf.shipped_names():
        return fscen.get(str(scenario)), pscen.get(str(scenario))
    s = fscen.load_file(scenario).sample(sample)
    return fscen.of(s), pscen.of(s)


def _compiled(fs: fscen.FlightScenario, ps: pscen.PlantScenario, model: Model, gains: Gains, steps: int
              ) -> dict[str, Any]:
    """The traces of a flight with the plant's realism off: one compiled call (`gcs.flight`)."""
    tl = compiled.timeline(fs, ps, model, steps)
    f = compiled.fly(tl, gains, model, ps.initial_state(model))
    EC, QC = tl.euler_cmd.copy(), tl.q_cmd.copy()
    EC[f.flown:] = np.nan                                        # after a non-finite state: not flown
    QC[f.flown:] = np.nan
    lay = Layout(model.n_links)
    # the body rates the fcu received: the truth through the wire's float32 (no sensor errors with realism off)
    WM = (f.x[:, lay.w_B] * hil.NED_VEC).astype(np.float32).astype(np.float64) * hil.NED_VEC
    off = PlantCore(model, ps.initial_state(model), ps, ground=True)
    sat_plant, contact, vel_sat = (int(c) for c in f.counts)
    return {"T": tl.time_us, "X": f.x, "E": f.euler, "DG": f.diag, "OM": f.omega_c, "TC": f.tau_c, "EC": EC,
            "QC": QC, "LD": np.full(steps, f.wall_s / max(f.flown, 1) / ctl.DT),   # one call: the mean step
            "WM": WM, "WN": np.zeros((steps, 3)), "sat_plant": sat_plant, "contact": contact, "vel_sat": vel_sat,
            "realism": off.realism_report()}


def _stepped(fs: fscen.FlightScenario, ps: pscen.PlantScenario, model: Model, gains: Gains, steps: int,
             realism: Realism, seed: int) -> dict[str, Any]:
    """The traces of a flight with the plant's realism on: the plant process's core, stepped from Python."""
    core = PlantCore(model, ps.initial_state(model), ps, ground=True, realism=realism, seed=seed)
    nominal = ctl.default_nominal()
    n = model.n_links
    lay = Layout(n)

    cs = ctl.initial_state(nominal.model.n_links)
    T = np.arange(steps, dtype=np.int64) * DT_US
    X = np.full((steps, lay.size), np.nan)
    E = np.full((steps, 3), np.nan)
    EC = np.full((steps, 3), np.nan)
    QC = np.full((steps, n), np.nan)
    OM = np.full((steps, 4), np.nan)
    TC = np.full((steps, n), np.nan)
    DG = np.zeros((steps, DIAG.size()))
    LD = np.full(steps, np.nan)
    WM = np.full((steps, 3), np.nan)
    WN = np.full((steps, 3), np.nan)
    contact = 0
    for k in range(steps):
        t_us = core.t_us
        x = core.x
        X[k] = x
        E[k] = euler_from_quat(x[lay.quat])                     # score sample: true state, start of step
        m = core.measurement()
        WM[k] = hil.vec_from_mav(m.rates.astype(np.float64))   # what the control kernel reads (core_vector's)
        target = fs.target(t_us)
        EC[k] = target.euler                                     # the raw command
        c0 = time.perf_counter()
        cs, out, diag, controls, _ = ctl.wire_step(cs, gains, m, target, True, nominal)
        LD[k] = (time.perf_counter() - c0) / ctl.DT
        _, tc, _ = hil.decode_controls(controls, n)
        core.advance(controls)
        DG[k] = diag.x
        QC[k] = target.q
        OM[k] = core.omega_rx
        WN[k] = core.wind_ned
        TC[k] = tc
        contact += core.contact
    c = core.counters
    return {"T": T, "X": X, "E": E, "DG": DG, "OM": OM, "TC": TC, "EC": EC, "QC": QC, "LD": LD, "WM": WM, "WN": WN,
            "sat_plant": c.sat_rotor, "contact": contact, "vel_sat": c.vel_saturated, "realism": core.realism_report()}


def run(scenario: Flyable, controller: str = "baseline", duration_s: float | None = None,
        params: dict[str, float] | None = None, model: Model | None = None,
        plant_scenario: pscen.PlantScenario | None = None, sample: int | None = None,
        realism: Realism | None = None, realism_seed: int = 0) -> RunResult:
    """Fly one scenario with one controller in-process for duration_s of simulated time (400 Hz steps; None: the
    scenario's own duration).

    scenario: a `Flyable` (a shipped name, a file's path with `sample` k or None for its nominal flight, a resolved
    flight). params: parameter overrides on top of the scenario's (e.g. {"SMC_EPS": 0.2}); model: the plant
    (default: the scenario's vehicle; the fcu's nominal model is always the thesis' default vehicle without
    payload); plant_scenario: replaces the scenario's plant half (uncertainty, payload, initial state); realism: the
    plant's realism options (None: off, as every scripted flight; `plant --realism on` is `Realism(enabled=True)`)
    drawn from realism_seed (`plant --seed`).
    """
    fs, ps = flight(scenario, sample)
    ps = plant_scenario or ps
    if duration_s is None:
        duration_s = fs.duration_s
        if not math.isfinite(duration_s):
            raise ValueError(f"scenario {fs.name} has no end (duration = \"inf\"): give a duration")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s!r}")
    gains = gains_from_params({**fs.params(controller), **(params or {})})
    model = model or ps.model()
    steps = int(round(duration_s * 1e6 / DT_US))
    if realism is not None and realism.enabled:
        tr = _stepped(fs, ps, model, gains, steps, realism, realism_seed)
    else:
        tr = _compiled(fs, ps, model, gains, steps)
    T, X, E, DG, OM, TC, EC, QC, LD = (tr[k] for k in ("T", "X", "E", "DG", "OM", "TC", "EC", "QC", "LD"))
    sat_plant, contact, vel_sat = tr["sat_plant"], tr["contact"], tr["vel_sat"]
    counts = {"sat_rotor": int(DG[:, D.SAT_ROTOR].sum()), "sat_joint": int(DG[:, D.SAT_JOINT].sum()),
              "sat_rotor_plant": int(sat_plant), "projections": int(DG[:, D.PROJECTIONS].sum()),
              "fallback_steps": int(DG[:, D.FALLBACK].sum()), "nonfinite_steps": int(DG[:, D.NONFINITE].sum()),
              "contact_steps": int(contact), "vel_saturated": int(vel_sat),
              "cut_steps": int(np.count_nonzero(DG[:, D.CUT]))}     # the safety envelope cut the motors (SAF_EN)

    def v3(i: int) -> np.ndarray:
        return DG[:, i:i + 3].copy()
    sc = fs.scenario
    return RunResult(scenario=fs.name, controller=controller, params=dict(gains.values), seed=gains.seed,
                     gamma=fs.gamma(controller), time_us=T, x=X, euler=E, euler_cmd=EC,
                     euler_cmd_filtered=v3(D.EULER_C), q_cmd=QC, omega_c=OM, tau_c=TC, sigma1=v3(D.SIGMA1),
                     sigma2=v3(D.SIGMA2), nn_delta=v3(D.NN_DELTA), W_norm=DG[:, D.W_NORM].copy(),
                     V_norm=DG[:, D.V_NORM].copy(), counts=counts, version=version(),
                     fallback_reason=DG[:, D.FALLBACK_REASON].astype(np.int8), Omega_c=v3(D.OMEGA_C), load=LD,
                     file={**sc.meta(), "source": sc.source}, sampled=dict(sc.sampled),
                     score_against=sc.score.against, score_window=sc.score.window, gear_h=model.gear_h,
                     w_B_meas=tr["WM"], wind_ned=tr["WN"], realism=tr["realism"])
