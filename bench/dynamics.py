"""Benchmark: one AB evaluation, one RK4 plant step, and Pinocchio's ABA on the same model, in one run.

Prints the figures and ends with `ratio_vs_pinocchio: R` (our compiled AB evaluation / pin.aba). Also reports
the first-run compile cost (in a subprocess with an empty numba cache) and the start-up time of a warm process
that imports the core.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

import pinocchio as pin  # noqa: E402
import pinref  # noqa: E402

from plant import dynamics, kernels  # noqa: E402
from plant.frames import R_from_quat, quat_from_euler  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.state import initial_state  # noqa: E402

STARTUP = ("import time; t0 = time.perf_counter(); import numpy as np; from plant.runtime import cache; "
           "cache.setup(); from plant import dynamics; "
           "from plant.model import default_model; from plant.state import initial_state; m = default_model(); "
           "x = initial_state(m); dynamics.step(m, x, np.full(4, 900.0), np.zeros(2), 0); "
           "dynamics.ab_forward(m, x[6:10], np.zeros(3), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(6)); "
           "print(time.perf_counter() - t0)")


def best_of(fn, n: int, repeat: int = 7) -> float:
    """Best mean time per call (s) over `repeat` batches of n calls."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def subprocess_seconds(env: dict[str, str]) -> tuple[float, float]:
    """(wall seconds of a fresh interpreter that imports the core and calls it, seconds it reports itself)."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", STARTUP], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True)
    return time.perf_counter() - t0, float(out.stdout.strip())


def main() -> None:
    model = default_model()
    rng = np.random.default_rng(1)
    qt = quat_from_euler(0.3, -0.2, 0.5)
    w, v_B = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
    q, qd, tau, f0 = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2), rng.uniform(-5, 5, 6)

    # ours: the compiled kernel (what the hot path calls) and the validated public function
    g_B = -model.g * R_from_quat(qt)[2, :]
    a0, qdd, Is, bs = np.empty(6), np.empty(2), np.empty((6, 6)), np.empty(6)
    nopay = np.zeros((6, 6))

    def ours_kernel() -> None:
        kernels.ab_kernel(model.inertia6, model.link_R0, model.link_p, nopay, w, g_B, q, qd, tau, f0, a0, qdd, Is,
                          bs)

    def ours_api() -> None:
        dynamics.ab_forward(model, qt, w, q, qd, tau, f0)

    x = initial_state(model)
    wc = np.full(4, model.omega_hover)
    tc = np.zeros(2)
    d3 = np.zeros((3, 3))
    xo = np.empty_like(x)

    def rk4_kernel() -> None:
        kernels.rk4_kernel(model.inertia6, model.link_R0, model.link_p, nopay, model.rotor, model.arm_act, model.g,
                           model.contact, True, x, wc, tc, d3, dynamics.REALISM_OFF, dynamics.NO_WIND,
                           dynamics.FULL_EFFICIENCY, 0.0025, xo)

    def rk4_api() -> None:
        dynamics.step(model, x, wc, tc, 0)

    pm, pd = pinref.build(model)
    qpin = pinref.config(qt, q)
    vpin = np.concatenate([v_B, w, qd])
    tq = np.concatenate([np.zeros(6), tau])

    def pin_aba() -> None:
        pin.aba(pm, pd, qpin, vpin, tq)

    for fn in (ours_kernel, ours_api, rk4_kernel, rk4_api, pin_aba):   # warm
        fn()
    n = 20000
    t_kernel = best_of(ours_kernel, n)
    t_api = best_of(ours_api, n // 4)
    t_rk4k = best_of(rk4_kernel, n // 4)
    t_rk4 = best_of(rk4_api, n // 4)
    t_pin = best_of(pin_aba, n)

    with tempfile.TemporaryDirectory() as cache:
        cold_env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold_wall, _ = subprocess_seconds(cold_env)
        warm_wall, warm_self = subprocess_seconds(cold_env)

    print(f"ab_evaluation_us (compiled kernel):       {t_kernel * 1e6:8.2f}")
    print(f"ab_forward_us (validated public API):     {t_api * 1e6:8.2f}")
    print(f"rk4_step_us (compiled kernel, 4 AB evals): {t_rk4k * 1e6:8.2f}")
    print(f"rk4_step_us (validated dynamics.step):    {t_rk4 * 1e6:8.2f}")
    print(f"pinocchio_aba_us (same model, Python):    {t_pin * 1e6:8.2f}")
    print(f"first_run_compile_s (empty numba cache, interpreter start included): {cold_wall:6.2f}")
    print(f"warm_start_s (import core + first calls, cache warm): {warm_wall:6.2f} wall, "
          f"{warm_self:.2f} inside the interpreter")
    print(f"ratio_api_vs_pinocchio: {t_api / t_pin:.2f}")
    print(f"ratio_vs_pinocchio: {t_kernel / t_pin:.2f}")


if __name__ == "__main__":
    main()
