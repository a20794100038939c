"""Evaluation of the robust attitude law (CTL_MODE 1, `fcu.robust`) against the thesis' baseline and NN.

Flies every flight of the issue's goals 1-5 in-process (`gcs.sim.run`) with baseline, adaptive (the thesis' NN)
and robust, prints one table and checks each goal; `--mc N` runs goal 6 (N paired random flights, 2 workers);
`--timing` times the control kernel alone (goal 7).

Run: `PYTHONPATH=. .venv/bin/python bench/robust_eval.py [--goals] [--mc 1000] [--timing] [--params JSON]`
(`--noise SEED`: with sensor errors; `--ablate`: each mechanism off in turn).

Every flight is a scenario file (plant/scenario_files/FORMAT.md): a shipped one by name, or one of bench/flights/
(`FILES`: pay05, pay05-0, yaw30, dstep-2; `with_rotor_lag`: a shipped file with
vehicle.rotor_time_constant_scale; `mc_flight`: goal 6's random flights), flown for the file's duration.

A flight loses control (`lost`) when its tilt error - the angle between the commanded body z axis (from the
filtered command the loops track) and the actual one - stays above 30 deg for more than 1 s, the tilt passes
60 deg, the body touches the ground, or a value goes non-finite.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import multiprocessing as mp
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from fcu import controller as ctl  # noqa: E402
from fcu import kernels as K  # noqa: E402
from fcu import scenarios as fscen  # noqa: E402
from fcu.layouts import DIAG, D  # noqa: E402
from fcu.params import gains_from_params  # noqa: E402
from gcs import sim  # noqa: E402
from plant import scenario_file as sf  # noqa: E402
from plant.dynamics import DT_US, Plant  # noqa: E402
from plant.frames import euler_from_quat  # noqa: E402
from plant.hil import contract as hil  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.state import Layout, initial_state  # noqa: E402

DT = DT_US * 1e-6
TILT_LOST_DEG, TILT_LOST_S, TILT_MAX_DEG = 30.0, 1.0, 60.0
GEAR_H = default_model().gear_h   # m: the base's height on the ground


# --- flights beyond the shipped scenarios: scenario files (plant/scenario_files/FORMAT.md) ---------------------

#: The issue's flights beyond the shipped scenarios (bench/flights/*.toml, which the tests fly too): key -> text.
FLIGHTS = Path(__file__).resolve().parent / "flights"
FILES: dict[str, str] = {p.stem: p.read_text() for p in sorted(FLIGHTS.glob("*.toml"))}


def with_rotor_lag(name: str, tau_scale: float) -> str:
    """A shipped scenario's file with the plant's rotor time constant tau_scale times the fcu's (which stays)."""
    return sf.shipped(name).read_text() + f"\n[vehicle]\nrotor_time_constant_scale = {tau_scale!r}\n"


@dataclass(frozen=True)
class Flight:
    """One flight of the evaluation: the shipped scenario named key, or the scenario file `toml` (its text)."""

    key: str
    toml: str = ""


@functools.cache
def _resolved(toml: str, key: str) -> sf.Scenario:
    f = sf.loads(toml, f"<robust_eval {key}>")
    fscen.check(f)
    return f.nominal()


def flyable(f: Flight) -> str | sf.Scenario:
    """What `gcs.sim.run` flies for f: a shipped name, or its file's nominal flight."""
    return _resolved(f.toml, f.key) if f.toml else f.key


