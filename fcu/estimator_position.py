"""Position and velocity from the accelerometer, a delayed GPS and the barometer: a Kalman filter with replay.

The accelerometer, turned into the world by the attitude estimate (a_W = R f - g e_z), drives a constant-
acceleration prediction of position and velocity; the GPS corrects them at the time it measured, ~0.1-0.2 s ago
(the filter keeps its recent states and inputs, updates the one the GPS belongs to and replays the steps since:
exact for this linear filter); the barometer corrects the height through its own slowly wandering bias. Each axis
is its own filter (x, y: position and velocity; z: with the barometer's bias). Health as PX4's EKF2 reports it:
each measurement's test ratio (innovation^2 / (gate^2 S)); one over 1 is rejected, and the position is reported
bad when GPS has been rejected or absent for EKF2_NOAID_TOUT, or its uncertainty exceeds COM_POS_FS_EPH. Symbols:

| symbol | meaning | unit |
|---|---|---|
| p, v, b | position, velocity (world NWU), barometer bias (up) | m, m/s, m |
| P | their covariance, per axis (2 x 2; z 3 x 3) | - |
| sigma_a | accelerometer noise driving the prediction | m/s^2 |
| sigma_gp, sigma_gv, sigma_b | GPS position, GPS velocity, barometer noise | m, m/s, m |
| d | the GPS delay in steps | - |
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.layout import VectorLayout, field

NBUF = 128                          # steps of history kept for replay (0.32 s at 400 Hz): the longest GPS delay
NX = 7                              # p (3), v (3), baro bias
NP = 4 + 4 + 9                      # covariances: x (2 x 2), y (2 x 2), z (3 x 3)

#: The filter's parameters (PX4's EKF2 names where they fit).
POS_EST_GAINS = VectorLayout("PositionEstimatorGains", (
    field("acc_noise"), field("gps_p_noise"), field("gps_v_noise"), field("baro_noise"), field("baro_drift"),
    field("gate"), field("noaid_tout"), field("eph_max"), field("g"),
))
PEG = POS_EST_GAINS.enum("PEG")

#: Its state: x = [p, v, b], the covariances, the ring buffers of past x, covariances and inputs, the step, the
#: test ratios, the time since GPS last fused (and, at a rejection, for how long it had been rejected), and whether
#: the position is good.
POS_EST = VectorLayout("PositionEstimate", (
    field("x", NX), field("P", NP), field("hist_x", (NBUF, NX)), field("hist_P", (NBUF, NP)),
    field("hist_a", (NBUF, 3)), field("k", (), "int"), field("init", (), "flag"),
    field("gps_p_ratio"), field("gps_v_ratio"), field("baro_ratio"), field("t_since_gps"), field("t_rejected"),
    field("pos_ok", (), "flag"), field("dt"),
))
PX = POS_EST.enum("PX")


def gains(acc_noise: float = 0.35, gps_p_noise: float = 0.5, gps_v_noise: float = 0.3, baro_noise: float = 0.5,
          baro_drift: float = 0.005, gate: float = 5.0, noaid_tout: float = 5.0, eph_max: float = 5.0,
          g: float = 9.81) -> np.ndarray:
    """The parameter vector: EKF2_ACC_NOISE 0.35 m/s^2, EKF2_GPS_P_NOISE 0.5 m, EKF2_GPS_V_NOISE 0.3 m/s,
    EKF2_BARO_NOISE 0.5 m (a bias random walk of baro_drift m/sqrt(s)), gates of 5 sigma (EKF2_GPS_P_GATE),
    EKF2_NOAID_TOUT 5 s, COM_POS_FS_EPH 5 m."""
    return POS_EST_GAINS.pack(2, acc_noise=acc_noise, gps_p_noise=gps_p_noise, gps_v_noise=gps_v_noise,
                              baro_noise=baro_noise, baro_drift=baro_drift, gate=gate, noaid_tout=noaid_tout,
                              eph_max=eph_max, g=g)


def start(dt: float) -> np.ndarray:
    """An uninitialised filter stepping at dt: the first GPS fix sets position and velocity."""
    return POS_EST.pack(2, dt=dt)


@njit(cache=True)
def _offsets(axis: int) -> tuple[int, int]:
    """(first covariance entry, dimension) of an axis: x and y 2 x 2, z 3 x 3."""
    return (0, 2) if axis == 0 else ((4, 2) if axis == 1 else (8, 3))


@njit(cache=True)
def _predict(G: np.ndarray, x: np.ndarray, P: np.ndarray, a: np.ndarray, dt: float) -> None:
    """One constant-acceleration step of x and P with the world acceleration a (a white acceleration error of
    sigma_a: Q = sigma_a^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]; the baro bias a random walk)."""
    qa = G[PEG.ACC_NOISE] * G[PEG.ACC_NOISE]
    for ax in range(3):
        x[ax] += x[3 + ax] * dt + 0.5 * a[ax] * dt * dt
        x[3 + ax] += a[ax] * dt
        o, n = _offsets(ax)
        p00, p01, p11 = P[o], P[o + 1], P[o + n + 1]           # F = [[1, dt], [0, 1]] on (p, v)
        n00 = p00 + 2.0 * dt * p01 + dt * dt * p11 + qa * dt ** 4 / 4.0
        n01 = p01 + dt * p11 + qa * dt ** 3 / 2.0
        n11 = p11 + qa * dt * dt
        P[o], P[o + 1], P[o + n], P[o + n + 1] = n00, n01, n01, n11
        if n == 3:                                              # z: the bias row and column
            p02, p12 = P[o + 2], P[o + 5]
            P[o + 2] = P[o + 6] = p02 + dt * p12
            P[o + 8] += G[PEG.BARO_DRIFT] * G[PEG.BARO_DRIFT] * dt


@njit(cache=True)
def _update(x: np.ndarray, P: np.ndarray, ax: int, h: np.ndarray, z: float, r: float, gate: float,
            apply: bool) -> float:
    """A scalar measurement z = h . [state of axis ax] + noise(r) on one axis; applies it unless its test ratio
    innov^2 / (gate^2 S) exceeds 1 (or apply is False); returns the ratio."""
    o, n = _offsets(ax)
    idx = (ax, 3 + ax, 6)
    ph = np.zeros(3)
    for i in range(n):
        for j in range(n):
            ph[i] += P[o + i * n + j] * h[j]
    S = r
    pred = 0.0
    for i in range(n):
        S += h[i] * ph[i]
        pred += h[i] * x[idx[i]]
    innov = z - pred
    ratio = innov * innov / (gate * gate * S)
    if ratio > 1.0 or not apply:
        return ratio
    for i in range(n):
        x[idx[i]] += ph[i] / S * innov
    for i in range(n):
        for j in range(n):
            P[o + i * n + j] -= ph[i] * ph[j] / S
    return ratio


@njit(cache=True)
def position_predict(G: np.ndarray, s: np.ndarray, a_W: np.ndarray) -> None:
    """One step of the prediction with the world acceleration a_W (m/s^2, NWU), kept in the history for replay."""
    dt = s[PX.DT]
    k = int(s[PX.K])
    slot = k % NBUF
    base_x, base_p, base_a = PX.HIST_X + slot * NX, PX.HIST_P + slot * NP, PX.HIST_A + slot * 3
    for i in range(NX):
        s[base_x + i] = s[PX.X + i]
    for i in range(NP):
        s[base_p + i] = s[PX.P + i]
    for i in range(3):
        s[base_a + i] = a_W[i] if math.isfinite(a_W[i]) else 0.0
    if s[PX.INIT] > 0.5:
        _predict(G, s[PX.X:PX.X + NX], s[PX.P:PX.P + NP], s[base_a:base_a + 3], dt)
    s[PX.K] = k + 1
    s[PX.T_SINCE_GPS] += dt
    _health(G, s)


@njit(cache=True)
def _health(G: np.ndarray, s: np.ndarray) -> None:
    """The position is good once initialised, while GPS has fused within EKF2_NOAID_TOUT and the horizontal
    standard deviation is within COM_POS_FS_EPH."""
    eph = math.sqrt(max(s[PX.P], s[PX.P + 4]))
    s[PX.POS_OK] = 1.0 if (s[PX.INIT] > 0.5 and s[PX.T_SINCE_GPS] <= G[PEG.NOAID_TOUT]
                           and eph <= G[PEG.EPH_MAX]) else 0.0


@njit(cache=True)
def _replay(G: np.ndarray, s: np.ndarray, d: int, x: np.ndarray, P: np.ndarray) -> None:
    """Carry x, P (the state d steps ago, just corrected) through the d stored steps to now, rewriting the history
    on the way, and make them the filter's."""
    k = int(s[PX.K])
    for j in range(d):
        slot = (k - d + j) % NBUF
        for i in range(NX):
            s[PX.HIST_X + slot * NX + i] = x[i]
        for i in range(NP):
            s[PX.HIST_P + slot * NP + i] = P[i]
        _predict(G, x, P, s[PX.HIST_A + slot * 3:PX.HIST_A + slot * 3 + 3], s[PX.DT])
    for i in range(NX):
        s[PX.X + i] = x[i]
    for i in range(NP):
        s[PX.P + i] = P[i]
    s[PX.T_SINCE_GPS] = 0.0
    s[PX.T_REJECTED] = 0.0
    _health(G, s)


