"""Evaluation of the robust attitude law (CTL_MODE 1, `fcu.robust`) against the thesis' baseline and NN.

Flies the named flights in-process (`gcs.sim.run`) with baseline, adaptive (the thesis' NN) and robust, prints one
table and checks each criterion the robust law was built to meet (`check_goals`); `--mc N` flies N paired random
flights (2 workers); `--timing` times the control kernel alone (robust at most 2x the thesis NN's cost).

Run: `PYTHONPATH=. .venv/bin/python bench/robust_eval.py [--goals] [--mc 1000] [--timing] [--params JSON]`
(`--noise SEED`: with sensor errors; `--ablate`: each mechanism off in turn).

Every flight is a scenario file (plant/scenario_files/FORMAT.md): a shipped one by name, or one of bench/flights/
(`FILES`: pay05, pay05-0, yaw30, dstep-2; `with_rotor_lag`: a shipped file with
vehicle.rotor_time_constant_scale; `mc_flight`: the paired random flights), flown for the file's duration.

A flight loses control by `gcs.scoring.lost`, the one definition (through `RunResult.metrics`); `--noise` flies
the plant's own sensor errors (`plant.realism`), `--mc` the paired random flights (until scenario files can turn
realism on, when it moves to `gcs sweep`).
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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.runtime import cache  # noqa: E402

cache.setup()                     # before numba is imported: the kernels' on-disk cache of these sources

from fcu import controller as ctl  # noqa: E402
from fcu import kernels as K  # noqa: E402
from fcu import scenarios as fscen  # noqa: E402
from fcu.layouts import DIAG  # noqa: E402
from fcu.params import gains_from_params  # noqa: E402
from gcs import sim  # noqa: E402
from plant import scenario_file as sf  # noqa: E402
from plant.hil import contract as hil  # noqa: E402
from plant.model import default_model  # noqa: E402
from plant.realism.config import Realism  # noqa: E402
from plant.realism.noise import NoiseParams  # noqa: E402
from plant.state import initial_state  # noqa: E402

# --- flights beyond the shipped scenarios: scenario files (plant/scenario_files/FORMAT.md) ---------------------

#: The named flights beyond the shipped scenarios (bench/flights/*.toml, which the tests fly too): key -> text.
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


def noise(scale: float = 1.0) -> Realism:
    """The plant's sensor errors alone (`plant.realism.noise`: PX4-SITL Gazebo's IMU and an attitude estimate's
    errors), every error `scale` times its default; no drag, no wind."""
    p = NoiseParams()
    keep = {n for n in p.__dataclass_fields__ if "correlation_time" in n or n.endswith("_rate")}
    scaled = {n: getattr(p, n) if n in keep else tuple(scale * v for v in getattr(p, n))
              if isinstance(getattr(p, n), tuple) else scale * getattr(p, n) for n in p.__dataclass_fields__}
    return Realism(enabled=True, drag=False, wind=False, noise=True, noise_params=NoiseParams(**scaled))


NOISE: tuple[Realism, int] | None = None   # set by --noise: every flight gets these sensor errors, this seed


def fly(f: Flight, controller: str, params: dict | None = None) -> sim.RunResult:
    """Fly one flight in-process (`gcs.sim.run`), for its file's duration (with NOISE's sensor errors, if set)."""
    p = dict(params or {}) if controller == "robust" else {}
    if NOISE is not None:
        return sim.run(flyable(f), controller, None, p, realism=NOISE[0], realism_seed=NOISE[1])
    return sim.run(flyable(f), controller, None, p)


def score(r: sim.RunResult) -> dict:
    """The numbers the goals look at."""
    m = r.metrics()                        # gcs.scoring's: the RMS and lost, the one definition
    e = np.degrees(r.err)
    nrm = np.linalg.norm(e, axis=1)
    t = r.time_us * 1e-6
    out = {"rms": float(m["rms_deg"]) if np.isfinite(m["rms_deg"]) else math.inf, "max": float(np.nanmax(nrm))}
    out["lost"], out["why"] = bool(m["lost"]), m["lost_why"] or ""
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
    return ProcessPoolExecutor(jobs, mp.get_context("fork" if "fork" in mp.get_all_start_methods() else None))


def run_goals(params: dict, controllers: tuple[str, ...] = ("baseline", "adaptive", "robust"), jobs: int = 2,
              only: list[str] | None = None) -> dict:
    """Every named flight with each controller: {key: {controller: score}}."""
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


# --- Monte Carlo: paired random flights -----------------------------------------------------------------------

def sample(i: int, seed: int = 2024) -> dict:
    """The i-th paired random flight (independent streams per index)."""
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
        NOISE = (NOISE[0], 100003 * NOISE[1] + sm["i"])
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


# --- timing: the robust step's cost against the thesis NN's ---------------------------------------------------

def timing(calls: int = 20000, params: dict | None = None) -> dict:
    """Mean µs per control_kernel call, thesis NN (case 5) vs robust, same state and measurement (best of 5), from
    Python and inside compiled code (a numba loop over the kernel: no Python call overhead)."""
    from numba import njit
    model = default_model()
    fs = fscen.get("5")
    args = ctl.default_nominal().kernel_args()
    meas = hil.measure(initial_state(model), 0, model.n_links).core_vector()
    tgt = fs.target(1000).vector

    @njit
    def loop(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, meas, tgt, s_out, out, diag, n):
        for _ in range(n):
            K.control_kernel(G, V0, I6, R0, p, rotor, tau_max, I0, I0inv, m_total, grav, dt, s, meas, tgt, True,
                             s_out, out, diag)

    def python_loop(*a: object) -> None:        # a: the kernel's arguments before `True`, s_out, out, diag, n
        for _ in range(a[-1]):
            K.control_kernel(*a[:-4], True, *a[-4:-1])

    res = {}
    for name, p in (("adaptive", fs.params("adaptive")), ("robust", {**fs.params("robust"), **(params or {})})):
        g = gains_from_params(p)
        s = ctl.initial_state().x
        s_out, out, diag = np.empty_like(s), np.empty(6), np.empty(DIAG.size())
        for _ in range(50):                 # leave the start-up branches
            K.control_kernel(g.packed, g.V0, *args, s, meas, tgt, True, s_out, out, diag)
            s = s_out.copy()
        loop(g.packed, g.V0, *args, s, meas, tgt, s_out, out, diag, 10)
        for suffix, run in (("", python_loop), ("_compiled", loop)):
            best = math.inf
            for _ in range(5):
                t = time.perf_counter()
                run(g.packed, g.V0, *args, s, meas, tgt, s_out, out, diag, calls)
                best = min(best, (time.perf_counter() - t) / calls * 1e6)
            res[name + suffix] = best
    res["ratio"] = res["robust"] / res["adaptive"]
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
    ap.add_argument("--noise", type=int, default=None, help="add the plant's sensor errors, with this seed")
    ap.add_argument("--ablate", action="store_true", help="fly the ablation table (each mechanism off)")
    ap.add_argument("--noise-scale", type=float, default=1.0)
    a = ap.parse_args(argv)
    params = json.loads(a.params)
    global NOISE
    if a.noise is not None:
        NOISE = (noise(a.noise_scale), a.noise)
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