@dataclass(frozen=True)
class Noise:
    """Sensor errors of the fcu's measurement (a stand-in until the plant has its own sensor models).

    The PX4-SITL Gazebo IMU numbers (iris.sdf): gyro white noise N / sqrt(dt) per sample, a turn-on bias and a
    first-order Gauss-Markov bias; an attitude-estimate error q_meas = q (x) exp(e) with a white part and a
    Gauss-Markov part (0.2, 0.2, 0.5 deg, 20 s). Seeded: the same seed gives the same errors to every controller.
    """

    seed: int = 1
    gyro_density: float = 0.00018665          # rad/s/sqrt(Hz)
    gyro_on_sigma: float = 0.0087             # rad/s
    gyro_rw: float = 3.8785e-05               # rad/s^2/sqrt(Hz), 1000 s correlation
    att_white_deg: float = 0.02
    att_gm_deg: tuple[float, float, float] = (0.2, 0.2, 0.5)
    att_tau: float = 20.0
    scale: float = 1.0                        # all of it times this


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _exp(v: np.ndarray) -> np.ndarray:
    a = float(np.linalg.norm(v))
    if a < 1e-15:
        return np.array([1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]])
    return np.concatenate(([math.cos(a / 2)], math.sin(a / 2) * v / a))


def fly_noisy(scenario: str | sf.Scenario, controller: str, params: dict, noise: Noise) -> sim.RunResult:
    """`gcs.sim.run`'s loop with sensor errors added to the measurement the fcu gets (traces as sim.run's)."""
    fs, ps = sim.flight(scenario)
    duration = fs.duration_s
    gains = gains_from_params({**fs.params(controller), **(params or {})})
    model = ps.model()
    nominal = ctl.default_nominal()
    n = model.n_links
    lay = Layout(n)
    steps = int(round(duration * 1e6 / DT_US))
    plant = Plant(model, ps.delta, ground=True)
    rng = np.random.default_rng(noise.seed)
    dt = DT_US * 1e-6
    k = noise.scale
    g_on = k * rng.normal(0.0, noise.gyro_on_sigma, 3)
    sb = k * noise.gyro_rw * math.sqrt(1000.0 / 2.0)
    g_b = rng.normal(0.0, sb, 3)
    phi_g = math.exp(-dt / 1000.0)
    sa = k * np.radians(np.asarray(noise.att_gm_deg))
    a_b = rng.normal(0.0, 1.0, 3) * sa
    phi_a = math.exp(-dt / noise.att_tau)
    x = ps.initial_state(model)
    cs = ctl.initial_state(n)
    T = np.arange(steps, dtype=np.int64) * DT_US
    X = np.full((steps, lay.size), np.nan)
    E = np.full((steps, 3), np.nan)
    EC = np.full((steps, 3), np.nan)
    QC = np.full((steps, n), np.nan)
    OM = np.full((steps, 4), np.nan)
    DG = np.zeros((steps, DIAG.size()))
    contact = 0
    for i in range(steps):
        t_us = int(T[i])
        X[i] = x
        E[i] = euler_from_quat(x[lay.quat])
        m = hil.measure(x, t_us, n)
        w_err = k * noise.gyro_density / math.sqrt(dt) * rng.standard_normal(3) + g_on + g_b
        a_err = k * math.radians(noise.att_white_deg) * rng.standard_normal(3) + a_b
        g_b = phi_g * g_b + sb * math.sqrt(1.0 - phi_g ** 2) * rng.standard_normal(3)
        a_b = phi_a * a_b + sa * math.sqrt(1.0 - phi_a ** 2) * rng.standard_normal(3)
        q_meas = _quat_mul(x[lay.quat], _exp(a_err))
        w_meas = x[lay.w_B] + w_err
        rates = hil.vec_to_mav(w_meas).astype(np.float32)
        m = m._replace(quat=hil.quat_to_mav(q_meas).astype(np.float32), rates=rates, gyro=rates)
        target = fs.target(t_us)
        EC[i] = target.euler
        cs, out, diag, controls, _ = ctl.wire_step(cs, gains, m, target, True, nominal)
        wc, tc, grip = hil.decode_controls(controls, n)
        res = plant.step(x, wc, tc, t_us, ps.payload_inertia(model, t_us, grip))
        x = res.x
        DG[i] = diag.x
        QC[i] = target.q
        OM[i] = wc
        contact += res.contact
        if not np.all(np.isfinite(x)):
            break

    def v3(j: int) -> np.ndarray:
        return DG[:, j:j + 3].copy()
    counts = {"sat_rotor": int(DG[:, D.SAT_ROTOR].sum()), "fallback_steps": int(DG[:, D.FALLBACK].sum()),
              "contact_steps": int(contact)}
    global LAST_DIAG
    LAST_DIAG = DG
    return sim.RunResult(scenario=fs.name, controller=controller, params=dict(gains.values), seed=gains.seed,
                         gamma=None, time_us=T, x=X, euler=E, euler_cmd=EC, euler_cmd_filtered=v3(D.EULER_C),
                         q_cmd=QC, omega_c=OM, tau_c=np.zeros((steps, n)),
                         sigma1=v3(D.SIGMA1), sigma2=v3(D.SIGMA2), nn_delta=v3(D.NN_DELTA),
                         W_norm=DG[:, D.W_NORM].copy(), V_norm=DG[:, D.V_NORM].copy(), counts=counts,
                         fallback_reason=DG[:, D.FALLBACK_REASON].astype(np.int8))


