"""`gcs demo`, interim: a plant-only hover-and-drop flight that prints a short summary (until the wire lands)."""

from __future__ import annotations

import argparse
import time

import numpy as np

from plant import dynamics
from plant.model import default_model
from plant.state import Layout, State, initial_state


def run_hover_drop(hover_s: float = 5.0, drop_s: float = 1.0) -> dict[str, float]:
    """Hover with the rotors at hover speed, then cut them: returns drift in hover and the drop figures."""
    model = default_model()
    lay = Layout(model.n_links)
    x = initial_state(model)
    z0 = float(x[lay.p_W][2])
    w_h = np.full(4, model.omega_hover)
    tau0 = np.zeros(model.n_links)
    t_us = 0
    n_hover = int(round(hover_s / (dynamics.DT_US * 1e-6)))
    for _ in range(n_hover):
        x = dynamics.step(model, x, w_h, tau0, t_us).x
        t_us += dynamics.DT_US
    drift = float(np.linalg.norm(x[lay.p_W] - [0.0, 0.0, z0]))
    z1 = float(x[lay.p_W][2])
    for _ in range(int(round(drop_s / (dynamics.DT_US * 1e-6)))):
        x = dynamics.step(model, x, np.zeros(4), tau0, t_us).x
        t_us += dynamics.DT_US
    s = State.from_vector(x)
    return {"hover_s": hover_s, "hover_drift_m": drift, "drop_s": drop_s, "drop_m": z1 - float(s.p_W[2]),
            "rotor_speed_end": float(s.omega.mean()), "steps": n_hover + int(round(drop_s / 0.0025))}


def _run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    print("quadarm demo (interim: plant only, no controller yet): hover, then cut the rotors")
    r = run_hover_drop()
    print(f"  hover {r['hover_s']:.0f} s at the hover rotor speed: position drift {r['hover_drift_m'] * 1e3:.4f} mm")
    print(f"  rotors cut for {r['drop_s']:.0f} s: fell {r['drop_m']:.3f} m (free fall would be "
          f"{0.5 * 9.81 * r['drop_s'] ** 2:.3f} m; the rotors spin down with a 40.9 ms time constant)")
    print(f"  {r['steps']} RK4 steps of 2.5 ms in {time.perf_counter() - t0:.2f} s wall")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs demo`."""
    p = sub.add_parser("demo", help="fly the demo (interim: a plant-only hover and drop)",
                       description="Interim demo until the MAVLink processes land: hover, then cut the rotors.")
    p.set_defaults(func=_run)
