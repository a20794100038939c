"""The packed contact options the kernels take (`pack`, offsets CP_*): friction, stops, link lengths, body points.

Built once by `plant.model.Model` from its parameters and read by `plant.contact` and `plant.contact_solve`; kept
apart from them so that the model (which the state layout needs) does not import the contact code.
"""

from __future__ import annotations

import numpy as np

#: The packed contact options (`pack`), one float64 array the kernels take: friction coefficient, iterations, the
#: joint stops, the link lengths and the body's contact points.
CP_MU = 0
CP_ITERS = 1
CP_N = 2                  # joints
CP_NB = 3                 # body points
CP_REACH = 4              # m: the farthest body point from the body origin
CP_HEAD = 5
#: then per joint: q_lo, q_hi (rad), L (m); then per body point: x, y, z (m, body frame)
ITERS = 60                # Gauss-Seidel sweeps (a handful of contacts converge long before)


def pack(q_stop: np.ndarray, link_length: np.ndarray, gear_h: float, gear_w: float, d: float,
         mu: float) -> np.ndarray:
    """The contact options as the kernels take them: stops +-q_stop (rad, per joint), link lengths (m), the feet
    at body [+-gear_w, +-gear_w, -gear_h], the rotor hubs at distance d (m), friction coefficient mu."""
    n = int(np.size(link_length))
    feet = [(sx * gear_w, sy * gear_w, -gear_h) for sx in (1.0, -1.0) for sy in (1.0, -1.0)]
    hubs = [(d, 0.0, 0.0), (-d, 0.0, 0.0), (0.0, d, 0.0), (0.0, -d, 0.0)]
    pts = feet + hubs
    reach = max(float(np.linalg.norm(pt)) for pt in pts)
    out = [float(mu), float(ITERS), float(n), float(len(pts)), reach]
    for i in range(n):
        out += [-float(q_stop[i]), float(q_stop[i]), float(link_length[i])]
    for pt in pts:
        out += [float(v) for v in pt]
    a = np.array(out)
    a.setflags(write=False)
    return a