LAST_DIAG: np.ndarray | None = None   # the diagnostics of the last noisy flight
NOISE: Noise | None = None          # set by --noise: every flight of the run gets these sensor errors


def fly(f: Flight, controller: str, params: dict | None = None) -> sim.RunResult:
    """Fly one flight in-process, for its file's duration (with the sensor errors of NOISE, if set)."""
    p = dict(params or {}) if controller == "robust" else {}
    if NOISE is not None:
        return fly_noisy(flyable(f), controller, p, NOISE)
    return sim.run(flyable(f), controller, None, p)


def body_z(euler: np.ndarray) -> np.ndarray:
    """World coordinates of the body z axis for rows of 3-2-1 Euler angles (thesis frame)."""
    f, t, p = euler[:, 0], euler[:, 1], euler[:, 2]
    return np.stack([np.cos(f) * np.sin(t) * np.cos(p) + np.sin(f) * np.sin(p),
                     np.cos(f) * np.sin(t) * np.sin(p) - np.sin(f) * np.cos(p),
                     np.cos(f) * np.cos(t)], axis=1)


def lost(r: sim.RunResult) -> tuple[bool, str]:
    """Whether the flight lost control (module docstring), and why."""
    lay = Layout(r.q_cmd.shape[1])
    if not np.all(np.isfinite(r.x)):
        return True, "non-finite"
    if r.counts.get("contact_steps", 0) > 0 or np.any(r.x[:, lay.p_W][:, 2] <= GEAR_H + 1e-9):
        return True, "ground"
    z = body_z(r.euler)
    zc = body_z(r.euler_cmd_filtered)
    err = np.degrees(np.arccos(np.clip(np.sum(z * zc, axis=1), -1.0, 1.0)))
    tilt = np.degrees(np.arccos(np.clip(z[:, 2], -1.0, 1.0)))
    if np.any(tilt > TILT_MAX_DEG):
        return True, f"tilt {tilt.max():.0f} deg"
    above = err > TILT_LOST_DEG
    run = 0
    for a in above:
        run = run + 1 if a else 0
        if run * DT > TILT_LOST_S:
            return True, "tilt error > 30 deg for 1 s"
    return False, ""


def score(r: sim.RunResult) -> dict:
    """The numbers the goals look at."""
    m = r.metrics()
    e = np.degrees(r.err)
    nrm = np.linalg.norm(e, axis=1)
    t = r.time_us * 1e-6
    out = {"rms": float(m["rms_deg"]) if np.isfinite(m["rms_deg"]) else math.inf, "max": float(np.nanmax(nrm))}
    is_lost, why = lost(r)
    out["lost"], out["why"] = is_lost, why
    last = t >= t[-1] - 5.0 + 1e-9
    out["rms_last5"] = float(np.sqrt(np.nanmean(nrm[last] ** 2)))
    w = (t >= 14.0) & (t < 24.0)
    if np.any(w):
        y = np.degrees(r.euler[w, 2])
        out["yaw_p2p_14_24"] = float(np.nanmax(y) - np.nanmin(y))
    out["rp_max"] = float(np.nanmax(np.abs(e[:, :2])))
    out["fallback_steps"] = int(r.counts.get("fallback_steps", 0))
    out["sat"] = int(r.counts.get("sat_rotor", 0))
    return out


