"""A whole flight in one compiled call (`gcs.flight`) against its two kernels timed alone, in one run.

Run: `python bench/sweep.py [--case 5] [--controller adaptive] [--duration 20] [--repeat 5]`. Prints
- `compiled_rt_factor:` simulated seconds per wall second of `gcs.flight.fly` (one core; target >= 150, aim 200),
  best of --repeat, and the same with the per-step timeline built too (the first controller of a scenario pays it);
- `control_us:` `fcu.kernels.wire_kernel` alone (core vector, control step, controls encoding), in a compiled loop;
- `physics_us:` `plant.kernels.plant_step_kernel` alone (clip, RK4 of the AB dynamics), in a compiled loop;
- `ratio_vs_kernels:` the flight's µs per step over control_us + physics_us (target <= 1.2);
- `sweep_flights_per_s:` `gcs sweep`'s engine (Dask, local cluster) on --sweep-samples samples of
  bench/sweeps/payload-mass.toml x 2 controllers with 1 and 2 worker processes, `parallel_efficiency:` the 2-worker
  rate over twice the 1-worker rate (target >= 0.8), and the time Dask adds per flight (1 worker against the same
  batches flown in this process).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from numba import njit  # noqa: E402

from fcu import controller as ctl  # noqa: E402
from fcu import scenarios as fscen  # noqa: E402
from fcu.kernels import wire_kernel  # noqa: E402
from fcu.layouts import DIAG  # noqa: E402
from fcu.params import gains_from_params  # noqa: E402
from gcs import flight  # noqa: E402
from plant import scenarios as pscen  # noqa: E402
from plant.dynamics import DT_US, FULL_EFFICIENCY, NO_WIND, REALISM_OFF  # noqa: E402
from plant.hil.contract import MEAS, measure_into  # noqa: E402
from plant.kernels import plant_step_kernel  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.state import initial_state  # noqa: E402


@njit
def _control_loop(reps, G, V0, nI6, nR0, np_, nrotor, tau_max, I0, I0inv, m_total, grav, dt, s0, quat32, rates32,
                  lat, lon, alt, vel16, arm32, tgt, n_core, n_diag) -> float:
    """reps wire_kernel calls on one measurement (the state carried on); returns a checksum."""
    s = s0.copy()
    sn = np.empty_like(s)
    out = np.empty(6)
    diag = np.empty(n_diag)
    core = np.empty(n_core)
    controls = np.empty(16, np.float32)
    acc = 0.0
    for _ in range(reps):
        wire_kernel(G, V0, nI6, nR0, np_, nrotor, tau_max, I0, I0inv, m_total, grav, dt, s, quat32, rates32,
                    lat, lon, alt, vel16, arm32, tgt, True, False, sn, out, diag, core, controls)
        s, sn = sn, s
        acc += out[0]
    return acc


@njit
def _physics_loop(reps, I6, R0, p, I_pay, rotor, arm_act, g, cp, x0, wc, tc, d3, rp, wind, eta, dt) -> float:
    """reps plant_step_kernel calls from x0 with hover commands (each from the same state); returns a checksum."""
    xn = np.empty_like(x0)
    info = np.empty(3, np.int64)
    acc = 0.0
    for _ in range(reps):
        plant_step_kernel(I6, R0, p, I_pay, rotor, arm_act, g, cp, True, x0, wc, tc, d3, rp, wind, eta, dt, xn,
                          info)
        acc += xn[0]
    return acc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="5", help="scenario (default 5: the thesis' NN against Delta2)")
    ap.add_argument("--controller", default="adaptive", help="controller (default adaptive: the thesis' NN)")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per flight (default 20)")
    ap.add_argument("--repeat", type=int, default=5, help="flights timed; the best is reported (default 5)")
    ap.add_argument("--sweep-samples", type=int, default=16, help="samples of the sweep timing (default 16; 0: skip)")
    args = ap.parse_args()
    model = default_model()
    fs, ps = fscen.get(args.case), pscen.get(args.case)
    gains = gains_from_params(fs.params(args.controller))
    steps = int(round(args.duration * 1e6 / DT_US))
    flight.warm()

    walls, builds = [], []
    for _ in range(args.repeat):
        flight._TIMELINES.clear()
        t0 = time.perf_counter()
        tl = flight.timeline(fs, ps, model, steps)
        builds.append(time.perf_counter() - t0)
        walls.append(flight.fly(tl, gains, model).wall_s)
    fly_s, build_s = min(walls), float(np.median(builds))
    flight_us = fly_s / steps * 1e6

    nom = ctl.default_nominal()
    x = initial_state(model)
    quat32, rates32, acc32 = np.empty(4, np.float32), np.empty(3, np.float32), np.empty(3, np.float32)
    geo, vel16, arm32 = np.empty(3, np.int64), np.empty(3, np.int16), np.empty(3 * model.n_links, np.float32)
    measure_into(x, model.n_links, np.zeros(3), quat32, rates32, acc32, geo, vel16, arm32)
    tgt = tl.tgts[steps // 2].copy()
    cargs = (gains.packed, gains.V0, *nom.kernel_args(ctl.DT), ctl.initial_state(model.n_links).x, quat32, rates32,
             int(geo[0]), int(geo[1]), int(geo[2]), vel16, arm32, tgt, MEAS.size(model.n_links), DIAG.size())
    hover = np.full(4, float(np.sqrt(model.m_total * model.g / (4 * model.rotor[0]))))
    pargs = (model.inertia6, model.link_R0, model.link_p, tl.I_pay_on * 0.0, model.rotor, model.arm_act, model.g,
             model.contact, x, hover, np.zeros(model.n_links), tl.d3s[steps // 2].copy(), REALISM_OFF, NO_WIND,
             FULL_EFFICIENCY, DT_US * 1e-6)
    reps = steps
    _control_loop(10, *cargs)
    _physics_loop(10, *pargs)
    ctrl, phys = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        _control_loop(reps, *cargs)
        ctrl.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        _physics_loop(reps, *pargs)
        phys.append(time.perf_counter() - t0)
    control_us, physics_us = min(ctrl) / reps * 1e6, min(phys) / reps * 1e6

    print(f"flight: case {args.case}, {args.controller}, {args.duration:g} s = {steps} steps; best of {args.repeat}")
    print(f"compiled_rt_factor: {args.duration / fly_s:.0f}x real time ({flight_us:.2f} µs per 400 Hz step; "
          f"target >= 150x = 16.7 µs); with the timeline built first: {args.duration / (fly_s + build_s):.0f}x "
          f"(timeline {build_s * 1e3:.0f} ms)")
    print(f"control_us: {control_us:.2f}")
    print(f"physics_us: {physics_us:.2f}")
    print(f"ratio_vs_kernels: {flight_us / (control_us + physics_us):.2f} (target <= 1.2)")
    if args.sweep_samples > 0:
        sweep_timing(args.sweep_samples)
    return 0


def sweep_timing(n: int) -> None:
    """gcs sweep's Dask engine with 1 and 2 local workers against the same batches flown here, serially."""
    import logging
    from pathlib import Path

    from distributed import Client, LocalCluster

    from gcs import sweep

    path = Path(__file__).parent / "sweeps" / "payload-mass.toml"
    text, controllers = path.read_text(), ["baseline", "adaptive"]
    batches = [list(range(i, min(i + 2, n))) for i in range(0, n, 2)]
    t0 = time.perf_counter()
    for b in batches:
        sweep.fly_batch(text, str(path), b, controllers)
    serial = time.perf_counter() - t0
    flights = n * len(controllers)
    rate = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          scheduler_port=0, dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
                Client(cluster) as client:
            client.run(lambda: __import__("gcs.sweep"))             # workers up and the modules loaded
            client.gather(client.map(sweep.fly_batch, [text], [str(path)], [[0]], [controllers], pure=False))
            t0 = time.perf_counter()
            futs = [client.submit(sweep.fly_batch, text, str(path), b, controllers, pure=False) for b in batches]
            client.gather(futs)
            rate[workers] = flights / (time.perf_counter() - t0)
    print(f"sweep_flights_per_s: {rate[1]:.1f} (1 worker), {rate[2]:.1f} (2 workers); in this process "
          f"{flights / serial:.1f}")
    print(f"parallel_efficiency: {rate[2] / (2 * rate[1]):.2f} (target >= 0.8)")
    print(f"dask_overhead_ms_per_flight: {(1 / rate[1] - serial / flights) * 1e3:.1f}")


if __name__ == "__main__":
    raise SystemExit(main())
