"""Benchmark: the cost of rerun logging per control step, against the 2.5 ms step budget, and its memory.

Run: `python bench/rrlog.py [--steps N] [--memory-steps M]`. Prints µs per step of the truth logger, of the
control logger and of both (the in-process path's load), each as a fraction of the 2.5 ms budget, then the
resident memory after M steps against after M/10 (an hour at 400 Hz is 1.44 M steps), and ends with
`fraction_of_budget: F` for both loggers together.

`logging_cost_us(steps)` is the function `bench/lockstep.py` can call to print the in-loop cost next to its
with/without `--rrd` lockstep rates.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from fcu.record import ControlLogger  # noqa: E402
from plant.dynamics import DT_US  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.runtime import recording as rrlog  # noqa: E402
from plant.sim.record import TruthLogger  # noqa: E402
from plant.state import Layout, initial_state  # noqa: E402

BUDGET_US = DT_US


def _states(model, n: int) -> np.ndarray:
    rng = np.random.default_rng(1)
    lay = Layout(model.n_links)
    X = np.tile(initial_state(model), (n, 1))
    q = rng.standard_normal((n, 4))
    X[:, lay.quat] = q / np.linalg.norm(q, axis=1, keepdims=True)
    X[:, lay.q] = rng.uniform(-1, 1, (n, model.n_links))
    return X


def logging_cost_us(steps: int = 20_000, which: str = "both", path: str | None = None) -> float:
    """Mean µs per control step spent in the loggers (log_step plus the amortised batch flushes), file sink."""
    model = default_model()
    X = _states(model, 1024)
    z3, z2, w = np.zeros(3), np.zeros(2), np.full(4, 900.0)
    with tempfile.TemporaryDirectory() as d:
        r = rrlog.open_recorder("bench", rrd=path or os.path.join(d, "bench.rrd"), on_exit=False)
        tl = r.attach(TruthLogger, model) if which in ("truth", "both") else None
        cl = r.attach(ControlLogger, 2) if which in ("control", "both") else None
        t0 = time.perf_counter()
        for k in range(steps):
            t_us = k * DT_US
            if tl is not None:
                tl.log_step(t_us, X[k & 1023], z3)
            if cl is not None:
                cl.log_step(t_us, z3, z3, z2, z2, w, z3, z3, z3, 0.2)
        r.close()
        return (time.perf_counter() - t0) / steps * 1e6


def rss_mb() -> float:
    """Resident set size of this process (MB), from /proc."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def memory_growth_mb(steps: int, footer: bool = True) -> tuple[float, float, float]:
    """(RSS after steps/10, after steps, file MB) of a run logging truth + control to a file."""
    model = default_model()
    X = _states(model, 1024)
    z3, z2, w = np.zeros(3), np.zeros(2), np.full(4, 900.0)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "mem.rrd")
        r = rrlog.open_recorder("bench-mem", rrd=path, on_exit=False, footer=footer)
        tl, cl = r.attach(TruthLogger, model), r.attach(ControlLogger, 2)
        early = 0.0
        for k in range(steps):
            t_us = k * DT_US
            tl.log_step(t_us, X[k & 1023], z3)
            cl.log_step(t_us, z3, z3, z2, z2, w, z3, z3, z3, 0.2)
            if k == steps // 10:
                early = rss_mb()
        late = rss_mb()
        r.close()
        return early, late, os.path.getsize(path) / 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="steps per cost measurement (default 20000 = 50 s sim)")
    ap.add_argument("--memory-steps", type=int, default=200_000,
                    help="steps of the memory run (default 200000 = 500 s of simulated time; 0: skip)")
    a = ap.parse_args()
    logging_cost_us(2000)                        # warm-up (imports, first chunks)
    res = {w: logging_cost_us(a.steps, w) for w in ("truth", "control", "both")}
    for w, us in res.items():
        print(f"{w + ' logger' if w != 'both' else 'truth + control':16s} {us:7.1f} µs/step  "
              f"({us / BUDGET_US:.2%} of the {BUDGET_US} µs step)")
    for footer in (True, False) if a.memory_steps else ():
        early, late, file_mb = memory_growth_mb(a.memory_steps, footer)
        per_hour = (late - early) / (0.9 * a.memory_steps) * 1.44e6
        print(f"memory, {'with' if footer else 'without'} RRD footer: RSS {early:.1f} MB after "
              f"{a.memory_steps // 10} steps, {late:.1f} MB after {a.memory_steps} steps ({late - early:+.1f} MB; "
              f"{per_hour:+.1f} MB per hour of sim time); file {file_mb / a.memory_steps * 1.44e6:.0f} MB per hour")
    print(f"fraction_of_budget: {res['both'] / BUDGET_US:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