# --- the goals' flights ---------------------------------------------------------------------------------------

NAMED = ["1", "2", "3", "4", "5", "6", "7", "payload", "stress-payload0", "stress-dstep", "demo", "pay05",
         "pay05-0", "yaw30", "dstep-2", "stress-dstep2"]
LAG = ["4", "5", "payload", "stress-payload0", "demo"]


def flights() -> list[Flight]:
    fl = [Flight(k, FILES.get(k, "")) for k in NAMED]
    fl += [Flight(f"{k}@tau1.4", with_rotor_lag(k, 1.4)) for k in LAG]
    return fl


def _job(args: tuple) -> tuple[str, str, dict]:
    f, controller, params = args
    if controller == "adaptive" and "adaptive" not in sim.flight(flyable(f))[0].controllers:
        return f.key, controller, None
    try:
        return f.key, controller, score(fly(f, controller, params))
    except Exception as exc:  # noqa: BLE001 - a diverged plant is a lost flight
        return f.key, controller, {"rms": math.inf, "lost": True, "why": f"{type(exc).__name__}", "max": math.inf,
                                   "rms_last5": math.inf, "rp_max": math.inf, "fallback_steps": 0, "sat": 0}


def _pool(jobs: int) -> ProcessPoolExecutor:
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    return ProcessPoolExecutor(max_workers=jobs, mp_context=ctx)


def run_goals(params: dict, controllers: tuple[str, ...] = ("baseline", "adaptive", "robust"), jobs: int = 2,
              only: list[str] | None = None) -> dict:
    """Every flight of goals 1-5 with each controller: {key: {controller: score}}."""
    fl = [f for f in flights() if only is None or f.key in only]
    plan = [(f, c, params) for f in fl for c in controllers]
    res: dict = {}
    sim.run("1", "robust", 0.01)          # compile / load the kernels before forking
    with _pool(jobs) as pool:
        for key, c, sc in pool.map(_job, plan):
            if sc is not None:
                res.setdefault(key, {})[c] = sc
    return res


def check_goals(res: dict) -> list[tuple[str, bool, str]]:
    """Each goal's verdict: (goal, met, evidence)."""
    out = []

    def g(k: str, c: str, f: str = "rms") -> float:
        return res[k][c][f]

    better = ["1", "4", "5", "6", "7", "payload", "stress-payload0", "stress-dstep", "demo", "pay05", "pay05-0",
              "yaw30"]
    bad = [k for k in better if k in res and not g(k, "robust") < g(k, "baseline")]
    out.append(("1a beats the baseline", not bad, "worse: " + ", ".join(bad) if bad else "all"))
    eq = [k for k in ("2", "3") if k in res and not g(k, "robust") <= 1.01 * g(k, "baseline")]
    out.append(("1b cases 2, 3 within 1 %", not eq, ", ".join(
        f"{k}: {g(k, 'robust') / g(k, 'baseline'):.4f}" for k in ("2", "3") if k in res)))
    nn = [k for k in ("4", "5", "7") if k in res and not g(k, "robust") <= g(k, "adaptive")]
    out.append(("2 >= the thesis NN in 4, 5, 7", not nn, "worse: " + ", ".join(nn) if nn else "all"))
    if "demo" in res:
        yr, yb = g("demo", "robust", "yaw_p2p_14_24"), g("demo", "baseline", "yaw_p2p_14_24")
        out.append(("3 demo yaw p2p 14-24 s <= baseline", yr <= yb, f"{yr:.3f} vs {yb:.3f} deg"))
    if "dstep-2" in res and "stress-dstep2" in res:
        ok = not res["dstep-2"]["robust"]["lost"] and not res["stress-dstep2"]["robust"]["lost"] and \
            res["stress-dstep2"]["robust"]["rp_max"] <= 10.0
        out.append(("4 holds [2,-2,0]; dstep2 roll/pitch <= 10 deg", ok,
                    f"[2,-2,0] rms {g('dstep-2', 'robust'):.3f}, dstep2 roll/pitch max "
                    f"{res['stress-dstep2']['robust']['rp_max']:.2f} deg"))
    lag = [f"{k}@tau1.4" for k in LAG if f"{k}@tau1.4" in res]
    badl = [k for k in lag if not g(k, "robust") < g(k, "baseline")]
    out.append(("5 better than the baseline at 1.4 tau", not badl, "worse: " + ", ".join(badl) if badl else "all"))
    return out