@njit(cache=True)
def _rejected(G: np.ndarray, s: np.ndarray, x: np.ndarray, P: np.ndarray, p: np.ndarray, v: np.ndarray) -> bool:
    """Test every component of a fix against x, P (nothing applied): writes the worst test ratios, returns whether
    any is over 1 (a fix fuses whole or not at all)."""
    gate, rp, rv = G[PEG.GATE], G[PEG.GPS_P_NOISE] ** 2, G[PEG.GPS_V_NOISE] ** 2
    hp, hv = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    worst_p = worst_v = 0.0
    for ax in range(3):
        worst_p = max(worst_p, _update(x, P, ax, hp, p[ax], rp, gate, False))
        worst_v = max(worst_v, _update(x, P, ax, hv, v[ax], rv, gate, False))
    s[PX.GPS_P_RATIO], s[PX.GPS_V_RATIO] = worst_p, worst_v
    return worst_p > 1.0 or worst_v > 1.0


@njit(cache=True)
def _reset(G: np.ndarray, s: np.ndarray, x: np.ndarray, P: np.ndarray, p: np.ndarray, v: np.ndarray) -> None:
    """x, P from a GPS fix: position and velocity the fix's, their variances its noise; the baro bias kept (unknown
    to 2 m at the first fix)."""
    for i in range(3):
        x[i] = p[i]
        x[3 + i] = v[i]
    for i in range(NP - 1):
        P[i] = 0.0
    rp, rv = G[PEG.GPS_P_NOISE] ** 2, G[PEG.GPS_V_NOISE] ** 2
    for ax in range(3):
        o, n = _offsets(ax)
        P[o] = rp
        P[o + n + 1] = rv
    if s[PX.INIT] < 0.5:
        x[6] = 0.0
        P[NP - 1] = 4.0
    s[PX.INIT] = 1.0
    s[PX.GPS_P_RATIO] = s[PX.GPS_V_RATIO] = 0.0


