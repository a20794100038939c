"""Benchmark of the control core and the in-process path: µs per control step, per simulated step, real-time factor.

Run: `.venv/bin/python bench/control.py [--case 5] [--controller adaptive] [--duration 20]`. Warm (the numba
caches are loaded first). The target is `gcs reproduce` (13 runs x 20 s) in <= 15 s wall on 2 cores: the thesis'
table while one waits.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from fcu import controller as ctl  # noqa: E402
from fcu import scenarios as fscen  # noqa: E402
from fcu.params import gains_from_params  # noqa: E402
from gcs import sim  # noqa: E402
from plant.hil import contract as hil  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.state import initial_state  # noqa: E402


def _per_call_us(fn, n: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="5")
    ap.add_argument("--controller", default="adaptive", choices=fscen.CONTROLLERS)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--calls", type=int, default=20000)
    a = ap.parse_args()

    model = default_model()
    fs = fscen.get(a.case)
    gains = gains_from_params(fs.params(a.controller))
    x = initial_state(model)
    meas = hil.measure(x, 0, model.n_links).core_vector()
    target = fs.target(0)
    state = ctl.initial_state()
    nom = ctl.default_nominal()
    sim.run(a.case, a.controller, 0.05)          # warm every kernel

    us_ctl = _per_call_us(lambda: ctl.step(state, gains, meas, target, nom), a.calls)
    us_meas = _per_call_us(lambda: hil.measure(x, 0, model.n_links).core_vector(), a.calls)
    t = time.perf_counter()
    r = sim.run(a.case, a.controller, a.duration)
    wall = time.perf_counter() - t
    steps = r.time_us.size
    print(f"control step (fcu.controller.step, NN {'on' if gains['NN_ENABLE'] else 'off'}): {us_ctl:8.2f} µs")
    print(f"measurement (plant.hil.contract.measure + core):       {us_meas:8.2f} µs")
    print(f"in-process simulated step (plant + fcu + wire rounding + traces), case {a.case} {a.controller}: "
          f"{wall / steps * 1e6:8.2f} µs")
    print(f"one case run: {a.duration:g} s simulated in {wall:.2f} s wall, real-time factor {a.duration / wall:.1f}x")
    print(f"13 runs x 20 s on one core would take ~{13 * 8000 * wall / steps:.1f} s (gcs reproduce uses 2 workers)")
    assert np.all(np.isfinite(r.x))


if __name__ == "__main__":
    main()
