"""Benchmark: the cost per plant step of each realism kernel, compiled (inside a loop) and called from Python.

Prints ns per call, best of several batches (the machine is shared: the best batch is the least disturbed), next
to one RK4 plant step for scale. The drag wrench runs in every RK4 stage, so its share of a step is 4 calls.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from plant import kernels  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.realism import config as C  # noqa: E402
from plant.realism import drag, faults, noise, wind  # noqa: E402
from plant.state import initial_state  # noqa: E402

SEED = 20170601
N = 200_000


@njit(cache=True)
def _loop_noise(pn, s, n):
    e = np.empty(noise.N_CH)
    for k in range(n):
        noise.noise_step(pn, SEED, s, k, s, e)
    return e[0]


@njit(cache=True)
def _loop_wind(pw, s, n):
    w = np.empty(3)
    for k in range(n):
        wind.wind_step(pw, SEED, s, 10.0 + 1e-6 * k, k, s, w)
    return w[0]


@njit(cache=True)
def _loop_faults(pf, s, n, wc):
    o, e = np.empty(4), np.empty(4)
    for k in range(n):
        faults.faults_step(pf, s, k * 2500, wc, s, o, e)
    return o[0]


@njit(cache=True)
def _loop_drag(pd, n):
    v, w, om, out = np.array([3.0, -1.0, 0.5]), np.array([0.1, 0.2, 0.3]), np.full(4, 927.0), np.empty(6)
    acc = 0.0
    for k in range(n):
        v[0] = 1e-6 * k
        drag.drag_wrench(pd, v, w, om, out)
        acc += out[3]
    return acc


@njit(cache=True)
def _loop_all(p, s, n, wc):
    w, e, o, eta = np.empty(3), np.empty(C.N_NOISE), np.empty(4), np.empty(4)
    for k in range(n):
        C.realism_step(p, SEED, s, k * 2500, 10.0, wc, s, w, e, o, eta)
    return w[0]


def best(fn, n: int, repeat: int = 7) -> float:
    """Best ns per call over `repeat` batches."""
    fn(10)
    out = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn(n)
        out = min(out, (time.perf_counter() - t) / n * 1e9)
    return out


def main() -> None:
    r = C.Realism(enabled=True, faults=(faults.RotorFault(2, 0.0, eta=0.7, delay_steps=8),))
    p = C.pack(r)
    s = C.initial_state(SEED, p)
    pn, pw, pd, pf = (p[C.OFF_NOISE:C.OFF_FAULTS], p[C.OFF_WIND:C.OFF_NOISE], p[C.OFF_DRAG:C.OFF_WIND],
                      p[C.OFF_FAULTS:])
    wc = np.full(4, 927.0)
    rows = [
        ("noise_step (11 channels)", best(lambda n: _loop_noise(pn, s[C.S_NOISE:C.S_WIND].copy(), n), N)),
        ("wind_step (Dryden, h varies)", best(lambda n: _loop_wind(pw, s[C.S_WIND:C.S_FAULTS].copy(), n), N)),
        ("faults_step (1 rotor delayed)", best(lambda n: _loop_faults(pf, s[C.S_FAULTS:].copy(), n, wc), N)),
        ("drag_wrench (one call)", best(lambda n: _loop_drag(pd, n), N)),
        ("realism_step (all once-per-step)", best(lambda n: _loop_all(p, s.copy(), n, wc), N)),
    ]
    sb, w3, e11, o4, eta4 = s.copy(), np.empty(3), np.empty(C.N_NOISE), np.empty(4), np.empty(4)

    def py_calls(n: int) -> None:
        for k in range(n):
            C.realism_step(p, SEED, sb, k * 2500, 10.0, wc, sb, w3, e11, o4, eta4)

    rows.append(("realism_step called from Python", best(py_calls, 20_000)))
    m = default_model()
    x = initial_state(m)
    xo, d3, tc = np.empty_like(x), np.zeros((3, 3)), np.zeros(m.n_links)
    I_pay = np.zeros((6, 6))

    def rk4(n: int) -> None:
        for _ in range(n):
            kernels.rk4_kernel(m.inertia6, m.link_R0, m.link_p, I_pay, m.rotor, m.arm_act, m.g, m.contact, True, x,
                               wc, tc, d3, off, no_wind, ones, 0.0025, xo)

    def rk4_realism(n: int) -> None:
        for _ in range(n):
            kernels.rk4_kernel(m.inertia6, m.link_R0, m.link_p, I_pay, m.rotor, m.arm_act, m.g, m.contact, True, x,
                               wc, tc, d3, p, wind_W, eta, 0.0025, xo)

    off, no_wind, ones = C.pack(C.Realism()), np.zeros(3), np.ones(4)
    wind_W, eta = np.array([0.0, -2.0, 0.0]), np.array([1.0, 0.7, 1.0, 1.0])
    rows.append(("plant RK4 step from Python (scale)", best(rk4, 20_000)))
    rows.append(("... with drag, wind and a fault", best(rk4_realism, 20_000)))
    for name, ns in rows:
        print(f"{name:40s} {ns:9.1f} ns")


if __name__ == "__main__":
    main()
