"""Plant realism: aerodynamic drag, Dryden wind turbulence, sensor errors and rotor faults (pure, seeded kernels).

Every random number is a deterministic function of (seed, stream, counter) (`plant.realism.rng`), so the lockstep
MAVLink path and the in-process path draw the same numbers to the bit. `plant.realism.config` holds the one
parameter dataclass (`Realism`), its packing to the float64 vector the kernels read, and the combined state;
`plant.realism.options` turns the plant's command-line flags into a `Realism`.

Where each part enters the plant step (k = t_us // 2500, p = config.pack(realism), s = config.initial_state(seed,
p)); the plant's `plant.sim.lockstep` (`measure_kernel`, `lockstep_kernel`, `PlantCore`) and
`plant.kernels.deriv_kernel` do this, for the plant process and the in-process path (`gcs.sim`) alike:
- measure x(t_k): `config.sensor_errors(p, seed, s, t_k, s, e)`, then gyro (and the reported rates) += e[0:3]
  and the accelerometer += e[3:6] (body FLU, before `plant.hil`'s FRD conversion), attitude
  q := noise.perturb_quat(q, e[6:9]), altitude += e[9], vertical velocity (up) += e[10].
- advance from t_k: `config.advance_step(p, seed, s, t_k, h = x[P_W + 2], omega_c, s, wind_ned, omega_c_rx, eta)`;
  the rotor actuators follow omega_c_rx (faults, delay) instead of omega_c; wind (NWU, `wind.wind_ned_to_nwu`)
  and eta are held over the step's four RK4 stages.
- in the derivative (every RK4 stage, that stage's state): v_B = drag.air_velocity_B(quat, v_W, wind_nwu),
  f0 += drag.drag_wrench(p[OFF_DRAG:OFF_DRAG + DRAG_SIZE], v_B, w_B, omega) ([M; F], body), and the mixer is
  faults.mixer_eta(rotor, omega, eta) (eta = 1: plant.kernels.mixer's numbers to the bit).
- numba re-checks only a cached function's own file, and these kernels inline rng.py and each other: every
  plant/realism/*.py is among `plant.runtime.cache.kernel_sources()`.
"""