def print_table(res: dict) -> None:
    """RMS of ||phi - phi_c|| (deg; * = lost) per flight and controller, robust/baseline, and the goals' extras."""
    cs = [c for c in ("baseline", "adaptive", "robust") if any(c in v for v in res.values())]
    print(f"{'flight':>22} " + " ".join(f"{c:>10}" for c in cs) + "    r/b   notes")
    for k, v in res.items():
        row = " ".join((f"{v[c]['rms']:10.4f}" + ("*" if v[c]["lost"] else " ")) if c in v else f"{'-':>10} "
                       for c in cs)
        rb, bl = v.get("robust", {}), v.get("baseline", {})
        ratio = f"{rb['rms'] / bl['rms']:6.3f}" if rb and bl and math.isfinite(bl["rms"]) else f"{'-':>6}"
        notes = []
        if k.startswith("demo") and rb:
            notes.append(f"last 5 s {bl.get('rms_last5', math.nan):.3f} / {rb['rms_last5']:.3f}, yaw p2p 14-24 s "
                         f"{bl.get('yaw_p2p_14_24', math.nan):.3f} / {rb.get('yaw_p2p_14_24', math.nan):.3f} (b/r)")
        if k == "stress-dstep2" and rb:
            notes.append(f"roll/pitch |e| max {rb['rp_max']:.2f} deg")
        fb = v.get("adaptive", {}).get("fallback_steps", 0)
        if fb:
            notes.append(f"NN fallback {fb} steps")
        for c in cs:
            if c in v and v[c]["lost"]:
                notes.append(f"{c} lost: {v[c]['why']}")
        print(f"{k:>22} {row} {ratio}   " + "; ".join(notes))


# --- goal 6: Monte Carlo --------------------------------------------------------------------------------------

def sample(i: int, seed: int = 2024) -> dict:
    """The i-th random flight of goal 6 (independent streams per index)."""
    rng = np.random.default_rng([seed, i])
    return {"i": i, "mass": float(rng.uniform(0.0, 0.5)), "t_grasp": float(rng.uniform(2.0, 10.0)),
            "hold": float(rng.uniform(3.0, 10.0)), "inertia": [float(v) for v in rng.uniform(0.7, 1.3, 3)],
            "t_step": float(rng.uniform(3.0, 15.0)),
            "step": [float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-0.1, 0.1))],
            "tau": float(rng.uniform(0.6, 1.4))}


def mc_flight(sm: dict) -> Flight:
    """The i-th random flight as a scenario file: payload's commands, a step moment at t_step (zero before), the
    payload held over [t_grasp, t_grasp + hold), the body inertia and the rotor time constant scaled."""
    def num(v: float) -> str:
        return repr(float(v))
    base = FILES["pay05"].split("\n[payload]")[0]          # pay05's header, [params] and commands
    base = base.replace('name = "pay05"', f'name = "mc{sm["i"]}"')
    base = base.replace("description = \"payload's commands, a 0.5 kg point mass held 5-15 s\"",
                        'description = "goal 6 sample"')
    delta = "".join(f'\n[[delta.{a}]]\nkind = "step"\nnm = {num(v)}\nat = {num(sm["t_step"])}\n'
                    for a, v in zip("xyz", sm["step"], strict=True))
    text = (base + delta + f"\n[payload]\nmass = {num(sm['mass'])}\nheld = [[{num(sm['t_grasp'])}, "
            f"{num(sm['t_grasp'] + sm['hold'])}]]\n"
            + f"\n[vehicle]\ninertia_scale = [{', '.join(num(v) for v in sm['inertia'])}]\n"
            f"rotor_time_constant_scale = {num(sm['tau'])}\n")
    return Flight(f"mc{sm['i']}", text)


