"""Compile (or load from numba's on-disk cache) every kernel once, so that tests and timings start warm."""

from __future__ import annotations

import importlib
import sys
import time

#: Modules with a `warm()` function; each compiles its own kernels. Listed here so one command warms all.
WARMABLE = ("plant.sim.lockstep", "fcu.controller", "gcs.flight")


def main() -> int:
    """Warm every kernel; prints how long it took."""
    from plant.runtime import cache

    cache.setup()
    t0 = time.perf_counter()
    for name in WARMABLE:
        importlib.import_module(name).warm()
    print(f"warm-up: kernels ready in {time.perf_counter() - t0:.1f} s ({', '.join(WARMABLE)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