@njit(cache=True)
def position_fuse_gps(G: np.ndarray, s: np.ndarray, p: np.ndarray, v: np.ndarray, delay_steps: int) -> bool:
    """Fuse a GPS fix (world position p and velocity v, measured delay_steps ago): rewind to that step, update,
    replay the steps since. A first fix initialises the filter (at that step, then replayed); a fix rejected for
    EKF2_NOAID_TOUT resets to it (PX4's reset to GPS). Returns whether it was fused."""
    for i in range(3):
        if not (math.isfinite(p[i]) and math.isfinite(v[i])):
            return False
    k = int(s[PX.K])
    d = min(max(delay_steps, 0), NBUF - 1, k)
    x = np.empty(NX)
    P = np.empty(NP)
    slot0 = (k - d) % NBUF
    for i in range(NX):
        x[i] = s[PX.X + i] if d == 0 else s[PX.HIST_X + slot0 * NX + i]
    for i in range(NP):
        P[i] = s[PX.P + i] if d == 0 else s[PX.HIST_P + slot0 * NP + i]
    if s[PX.INIT] < 0.5:
        _reset(G, s, x, P, p, v)
    elif _rejected(G, s, x, P, p, v):
        if s[PX.T_SINCE_GPS] <= G[PEG.NOAID_TOUT]:
            s[PX.T_REJECTED] = s[PX.T_SINCE_GPS]
            return False
        _reset(G, s, x, P, p, v)
    else:
        gate, rp, rv = G[PEG.GATE], G[PEG.GPS_P_NOISE] ** 2, G[PEG.GPS_V_NOISE] ** 2
        hp, hv = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
        for ax in range(3):
            _update(x, P, ax, hp, p[ax], rp, gate, True)
            _update(x, P, ax, hv, v[ax], rv, gate, True)
    _replay(G, s, d, x, P)
    return True


@njit(cache=True)
def position_fuse_baro(G: np.ndarray, s: np.ndarray, alt: float) -> bool:
    """Fuse a barometric altitude (m, up; its bias is estimated): returns whether it was fused."""
    if not math.isfinite(alt) or s[PX.INIT] < 0.5:
        return False
    h = np.array([1.0, 0.0, 1.0])
    r = _update(s[PX.X:PX.X + NX], s[PX.P:PX.P + NP], 2, h, alt, G[PEG.BARO_NOISE] ** 2, G[PEG.GATE], True)
    s[PX.BARO_RATIO] = r
    return r <= 1.0
