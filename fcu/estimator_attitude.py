"""Attitude and gyro bias from the gyro, accelerometer and magnetometer: PX4's attitude_estimator_q (Mahony).

A complementary filter on the unit quaternion (`src/modules/attitude_estimator_q`), in the thesis' frames (world
NWU, body FLU): the gyro propagates the attitude; the accelerometer's direction, with the motion's acceleration
taken out, pulls the estimated "up" toward the measured one; the magnetometer's horizontal heading pulls the yaw
about the world vertical only, so a magnetic disturbance cannot tip roll or pitch; the same correction, integrated
while the vehicle turns slowly, estimates the gyro bias. Symbols:

| symbol | meaning | unit |
|---|---|---|
| q, R | estimated attitude (body -> world), its rotation | - |
| b | gyro bias estimate (subtracted: rates = gyro - b) | rad/s |
| f | accelerometer specific force, body | m/s^2 |
| a_W | the motion's acceleration (world), taken out of f (ATT_ACC_COMP) | m/s^2 |
| u, u_hat | measured up direction normalize(f - R^T a_W), estimated up R^T e_z, body | - |
| m, psi_m | magnetometer (body), the heading of R m against the world field's | -, rad |
| c | correction u x u_hat w_acc + R^T (0, 0, -psi_m err) w_mag | rad/s |
| w_acc, w_mag, w_b, b_max | ATT_W_ACC 0.2, ATT_W_MAG 0.1, ATT_W_GYRO_BIAS 0.1, ATT_BIAS_MAX 0.05 | 1/s, 1/s, -, rad/s |

PX4 adds its bias estimate to the gyro (rates = gyro + b); here b is the bias itself, subtracted, the same filter.
Beyond attitude_estimator_q: the gyro's turn-on bias is measured while the vehicle is still, before it flies, as
PX4's gyro calibration does (the mean of ATT_CAL_T seconds of still samples becomes b). With PX4's weights the
filter's integral alone needs about 40 s to learn a bias (k_i = w_acc w_b = 0.02 /s^2), and a typical 0.5 deg/s
turn-on bias is 2.6 deg of attitude error until then.
The accelerometer is fused only while |f| is within 10 % of g or the motion's acceleration is compensated, as in
PX4; the magnetometer's gain grows with the spin rate above 50 deg/s (at most 10x), as in PX4.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.layout import VectorLayout, field

#: The filter's state: attitude [w, x, y, z], the gyro bias, whether it has been initialised, and its health:
#: the last accelerometer and magnetometer innovations (rad) and whether the bias sits at its limit.
ATT_EST = VectorLayout("AttitudeEstimate", (
    field("q", 4), field("bias", 3), field("init", (), "flag"), field("rates", 3),
    field("acc_innov"), field("mag_innov"), field("bias_at_limit", (), "flag"),
    field("cal_t"), field("cal_sum", 3), field("cal_f", 3), field("cal_m", 3), field("cal_done", (), "flag"),
))
AE = ATT_EST.enum("AE")

#: Its parameters (PX4's names and defaults) and the world's magnetic field direction (NWU, any length).
ATT_GAINS = VectorLayout("AttitudeGains", (
    field("w_acc"), field("w_mag"), field("w_bias"), field("bias_max"), field("acc_comp", (), "flag"),
    field("mag_W", 3), field("g"), field("cal_time"),
))
AG = ATT_GAINS.enum("AG")


def gains(w_acc: float = 0.2, w_mag: float = 0.1, w_bias: float = 0.1, bias_max: float = 0.05,
          acc_comp: bool = True, mag_W: tuple[float, float, float] = (0.21, 0.05, -0.4), g: float = 9.81,
          cal_time: float = 1.0) -> np.ndarray:
    """The parameter vector: PX4's defaults; mag_W the world field (NWU), by default about the thesis' campus'
    (37.46 N, 126.95 E: ~8 deg west declination, ~53 deg inclination, pointing down in the north); cal_time the
    still time that measures the turn-on bias (0: none)."""
    return ATT_GAINS.pack(2, w_acc=w_acc, w_mag=w_mag, w_bias=w_bias, bias_max=bias_max,
                          acc_comp=1.0 if acc_comp else 0.0, mag_W=mag_W, g=g, cal_time=cal_time)


def start() -> np.ndarray:
    """An uninitialised filter: the first sample with an accelerometer (and magnetometer) sets the attitude."""
    return ATT_EST.pack(2, q=(1.0, 0.0, 0.0, 0.0))


@njit(cache=True)
def _rot(q: np.ndarray, v: np.ndarray, inverse: bool, out: np.ndarray) -> None:
    """out = R v (body -> world), or R^T v when inverse, for the unit quaternion q [w, x, y, z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    if inverse:
        out[0] = r00 * v[0] + r10 * v[1] + r20 * v[2]
        out[1] = r01 * v[0] + r11 * v[1] + r21 * v[2]
        out[2] = r02 * v[0] + r12 * v[1] + r22 * v[2]
    else:
        out[0] = r00 * v[0] + r01 * v[1] + r02 * v[2]
        out[1] = r10 * v[0] + r11 * v[1] + r12 * v[2]
        out[2] = r20 * v[0] + r21 * v[1] + r22 * v[2]


@njit(cache=True)
def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _init(G: np.ndarray, x: np.ndarray, f: np.ndarray, m: np.ndarray) -> None:
    """The attitude whose up is the accelerometer's and whose heading is the magnetometer's (yaw 0 without one):
    roll and pitch from f, then the yaw that puts R m's heading on the world field's."""
    n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    ux, uy, uz = f[0] / n, f[1] / n, f[2] / n                # up in body = R^T e_z = (-s th, s ph c th, c ph c th)
    theta = math.asin(max(-1.0, min(1.0, -ux)))
    phi = math.atan2(uy, uz)
    psi = 0.0
    if math.isfinite(m[0]) and math.isfinite(m[1]) and math.isfinite(m[2]):
        cp, sp, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        hx = ct * m[0] + st * sp * m[1] + st * cp * m[2]       # Ry(theta) Rx(phi) m: the field levelled
        hy = cp * m[1] - sp * m[2]
        psi = _wrap(math.atan2(G[AG.MAG_W + 1], G[AG.MAG_W]) - math.atan2(hy, hx))
    c1, s1 = math.cos(phi / 2), math.sin(phi / 2)
    c2, s2 = math.cos(theta / 2), math.sin(theta / 2)
    c3, s3 = math.cos(psi / 2), math.sin(psi / 2)
    x[AE.Q] = c1 * c2 * c3 + s1 * s2 * s3                     # R = Rz(psi) Ry(theta) Rx(phi)
    x[AE.Q + 1] = s1 * c2 * c3 - c1 * s2 * s3
    x[AE.Q + 2] = c1 * s2 * c3 + s1 * c2 * s3
    x[AE.Q + 3] = c1 * c2 * s3 - s1 * s2 * c3
    x[AE.INIT] = 1.0


@njit(cache=True)
def _calibrate(G: np.ndarray, x: np.ndarray, gyro: np.ndarray, f: np.ndarray, m: np.ndarray, dt: float) -> None:
    """The turn-on bias from the first ATT_CAL_T seconds the vehicle is still (gyro under 3 deg/s, specific force
    within 5 % of g): their mean gyro; the attitude is then set again from their mean accelerometer and
    magnetometer (as PX4 starts its estimator once the sensors are calibrated). A movement restarts the count."""
    if x[AE.CAL_DONE] > 0.5 or G[AG.CAL_TIME] <= 0.0:
        return
    fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    still = abs(fn - G[AG.G]) < 0.05 * G[AG.G]
    for i in range(3):
        still = still and abs(gyro[i]) < 0.05
    if not still:
        x[AE.CAL_T] = 0.0
        for i in range(9):
            x[AE.CAL_SUM + i] = 0.0
        return
    x[AE.CAL_T] += dt
    for i in range(3):
        x[AE.CAL_SUM + i] += gyro[i] * dt
        x[AE.CAL_F + i] += f[i] * dt
        x[AE.CAL_M + i] += m[i] * dt
    if x[AE.CAL_T] >= G[AG.CAL_TIME]:
        bm, t = G[AG.BIAS_MAX], x[AE.CAL_T]
        fm, mm = np.empty(3), np.empty(3)
        for i in range(3):
            x[AE.BIAS + i] = min(bm, max(-bm, x[AE.CAL_SUM + i] / t))
            fm[i], mm[i] = x[AE.CAL_F + i] / t, x[AE.CAL_M + i] / t
        _init(G, x, fm, mm)
        x[AE.CAL_DONE] = 1.0


@njit(cache=True)
def attitude_update(G: np.ndarray, x: np.ndarray, gyro: np.ndarray, f: np.ndarray, m: np.ndarray,
                    a_W: np.ndarray, dt: float) -> bool:
    """One step of the filter (in place) from the gyro (rad/s), accelerometer (m/s^2) and magnetometer (NaN: none),
    all body FLU, and the motion's acceleration a_W (world); returns False, changing nothing, when the gyro or the
    accelerometer is not finite (the step is skipped, as PX4 skips a sample it cannot use)."""
    for i in range(3):
        if not (math.isfinite(gyro[i]) and math.isfinite(f[i])):
            return False
    if x[AE.INIT] < 0.5:
        _init(G, x, f, m)
    q = x[AE.Q:AE.Q + 4]
    corr = np.zeros(3)
    spin = math.sqrt(gyro[0] * gyro[0] + gyro[1] * gyro[1] + gyro[2] * gyro[2])
    if math.isfinite(m[0]) and math.isfinite(m[1]) and math.isfinite(m[2]) and G[AG.W_MAG] > 0.0:
        mw = np.empty(3)
        _rot(q, m, False, mw)
        err = _wrap(math.atan2(mw[1], mw[0]) - math.atan2(G[AG.MAG_W + 1], G[AG.MAG_W]))
        x[AE.MAG_INNOV] = err
        gain = G[AG.W_MAG] * (min(spin / 0.873, 10.0) if spin > 0.873 else 1.0)
        zw = np.array([0.0, 0.0, -err])
        zb = np.empty(3)
        _rot(q, zw, True, zb)
        for i in range(3):
            corr[i] += zb[i] * gain
    ab = np.empty(3)
    _rot(q, a_W, True, ab)
    fx, fy, fz = f[0] - ab[0], f[1] - ab[1], f[2] - ab[2]
    nf = math.sqrt(fx * fx + fy * fy + fz * fz)
    nraw = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    g = G[AG.G]
    if nf > 1e-6 and (G[AG.ACC_COMP] > 0.5 or 0.9 * g < nraw < 1.1 * g):
        ux, uy, uz = fx / nf, fy / nf, fz / nf
        up = np.array([0.0, 0.0, 1.0])
        uh = np.empty(3)
        _rot(q, up, True, uh)
        cx, cy, cz = uy * uh[2] - uz * uh[1], uz * uh[0] - ux * uh[2], ux * uh[1] - uy * uh[0]   # u x u_hat
        x[AE.ACC_INNOV] = math.asin(min(1.0, math.sqrt(cx * cx + cy * cy + cz * cz)))
        corr[0] += cx * G[AG.W_ACC]
        corr[1] += cy * G[AG.W_ACC]
        corr[2] += cz * G[AG.W_ACC]
    at_limit = False
    if spin < 0.175:                                          # bias learnt only while turning slowly (PX4)
        bm = G[AG.BIAS_MAX]
        for i in range(3):
            b = x[AE.BIAS + i] - corr[i] * G[AG.W_BIAS] * dt
            if abs(b) >= bm:
                at_limit = True
            x[AE.BIAS + i] = min(bm, max(-bm, b))
    x[AE.BIAS_AT_LIMIT] = 1.0 if at_limit else 0.0
    w = np.empty(3)
    for i in range(3):
        x[AE.RATES + i] = gyro[i] - x[AE.BIAS + i]
        w[i] = x[AE.RATES + i] + corr[i]
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]                 # q += 1/2 q (x) [0, w] dt, then normalise
    n0 = q0 + 0.5 * dt * (-q1 * w[0] - q2 * w[1] - q3 * w[2])
    n1 = q1 + 0.5 * dt * (q0 * w[0] + q2 * w[2] - q3 * w[1])
    n2 = q2 + 0.5 * dt * (q0 * w[1] + q3 * w[0] - q1 * w[2])
    n3 = q3 + 0.5 * dt * (q0 * w[2] + q1 * w[1] - q2 * w[0])
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    x[AE.Q], x[AE.Q + 1], x[AE.Q + 2], x[AE.Q + 3] = n0 / nn, n1 / nn, n2 / nn, n3 / nn
    _calibrate(G, x, gyro, f, m, dt)
    return True