def _mc_job(args: tuple) -> dict:
    global NOISE
    sm, params = args
    out = dict(sm)
    if NOISE is not None:                 # each random flight its own sensor errors (the same for both controllers)
        NOISE = replace(NOISE, seed=100003 * NOISE.seed + sm["i"])
    for c in ("baseline", "robust"):
        _, _, sc = _job((mc_flight(sm), c, params))
        out[c] = {"rms": sc["rms"], "lost": sc["lost"], "why": sc["why"]}
    return out


def run_mc(n: int, params: dict, jobs: int = 2, seed: int = 2024, start: int = 0) -> list[dict]:
    sim.run("1", "robust", 0.01)
    plan = [(sample(i, seed), params) for i in range(start, start + n)]
    with _pool(jobs) as pool:
        return list(pool.map(_mc_job, plan, chunksize=4))


def summarise_mc(rows: list[dict]) -> dict:
    n = len(rows)
    better = sum(1 for r in rows if r["robust"]["rms"] <= r["baseline"]["rms"])
    lost_b = sum(1 for r in rows if r["baseline"]["lost"])
    lost_r = sum(1 for r in rows if r["robust"]["lost"])
    lost_r_held_b = [r["i"] for r in rows if r["robust"]["lost"] and not r["baseline"]["lost"]]
    ratio = np.array([r["robust"]["rms"] / r["baseline"]["rms"] for r in rows])
    return {"n": n, "frac_le": better / n, "lost_baseline": lost_b, "lost_robust": lost_r,
            "robust_lost_baseline_held": lost_r_held_b, "ratio_median": float(np.median(ratio)),
            "ratio_p95": float(np.percentile(ratio, 95)), "ratio_max": float(ratio.max()),
            "worst": sorted(rows, key=lambda r: -r["robust"]["rms"] / r["baseline"]["rms"])[:5]}


# --- goal 7: timing -------------------------------------------------------------------------------------------

def timing(calls: int = 20000, params: dict | None = None) -> dict:
    """Mean µs per control_kernel call, thesis NN (case 5) vs robust, same state and measurement (best of 5)."""
    model = default_model()
    fs = fscen.get("5")
    nom = ctl.default_nominal()
    args = nom.kernel_args()
    x = initial_state(model)
    meas = hil.measure(x, 0, model.n_links).core_vector()
    tgt = fs.target(1000).vector
    res = {}
    for name, p in (("adaptive", fs.params("adaptive")), ("robust", {**fs.params("robust"), **(params or {})})):
        g = gains_from_params(p)
        s = ctl.initial_state().x
        s_out = np.empty_like(s)
        out = np.empty(6)
        diag = np.empty(DIAG.size())
        for _ in range(50):                 # leave the start-up branches
            K.control_kernel(g.packed, g.V0, *args, s, meas, tgt, True, s_out, out, diag)
            s = s_out.copy()
        best = math.inf
        for _ in range(5):
            t = time.perf_counter()
            for _ in range(calls):
                K.control_kernel(g.packed, g.V0, *args, s, meas, tgt, True, s_out, out, diag)
            best = min(best, (time.perf_counter() - t) / calls * 1e6)
        res[name] = best
    res["ratio"] = res["robust"] / res["adaptive"]
    # the same inside compiled code (no Python call overhead): a numba loop over the kernel
    from numba import njit

    @njit
    def loop(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, meas, tgt, s_out, out, diag, n):
        for _ in range(n):
            K.control_kernel(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, meas, tgt, True,
                             s_out, out, diag)

    for name, p in (("adaptive", fs.params("adaptive")), ("robust", {**fs.params("robust"), **(params or {})})):
        g = gains_from_params(p)
        s = ctl.initial_state().x
        s_out = np.empty_like(s)
        out = np.empty(6)
        diag = np.empty(DIAG.size())
        for _ in range(50):
            K.control_kernel(g.packed, g.V0, *args, s, meas, tgt, True, s_out, out, diag)
            s = s_out.copy()
        loop(g.packed, g.V0, *args, s, meas, tgt, s_out, out, diag, 10)
        best = math.inf
        for _ in range(5):
            t = time.perf_counter()
            loop(g.packed, g.V0, *args, s, meas, tgt, s_out, out, diag, calls)
            best = min(best, (time.perf_counter() - t) / calls * 1e6)
        res[name + "_compiled"] = best
    res["ratio_compiled"] = res["robust_compiled"] / res["adaptive_compiled"]
    return res


