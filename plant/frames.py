"""Attitude conversions in the thesis' frames (world NWU, body x fwd / y left / z up): quaternion, R, 3-2-1 Euler, Q.

| symbol | meaning | equation |
|---|---|---|
| R_WB | body -> world rotation, = 0RI^T | 2.13 |
| (phi, theta, psi) | 3-2-1 Euler angles, R_WB = Rz(psi) Ry(theta) Rx(phi) | 2.13 |
| Q | maps body rates to Euler rates, phi_dot = Q Omega | 2.38-2.39 |

Quaternions are [w, x, y, z] everywhere. The MAVLink (NED/FRD) conversions live in `plant.hil`, the HIL contract.
"""

from __future__ import annotations

import math

import numpy as np


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of R_WB = Rz(psi) Ry(theta) Rx(phi) (3-2-1, radians)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def euler_from_quat(qt: np.ndarray) -> np.ndarray:
    """3-2-1 Euler angles [phi, theta, psi] (rad) of a unit quaternion [w, x, y, z] (body -> world)."""
    w, x, y, z = (float(v) for v in qt)
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([phi, theta, psi])


def R_from_quat(qt: np.ndarray) -> np.ndarray:
    """R_WB (body -> world) of a unit quaternion [w, x, y, z]."""
    w, x, y, z = (float(v) for v in qt)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def R_IB_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """0RI of Eq. (2.13): world coordinates -> body coordinates, written out as in the thesis."""
    cf, sf, ct, st, cs, ss = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([
        [ct * cs, ct * ss, -st],
        [cs * st * sf - cf * ss, cf * cs + st * sf * ss, ct * sf],
        [sf * ss + cf * cs * st, cf * st * ss - cs * sf, ct * cf],
    ])


def Q_matrix(phi: float, theta: float) -> np.ndarray:
    """Q of Eq. (2.39): Euler rates = Q @ body rates (singular at theta = +-90 deg)."""
    sf, cf, tt, ct = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def wrap_pi(a: float) -> float:
    """An angle wrapped to (-pi, pi] (rad)."""
    return math.pi - ((math.pi - a) % (2.0 * math.pi))
