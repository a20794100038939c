"""The plant side of one lockstep step, without I/O: measure the state, apply the fcu's answer, integrate.

The process shell (`plant.process.cli`) moves the bytes; this holds the state and the counters, and calls only the
contract's rounding (`plant.hil.contract`) and the physics kernels (`plant.kernels`, as `plant.dynamics.Plant`
does), in one compiled call per measurement (`measure_kernel`) and one per step (`lockstep_kernel`). The in-process
path (`gcs.sim`) flies this same `PlantCore`, so both paths fly the same numbers to the bit.

Plant realism (`plant.realism`: drag, wind, sensor errors, rotor faults; off unless asked) in the step k
(t_k = k dt), with p the packed options, s the realism state and seed the run's seed:

| when | call | what it gives | where it goes |
|---|---|---|---|
| it measures x(t_k) | `config.sensor_errors` | the 11 channels' errors e | what the fcu receives (`measure_kernel`) |
| t_k's answer arrives | `config.advance_step` | wind; commands received; eta | held over [t_k, t_k+1] |
| every RK4 stage | `kernels.deriv_kernel` | drag wrench; mixer with eta | the truth |

The truth x stays the plant's (trajectory file, recording); the errors never reach it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from plant import dynamics, kernels
from plant.hil.contract import GRIPPER_CHANNEL, Measurement, controls, decode_controls, measure_into
from plant.model import Model, default_model
from plant.payload import NO_PAYLOAD
from plant.realism import config as RC
from plant.realism import faults as RF
from plant.realism import noise as RN
from plant.realism import wind as RW
from plant.scenarios import PlantScenario
from plant.state import X

# What the kernels accumulate about the realism over a run (the one definition of the layout): measurements and
# the sum of each channel's squared sensor error; steps, the sum and maximum of the wind speed, the sum of the
# squared gust (wind minus the steady wind), the largest ground speed and airspeed.
ST_MEAS = 0
ST_ERR2 = 1
ST_STEPS = ST_ERR2 + RN.N_CH
ST_WIND = ST_STEPS + 1
ST_WIND_MAX = ST_WIND + 1
ST_GUST2 = ST_WIND_MAX + 1
ST_SPEED_MAX = ST_GUST2 + 1
ST_AIR_MAX = ST_SPEED_MAX + 1
STATS_SIZE = ST_AIR_MAX + 1
_F_NOISE = RC.OFF_FLAGS + RC.F_NOISE


@njit(cache=True)
def measure_kernel(x, n, accel_B, rp, seed, rs, t_us, err, stats, quat32, rates32, acc32, geo, vel16, arm32):
    """What the plant sends for the true state x at t_us, into the wire arrays (`plant.hil.contract.measure_into`):
    with sensor noise on, the errors of this measurement (`plant.realism.config.sensor_errors`, advancing the noise
    block of rs in place; err gets them, `plant.realism.noise.CHANNELS`) applied to a copy of what the sensors
    see first. x is not touched. Returns how many velocity components saturated int16.

    Body rates (both messages' gyro and rates) w_B + e_gyro; accelerometer accel_B + e_acc (body FLU, m/s^2);
    attitude q (x) exp(e_att) (a small body rotation, the estimator's error); altitude z + e_baro (m, up);
    vertical velocity v_z + e_vel (m/s, up).
    """
    RC.sensor_errors(rp, seed, rs, t_us, rs, err)
    if rp[_F_NOISE] == 0.0:
        return measure_into(x, n, accel_B, quat32, rates32, acc32, geo, vel16, arm32)
    xm = x.copy()
    acc = np.empty(3)
    for i in range(3):
        xm[X.W_B + i] = x[X.W_B + i] + err[RN.GYRO + i]
        acc[i] = accel_B[i] + err[RN.ACC + i]
    RN.perturb_quat(x[X.QUAT:X.QUAT + 4], err[RN.ATT:RN.ATT + 3], xm[X.QUAT:X.QUAT + 4])
    xm[X.P_W + 2] = x[X.P_W + 2] + err[RN.BARO]
    xm[X.V_W + 2] = x[X.V_W + 2] + err[RN.VEL_UP]
    stats[ST_MEAS] += 1.0
    for j in range(RN.N_CH):
        stats[ST_ERR2 + j] += err[j] * err[j]
    return measure_into(xm, n, acc, quat32, rates32, acc32, geo, vel16, arm32)


@njit(cache=True)
def lockstep_kernel(I6, R0, p, I_pay, rotor, arm_act, g, cp, ground, x, controls, delta3, rp, seed, rs_in, t_us,
                    dt, xout, rs_out, accel, wind_ned, omega_rx, stats, info):
    """The plant's step in one call: decode the fcu's float32 controls (`decode_controls`); the realism's part of
    the step (`plant.realism.config.advance_step` at altitude x_z: the wind, NED, into wind_ned, and the rotor
    commands the rotors receive, into omega_rx; the next realism state into rs_out); clip and integrate with them
    (`plant.kernels.plant_step_kernel`); the accelerometer of the new state (left alone if the step diverged,
    info[0] = -1). info (int64[3]): [contact, rotor commands clipped, joint commands clipped]."""
    n = (x.shape[0] - X.SIZE) // X.SIZE_N
    wc, tc, _ = decode_controls(controls, n)
    for j in range(rs_in.shape[0]):
        rs_out[j] = rs_in[j]
    eta = np.empty(4)
    RC.advance_step(rp, seed, rs_out, t_us, x[X.P_W + 2], wc, rs_out, wind_ned, omega_rx, eta)
    wind_W = np.empty(3)
    RW.wind_ned_to_nwu(wind_ned, wind_W)
    kernels.plant_step_kernel(I6, R0, p, I_pay, rotor, arm_act, g, cp, ground, x, omega_rx, tc, delta3, rp, wind_W,
                              eta, dt, xout, info)
    if info[0] >= 0:
        kernels.specific_force(xout, x, dt, g, accel)
        st = RC.OFF_WIND
        w2 = gu2 = v2 = a2 = 0.0
        for i in range(3):
            w2 += wind_ned[i] * wind_ned[i]
            d = wind_ned[i] - rp[st + RW.P_WN + i]
            gu2 += d * d
            v = xout[X.V_W + i]
            v2 += v * v
            a = v - wind_W[i]
            a2 += a * a
        w = math.sqrt(w2)
        stats[ST_STEPS] += 1.0
        stats[ST_WIND] += w
        stats[ST_WIND_MAX] = max(stats[ST_WIND_MAX], w)
        stats[ST_GUST2] += gu2
        stats[ST_SPEED_MAX] = max(stats[ST_SPEED_MAX], math.sqrt(v2))      # realism off too: what drag changes
        stats[ST_AIR_MAX] = max(stats[ST_AIR_MAX], math.sqrt(a2))


@dataclass
class PlantCounters:
    """What the plant reports: steps, saturations, ground events."""

    steps: int = 0
    sat_rotor: int = 0          # rotor commands clipped (per rotor, per step)
    sat_joint: int = 0          # joint torque commands clipped (per joint, per step)
    vel_saturated: int = 0      # int16 cm/s velocity components that saturated on the wire
    touchdowns: int = 0
    liftoffs: int = 0
    resets: int = 0             # returns to the start state (a vehicle reset asked by the fcu)


class PlantCore:
    """State, time and scenario of the simulated vehicle; one `measurement` and one `advance` per fcu answer.

    scenario: the plant's half of a named scenario (plant.scenarios): its uncertainty Delta(t) and the payload,
    held by schedule or while the gripper channel says hold. The step is `plant.dynamics.Plant`'s arithmetic (the
    same kernels), with the realism options `realism` (default: off, the thesis' clean plant) drawn from `seed`.
    The plant process and the in-process path (`gcs.sim`) both fly this class.
    """

    def __init__(self, model: Model, x0: np.ndarray, scenario: PlantScenario, ground: bool = True,
                 realism: RC.Realism | None = None, seed: int = 0) -> None:
        self.model = model
        self.x0 = np.array(x0, dtype=float)
        self.x = self.x0.copy()
        self.t_us = 0
        self.scenario = scenario
        self.plant = dynamics.Plant(model, scenario.delta, ground)
        self.holding = False
        self.contact = False
        self.counters = PlantCounters()
        self.realism = realism if realism is not None else RC.Realism()
        if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2**63):
            raise ValueError(f"seed must be a whole number 0 <= seed < 2^63, got {seed!r}")
        self.seed = int(seed)
        self.rp = RC.pack(self.realism, dynamics.DT_US)
        self._omega0 = float(np.mean(self.x0[X.OMEGA + X.OMEGA_N * model.n_links:][:4]))
        self.rs = RC.initial_state(self.seed, self.rp, self._omega0)
        self._rs_next = np.empty_like(self.rs)
        self.sensor_error = np.zeros(RN.N_CH)      # the errors of the last measurement (noise.CHANNELS)
        self.wind_ned = np.zeros(3)                # the wind over the last step (m/s, NED)
        self.omega_rx = np.zeros(4)                # the rotor commands the rotors received over it (rad/s)
        self.stats = np.zeros(STATS_SIZE)
        self._dt = dynamics.DT_US * 1e-6
        self._info = np.empty(3, dtype=np.int64)
        self._accel_B = np.empty(3)             # accelerometer reading at rest to start: a_W = 0
        kernels.specific_force(self.x, self.x, self._dt, model.g, self._accel_B)

    def measurement(self) -> Measurement:
        """What the fcu receives for the current step (sensor errors, then the contract's one rounding); call once
        per step: each call is the next sample of the sensors."""
        n = self.model.n_links
        quat32, rates32, acc32 = np.empty(4, np.float32), np.empty(3, np.float32), np.empty(3, np.float32)
        geo, vel16, arm32 = np.empty(3, np.int64), np.empty(3, np.int16), np.empty(3 * n, np.float32)
        sat = measure_kernel(self.x, n, self._accel_B, self.rp, self.seed, self.rs, self.t_us, self.sensor_error,
                             self.stats, quat32, rates32, acc32, geo, vel16, arm32)
        self.counters.vel_saturated += int(sat)
        return Measurement(self.t_us, quat32, rates32, rates32, acc32, int(geo[0]), int(geo[1]), int(geo[2]),
                           vel16, arm32, int(sat))

    def advance(self, controls: np.ndarray) -> None:
        """Integrate from t_k to t_k+1 with the fcu's float32 controls held (the numbers of
        `plant.hil.contract.decode_controls`).

        One kernel call: decode, the realism's step (wind, faults), clip and count, RK4 (`plant.dynamics.Plant`'s
        arithmetic), accelerometer. Raises `plant.dynamics.Diverged` (state, realism state and time unchanged) if
        the step went non-finite.
        """
        m = self.model
        grip = bool(controls[GRIPPER_CHANNEL] >= 0.5)
        I_p = self.scenario.payload_inertia(m, self.t_us, grip)
        self.holding = I_p is not NO_PAYLOAD           # over this step (the recorder's row of t_k says so)
        out = np.empty_like(self.x)
        info = self._info
        lockstep_kernel(m.inertia6, m.link_R0, m.link_p, I_p, m.rotor, m.arm_act, m.g, m.contact, self.plant.ground,
                        self.x, controls, self.plant.delta3(self.t_us), self.rp, self.seed, self.rs, self.t_us,
                        self._dt, out, self._rs_next, self._accel_B, self.wind_ned, self.omega_rx, self.stats, info)
        if info[0] < 0:
            raise dynamics.diverged(m, self.x, dynamics.DT_US)
        self.rs, self._rs_next = self._rs_next, self.rs
        contact = info[0] == 1
        c = self.counters
        c.steps += 1
        c.sat_rotor += int(info[1])
        c.sat_joint += int(info[2])
        if contact and not self.contact:
            c.touchdowns += 1
        elif self.contact and not contact:
            c.liftoffs += 1
        self.contact = bool(contact)
        self.x = out
        self.t_us += dynamics.DT_US

    def reset_to_start(self) -> None:
        """A vehicle reset: the start state again, gripper open, the rotor-delay buffers refilled with the start's
        rotor speed; simulated time (and with it the sensors' and the wind's processes) runs on by this step."""
        self.x = self.x0.copy()
        self.holding = False
        self.contact = False
        RF.faults_init(self._omega0, self.rs[RC.S_FAULTS:])
        kernels.specific_force(self.x, self.x, self._dt, self.model.g, self._accel_B)
        self.counters.resets += 1
        self.t_us += dynamics.DT_US

    def realism_report(self) -> dict[str, object]:
        """The realism of this run for the summary: the options in force and what they did (`stats`)."""
        r = self.realism
        st = self.stats
        on = r.enabled
        nm, ns = max(st[ST_MEAS], 1.0), max(st[ST_STEPS], 1.0)
        err = np.sqrt(st[ST_ERR2:ST_ERR2 + RN.N_CH] / nm)
        wp = r.wind_params
        return {
            "enabled": on, "seed": self.seed, "drag": on and r.drag, "wind": on and r.wind, "noise": on and r.noise,
            "wind_steady_ned_m_s": list(wp.steady_ned) if on and r.wind else [0.0, 0.0, 0.0],
            "turbulence_W20_m_s": wp.W20 if on and r.wind else 0.0,
            "rotor_faults": [{"rotor": f.rotor, "t_start_s": f.t_start, "eta": f.eta, "stopped": f.stopped,
                              "delay_steps": f.delay_steps, "delay_from_s": f.delay_start} for f in r.faults]
            if on else [],
            "wind_speed_mean_m_s": float(st[ST_WIND] / ns), "wind_speed_max_m_s": float(st[ST_WIND_MAX]),
            "gust_rms_m_s": float(math.sqrt(st[ST_GUST2] / ns)),
            "ground_speed_max_m_s": float(st[ST_SPEED_MAX]), "airspeed_max_m_s": float(st[ST_AIR_MAX]),
            "sensor_error_rms": {
                "gyro_deg_s": [float(v) for v in np.degrees(err[RN.GYRO:RN.GYRO + 3])],
                "accel_m_s2": [float(v) for v in err[RN.ACC:RN.ACC + 3]],
                "attitude_deg": [float(v) for v in np.degrees(err[RN.ATT:RN.ATT + 3])],
                "baro_alt_m": float(err[RN.BARO]), "vel_up_m_s": float(err[RN.VEL_UP])},
        }


def warm() -> None:
    """Compile (or load from cache) every kernel the plant process calls: the physics, the contract, the step."""
    from plant import frames
    from plant.hil import contract
    from plant.state import initial_state

    dynamics.warm()
    frames.warm()
    contract.warm()
    model = default_model()
    for r in (RC.Realism(), RC.Realism(enabled=True, faults=(RF.RotorFault(1, 0.0, eta=0.9, delay_steps=1),))):
        core = PlantCore(model, initial_state(model), PlantScenario("warm", "compile the kernels"), realism=r)
        core.measurement().core_vector()
        core.advance(controls(np.full(4, model.omega_hover), np.zeros(model.n_links), False))
        core.reset_to_start()