#: Each mechanism of the robust law switched off alone (on top of the defaults): what it buys.
ABLATIONS: dict[str, dict] = {
    "robust (defaults)": {},
    "I0 for S (Assumption 1)": {"RB_FULL_AB": 0},
    "no inertia margin, c = 1": {"RB_JSCL_X": 1, "RB_JSCL_Y": 1, "RB_JSCL_Z": 1},
    "no prediction term, gam_p = 0": {"RB_GAM_P": 0},
    "no tracking term, gam_s = 0": {"RB_GAM_S": 0},
    "no rotor-lag lead, kappa = 0": {"RB_LEAD": 0},
    "per-rotor clipping mixer": {"RB_PRIO_MIX": 0},
    "no collective boost": {"RB_BOOST": 0},
    "no anti-windup": {"RB_AW": 0},
    "no yaw-rate bound": {"RB_YAW_RMAX": 50},
    "no command preview": {"RB_T_PRE": 0},
    "thesis SMC gains": {**{f"RB_LAM1_{a}": v for a, v in zip("RPY", (20, 5, 8), strict=True)},
                         **{f"RB_KP1_{a}": v for a, v in zip("RPY", (1, 1, 0.1), strict=True)},
                         **{f"RB_KS1_{a}": v for a, v in zip("RPY", (5, 5, 0.1), strict=True)},
                         **{f"RB_LAM2_{a}": v for a, v in zip("XYZ", (0.5, 0.1, 0.5), strict=True)},
                         **{f"RB_KP2_{a}": v for a, v in zip("XYZ", (1, 1, 0.1), strict=True)},
                         **{f"RB_KS2_{a}": v for a, v in zip("XYZ", (1, 1, 0.1), strict=True)}},
}
ABL_FLIGHTS = ["1", "3", "4", "7", "payload", "stress-payload0", "stress-dstep", "demo", "pay05-0", "yaw30",
               "dstep-2", "stress-dstep2", "5@tau1.4", "demo@tau1.4"]


