"""A whole in-process flight in one compiled call: `gcs.sim.run`'s loop with the plant, the HIL rounding and the
control step all inside numba.

Each step k is what `gcs.sim.run` does, with the same compiled functions in the same order, so the trajectory is
the same bit for bit (and so the wire's): the true state x -> `plant.hil.contract.measure_into` (the wire's one
rounding) -> `fcu.kernels.wire_kernel` (core vector, control step, HIL_ACTUATOR_CONTROLS encoding) ->
`plant.hil.contract.decode_controls` -> `plant.kernels.plant_step_kernel` (clip, one RK4 step of the AB dynamics).
What depends only on time - the targets, the gripper command, Delta at the RK4 stage times, the payload schedule -
is laid out per step before the call (`Timeline`), once per scenario and duration, and shared by every controller
that flies it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from fcu import controller as ctl
from fcu import scenarios as fscen
from fcu.kernels import wire_kernel
from fcu.layouts import DIAG
from fcu.params import Gains
from plant import scenarios as pscen
from plant.dynamics import DT_US, FULL_EFFICIENCY, NO_WIND, REALISM_OFF, diverged
from plant.frames import euler_from_quat
from plant.hil.contract import MEAS, N_CONTROLS, decode_controls, measure_into
from plant.kernels import plant_step_kernel
from plant.model import Model
from plant.payload import NO_PAYLOAD
from plant.state import X, initial_state

#: counts[i] of `flight_kernel`: the sums `gcs.sim.RunResult.counts` reports.
C_SAT_ROTOR_PLANT, C_CONTACT, C_VEL_SAT, N_COUNTS = 0, 1, 2, 3


@njit(cache=True)
def flight_kernel(I6, R0, p, rotor, arm_act, g, cp, ground, I_pay_on, held, by_gripper, rp, wind_W, eta,
                  dt_plant, G, V0, nI6, nR0, np_, nrotor, tau_max, I0, I0inv, m_total, grav, dt,
                  x0, s0, tgts, grips, d3s, n_core, Xs, Es, DGs, OMs, TCs, counts) -> int:
    """Fly len(tgts) steps from plant state x0 and controller state s0 (armed throughout, as `gcs.sim.run`).

    Plant model (I6 .. cp, ground) as `plant_step_kernel` takes it, with the realism options rp, the wind and
    the rotor efficiencies held (off: `plant.dynamics.REALISM_OFF`, NO_WIND, FULL_EFFICIENCY); the payload's 6x6
    inertia I_pay_on, held on step k while held[k] (a schedule) or, with by_gripper, while the fcu's gripper channel
    holds; the fcu's gains G, V0 and nominal model (nI6 .. dt) as `wire_kernel` takes them; per step k the target
    vector tgts[k], the gripper command grips[k] and Delta at the step's three RK4 stage times d3s[k]; n_core the
    measurement's core-vector size (`plant.hil.contract.MEAS`). Writes per step the state at t_k (Xs), its Euler
    angles (Es), the control diagnostics (DGs), the rotor and joint commands as the plant applied them (OMs, TCs),
    and the sums in counts (C_*). Returns the steps flown: all of them; fewer when the state went non-finite (that
    step's row is the last written); minus the step + 1 when the RK4 step diverged.
    """
    steps = tgts.shape[0]
    nx = x0.shape[0]
    n = (nx - X.SIZE) // X.SIZE_N
    x = x0.copy()
    xn = np.empty(nx)
    s = s0.copy()
    sn = np.empty_like(s0)
    zeros3 = np.zeros(3)
    no_pay = np.zeros_like(I_pay_on)
    quat32 = np.empty(4, np.float32)
    rates32 = np.empty(3, np.float32)
    acc32 = np.empty(3, np.float32)
    geo = np.empty(3, np.int64)
    vel16 = np.empty(3, np.int16)
    arm32 = np.empty(3 * n, np.float32)
    out = np.empty(4 + n)
    diag = np.empty(DGs.shape[1])
    core = np.empty(n_core)
    controls = np.empty(N_CONTROLS, np.float32)
    info = np.empty(3, np.int64)
    for k in range(steps):
        Xs[k] = x
        counts[C_VEL_SAT] += measure_into(x, n, zeros3, quat32, rates32, acc32, geo, vel16, arm32)
        wire_kernel(G, V0, nI6, nR0, np_, nrotor, tau_max, I0, I0inv, m_total, grav, dt, s, quat32, rates32,
                    geo[0], geo[1], geo[2], vel16, arm32, tgts[k], True, grips[k], sn, out, diag, core, controls)
        s, sn = sn, s
        wc, tc, grip = decode_controls(controls, n)
        hold = grip if by_gripper else held[k]
        plant_step_kernel(I6, R0, p, I_pay_on if hold else no_pay, rotor, arm_act, g, cp, ground, x, wc, tc,
                          d3s[k], rp, wind_W, eta, dt_plant, xn, info)
        if info[0] < 0:
            return -(k + 1)
        DGs[k] = diag
        OMs[k] = wc
        TCs[k] = tc
        counts[C_SAT_ROTOR_PLANT] += info[1]
        counts[C_CONTACT] += info[0]
        x, xn = xn, x
        for i in range(nx):
            if not math.isfinite(x[i]):
                _euler(Xs, Es, k + 1)
                return k + 1
    _euler(Xs, Es, steps)
    return steps


@njit(cache=True)
def _euler(Xs, Es, k):
    """Es[:k] = the Euler angles of Xs[:k]'s quaternions (`plant.frames.euler_from_quat`), after the loop."""
    for j in range(k):
        Es[j] = euler_from_quat(Xs[j, X.QUAT:X.QUAT + 4])


@dataclass(frozen=True)
class Timeline:
    """What a flight's steps take from its scenario, laid out per step k (t_k = k * 2500 µs): the targets'
    kernel vectors, the gripper command, the raw Euler and joint commands (what the score is taken against),
    Delta at the RK4 stage times t_k, t_k + dt/2, t_k + dt, and the payload schedule."""

    time_us: np.ndarray        # (K,) int64
    tgts: np.ndarray           # (K, TARGET size)
    grips: np.ndarray          # (K,) bool
    euler_cmd: np.ndarray      # (K, 3)
    q_cmd: np.ndarray          # (K, n)
    d3s: np.ndarray            # (K, 3, 3)
    held: np.ndarray           # (K,) bool: the schedule's (by_gripper ignores it)
    I_pay_on: np.ndarray       # (6, 6) the payload's spatial inertia at the end effector (zeros: none)
    by_gripper: bool


#: The timelines built, by the identity of what they were built from (the entry holds those objects, so that an id
#: is never reused for another scenario while its timeline is kept).
_TIMELINES: dict[tuple, tuple[object, object, object, Timeline]] = {}


def timeline(fs: fscen.FlightScenario, ps: pscen.PlantScenario, model: Model, steps: int) -> Timeline:
    """The per-step layout of a scenario's first `steps` steps (kept: the next controller reuses it)."""
    key = (id(fs), id(ps), id(model), steps)
    hit = _TIMELINES.get(key)
    if hit is not None and hit[0] is fs and hit[1] is ps and hit[2] is model:
        return hit[3]
    n = model.n_links
    T = np.arange(steps, dtype=np.int64) * DT_US
    targets = [fs.target(int(t)) for t in T]
    tgts = np.array([tg.vector for tg in targets]) if steps else np.zeros((0, 0))
    grips = np.array([bool(tg.gripper) for tg in targets], dtype=np.bool_)
    euler_cmd = np.array([tg.euler for tg in targets]).reshape(steps, 3)
    q_cmd = np.array([tg.q for tg in targets]).reshape(steps, n)
    d3s = np.zeros((steps, 3, 3))
    if ps.delta is not None:
        h = DT_US // 2
        half = np.array([ps.delta((j * h) * 1e-6) for j in range(2 * steps + 1)]).reshape(2 * steps + 1, 3)
        d3s[:, 0] = half[0:2 * steps:2]
        d3s[:, 1] = half[1:2 * steps + 1:2]
        d3s[:, 2] = half[2:2 * steps + 1:2]
    if ps.payload is not None:
        I_pay_on = np.array(ps.payload.payload.spatial_inertia(model), dtype=float)
        held = np.array([ps.payload.held(int(t) * 1e-6) for t in T], dtype=np.bool_)
    else:
        I_pay_on = np.zeros_like(NO_PAYLOAD)
        held = np.zeros(steps, dtype=np.bool_)
    tl = Timeline(T, np.ascontiguousarray(tgts), grips, euler_cmd, q_cmd, d3s, held, I_pay_on,
                  bool(ps.grasp_by_gripper))
    if len(_TIMELINES) >= 8:
        _TIMELINES.clear()
    _TIMELINES[key] = (fs, ps, model, tl)
    return tl


@dataclass
class Flown:
    """What `fly` returns: the traces `gcs.sim.RunResult` is built from, the steps flown and the wall time."""

    x: np.ndarray
    euler: np.ndarray
    diag: np.ndarray
    omega_c: np.ndarray
    tau_c: np.ndarray
    counts: np.ndarray
    flown: int
    wall_s: float


def fly(tl: Timeline, gains: Gains, model: Model, x0: np.ndarray | None = None,
        nominal: ctl.Nominal | None = None) -> Flown:
    """One flight of a timeline with these gains from plant state x0 (default: `plant.state.initial_state`)
    through `flight_kernel` (traces NaN after a non-finite state).

    Raises plant.dynamics.Diverged where a plant step from Python would."""
    nom = nominal or ctl.default_nominal()
    steps = tl.time_us.size
    x0 = initial_state(model) if x0 is None else np.asarray(x0, dtype=float)
    nx = x0.size
    Xs = np.full((steps, nx), np.nan)
    Es = np.full((steps, 3), np.nan)
    DGs = np.zeros((steps, DIAG.size()))
    OMs = np.full((steps, 4), np.nan)
    TCs = np.full((steps, model.n_links), np.nan)
    counts = np.zeros(N_COUNTS, dtype=np.int64)
    s0 = ctl.initial_state(nom.model.n_links).x
    t0 = time.perf_counter()
    done = flight_kernel(model.inertia6, model.link_R0, model.link_p, model.rotor, model.arm_act, model.g,
                         model.contact, True, tl.I_pay_on, tl.held, tl.by_gripper, REALISM_OFF, NO_WIND,
                         FULL_EFFICIENCY, DT_US * 1e-6,
                         gains.packed, gains.V0, *nom.kernel_args(ctl.DT), x0, s0, tl.tgts, tl.grips, tl.d3s,
                         MEAS.size(model.n_links), Xs, Es, DGs, OMs, TCs, counts)  # type: ignore[call-arg]
    wall = time.perf_counter() - t0
    if done < 0:
        k = -done - 1
        raise diverged(model, Xs[k], DT_US)
    return Flown(Xs, Es, DGs, OMs, TCs, counts, int(done), wall)


def warm() -> None:
    """Compile (or load from cache) the flight kernel for the types `fly` passes."""
    from fcu.params import gains_from_params
    from plant.model import default_model

    model = default_model()
    fs, ps = fscen.get("1"), pscen.get("1")
    fly(timeline(fs, ps, model, 4), gains_from_params(fs.params("baseline")), model)