def run_ablations(jobs: int = 2) -> None:
    """The ablation table: RMS (deg; * lost) per flight with each mechanism off; dstep2 shows its roll/pitch max."""
    fl = {f.key: f for f in flights()}
    plan = [(fl[k], "robust", {**p}) for p in ABLATIONS.values() for k in ABL_FLIGHTS]
    sim.run("1", "robust", 0.01)
    with _pool(jobs) as pool:
        res = list(pool.map(_job, plan))
    print(f"{'mechanism off':<30}" + "".join(f"{k[:9]:>10}" for k in ABL_FLIGHTS) + "   demo yaw p2p")
    i = 0
    for name in ABLATIONS:
        row = ""
        yaw = ""
        for k in ABL_FLIGHTS:
            sc = res[i][2]
            i += 1
            v = sc["rp_max"] if k == "stress-dstep2" else sc["rms"]
            row += f"{v:9.3f}" + ("*" if sc["lost"] else " ")
            if k == "demo":
                yaw = f"{sc.get('yaw_p2p_14_24', float('nan')):8.3f}"
        print(f"{name:<30}{row}  {yaw}")
    print("(stress-dstep2: largest roll/pitch error, deg; others: RMS of ||phi - phi_c||, deg; * = lost)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--goals", action="store_true", help="fly goals 1-5 (baseline, adaptive, robust)")
    ap.add_argument("--only", default=None, help="comma-separated flight keys")
    ap.add_argument("--robust-only", action="store_true", help="fly the robust law only")
    ap.add_argument("--mc", type=int, default=0, help="goal 6: number of paired random flights")
    ap.add_argument("--mc-start", type=int, default=0)
    ap.add_argument("--mc-out", default=None, help="write the Monte Carlo rows as JSON here")
    ap.add_argument("--timing", action="store_true", help="goal 7: time control_kernel")
    ap.add_argument("--params", default="{}", help="JSON parameter overrides for the robust law")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--ref", default=None, help="JSON cache of the baseline and NN results (written if absent)")
    ap.add_argument("--noise", type=int, default=None, help="add sensor errors (Noise) with this seed")
    ap.add_argument("--ablate", action="store_true", help="fly the ablation table (each mechanism off)")
    ap.add_argument("--noise-scale", type=float, default=1.0)
    a = ap.parse_args(argv)
    params = json.loads(a.params)
    global NOISE
    if a.noise is not None:
        NOISE = Noise(seed=a.noise, scale=a.noise_scale)
    ok = True
    if a.goals:
        only = a.only.split(",") if a.only else None
        cs = ("robust",) if a.robust_only else ("baseline", "adaptive", "robust")
        t = time.perf_counter()
        ref = None
        if a.ref and not a.robust_only:
            try:
                with open(a.ref) as f:
                    ref = json.load(f)
                cs = ("robust",)
            except (OSError, ValueError):
                ref = None
        res = run_goals(params, cs, a.jobs, only)
        if a.ref and ref is None and not a.robust_only:
            with open(a.ref, "w") as f:
                json.dump({k: {c: v[c] for c in ("baseline", "adaptive") if c in v} for k, v in res.items()}, f)
        if ref is not None:
            for k in res:
                res[k] = {**ref.get(k, {}), **res[k]}
        print_table(res)
        if not a.robust_only or ref is not None:
            for goal, met, ev in check_goals(res):
                print(f"  goal {goal:<48} {'MET' if met else 'NOT MET':>8}  {ev}")
                ok &= met
        print(f"  ({time.perf_counter() - t:.1f} s wall)")
    if a.mc:
        t = time.perf_counter()
        rows = run_mc(a.mc, params, a.jobs, start=a.mc_start)
        if a.mc_out:
            with open(a.mc_out, "w") as f:
                json.dump(rows, f)
        s = summarise_mc(rows)
        met = s["frac_le"] >= 0.95 and not s["robust_lost_baseline_held"]
        ok &= met
        print(f"goal 6: {s['n']} pairs, robust RMS <= baseline in {100 * s['frac_le']:.1f} %, lost: baseline "
              f"{s['lost_baseline']}, robust {s['lost_robust']} (lost where the baseline held: "
              f"{s['robust_lost_baseline_held']}); RMS ratio median {s['ratio_median']:.3f}, p95 "
              f"{s['ratio_p95']:.3f}, max {s['ratio_max']:.3f}  -> {'MET' if met else 'NOT MET'} "
              f"({time.perf_counter() - t:.0f} s wall)")
        for r in s["worst"]:
            print(f"   worst: #{r['i']} robust {r['robust']['rms']:.3f} baseline {r['baseline']['rms']:.3f} "
                  f"m={r['mass']:.2f} tau={r['tau']:.2f} step={np.round(r['step'], 2).tolist()} "
                  f"I={np.round(r['inertia'], 2).tolist()}")
    if a.ablate:
        run_ablations(a.jobs)
    if a.timing:
        tm = timing(params=params)
        met = tm["ratio"] <= 2.0
        ok &= met
        met = met and tm["ratio_compiled"] <= 2.0
        print(f"goal 7: control_kernel from Python {tm['robust']:.2f} µs (robust) vs {tm['adaptive']:.2f} µs "
              f"(thesis NN, case 5): ratio {tm['ratio']:.2f}; in a compiled loop {tm['robust_compiled']:.2f} vs "
              f"{tm['adaptive_compiled']:.2f} µs: ratio {tm['ratio_compiled']:.2f} -> {'MET' if met else 'NOT MET'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
