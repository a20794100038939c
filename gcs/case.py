"""`gcs case FILE|N`: fly a scenario over the wire (plant + fcu processes in lockstep), score the plant's file.

FILE is a scenario file or a shipped scenario's name ("5", "payload", ...); `--sample K` flies its draw K. Both
processes are given the same file and sample (`--scenario FILE --sample K`): the plant flies its vehicle, Delta and
payload, the fcu its commands and parameters. The trajectory and the scores are `gcs run`'s, bit for bit.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fcu import scenarios as fscen
from fcu.ground.contract import Ports
from gcs import run as grun
from gcs import scoring, sim
from gcs.cli import UserError, about
from gcs.sitl import CTRL_C_GRACE_S, Pair, add_pair_flags, ensure_free, shielded
from plant import scenario_file as sf
from plant.frames import euler_rows
from plant.params import VALUES
from plant.runtime import args as argtypes
from plant.runtime import compiling
from plant.sim.trajectory import read_trajectory
from plant.state import Layout

if TYPE_CHECKING:
    from gcs.viewer import ViewerSession



def score(traj_path: str | Path, case: str | fscen.FlightScenario, controller: str = "baseline") -> dict[str, object]:
    """A flight's scores from a plant trajectory file (`gcs.scoring.flight_scores`, as `gcs.sim.RunResult.metrics`):
    against the scenario's raw command (or its [score]'s), lost or holds against the command the loops tracked
    (the fcu's filter replayed: `gcs.sim.filtered_commands`)."""
    tr = read_trajectory(traj_path)
    fs = case if isinstance(case, fscen.FlightScenario) else fscen.get(case)
    lay = Layout(tr.n_links)
    cmd = np.array([fs.raw_command(int(t)) for t in tr.t_us])
    q_cmd = np.array([fs.joint_command(int(t)) for t in tr.t_us])
    filt = sim.filtered_commands(fs, controller, tr.t_us, tr.x[0])
    sc = fs.scenario.score
    s = scoring.flight_scores(tr.t_us, tr.x, euler_rows(np.ascontiguousarray(tr.x[:, lay.quat])), cmd, filt,
                              tr.x[:, lay.q], q_cmd, against=sc.against, window=sc.window,
                              ground_m=VALUES["gear_h"])
    return {**s, "steps": int(tr.t_us.size)}


def fly(case: str, controller: str, ports: Ports, instance: int, speed: str, out: Path,
        duration_s: float | None = None, vs: ViewerSession | None = None, sample: int | None = None,
        stem: str | None = None, started: Callable[[], None] | None = None) -> dict[str, Any]:
    """One run over the wire; returns its JSON row (scores, both processes' counts, the trajectory file).

    case: a shipped scenario's name or a scenario file's path, flown at `sample` (None: nominal) by both
    processes. vs: a `gcs.viewer.ViewerSession` both processes log into (its recording id, its parts); the caller
    merges. stem: of the output files (default case<case>). started: called once both processes answer.
    """
    fsc = fscen.load(case, sample)
    if duration_s is None:
        duration_s = fsc.duration_s
    stem = f"{stem or f'case{case}'}_{controller}"
    traj, ps, fs_ = out / f"{stem}.npy", out / f"{stem}_plant.json", out / f"{stem}_fcu.json"
    which = ["--scenario", case] + ([] if sample is None else ["--sample", str(sample)])
    pair = Pair(ports, instance, log_dir=out, what="gcs case",
                plant_args=[*which, "--realism", "off", "--duration", f"{duration_s:g}", "--speed", speed,
                            "--trajectory", str(traj), "--summary", str(ps), "--status-s", "0",
                            *(vs.child_args("plant") if vs is not None else [])],
                fcu_args=[*which, "--controller", controller, "--summary", str(fs_), "--status-s", "0",
                          *(vs.child_args("fcu") if vs is not None else [])])
    for name in ("plant", "fcu"):
        (out / f"{name}.log").unlink(missing_ok=True)
    t0 = time.perf_counter()
    pair.start()
    if started is not None:
        started()
    try:
        code = pair.wait_plant(timeout=max(120.0, 30 * duration_s))
    except KeyboardInterrupt:
        with shielded(f"gcs case {case}"):
            pair.stop(grace=CTRL_C_GRACE_S)      # Ctrl-C reached the children too: let them finish their files
        raise
    except Exception:
        pair.stop()
        raise UserError(f"case {case} {controller}: the plant did not finish") from None
    codes = pair.stop()
    wall = time.perf_counter() - t0
    for name in ("plant", "fcu"):
        log = out / f"{name}.log"
        if log.exists():
            log.rename(out / f"{stem}_{name}.log")
    if code != 0 or not traj.exists():
        raise UserError(f"case {case} {controller}: plant exited with code {code}; see {out}/{stem}_plant.log")
    p, f = json.loads(ps.read_text()), json.loads(fs_.read_text())
    name = fsc.name
    with compiling.announce("gcs case"):           # scoring's kernels, in this process
        m = score(traj, fsc, controller)
    crit = fsc.scenario.criteria.for_controller(controller)
    counts = {"fallback_steps": int(f.get("nn_fallbacks", 0))}      # switch-offs: any is a fallback
    fails = scoring.failures(crit, {**m, "counts": counts})
    return {"case": int(name) if name.isdigit() else name, "controller": controller, **m, "holds": not m["lost"],
            "pass": None if crit.empty else not fails, "failures": fails,
            "gamma": fsc.gamma(controller), "file": grun.describe(fsc.scenario),
            "thesis_rms_deg": fsc.thesis_rms_deg.get(controller), "trace": str(traj), "wall_s": wall,
            "transport": {"kind": "udp mavlink2 lockstep", "speed": speed, "plant_port": ports.hil,
                          "plant_pid": pair.procs["plant"].pid, "fcu_pid": pair.procs["fcu"].pid,
                          "exit_codes": codes},
            "plant": {k: p[k] for k in ("steps", "resends", "stale", "rejected", "stalls", "sat_rotor",
                                        "sat_joint", "vel_saturated", "steps_per_s")},
            "fcu": {k: f[k] for k in ("steps", "repeats", "stale", "rejected", "resets", "stalls")},
            "rate_events": f.get("rate_events", [])}


def _run(args: argparse.Namespace) -> int:
    f, s = grun.open_scenario(args.file, args.sample)
    case = args.file if args.file in sf.shipped_names() else str(Path(args.file).resolve())
    sc = fscen.of(s)
    label = s.name if args.sample is None else f"{s.name} sample {args.sample}"
    ports = ensure_free(args, f"gcs case {args.file}")
    stem = grun.stem(s)
    duration = args.duration if args.duration is not None else sc.duration_s
    if not math.isfinite(duration):
        raise UserError(f"{f.source}: duration: \"inf\" has no end to fly to; give --duration SECONDS (or fly it "
                        "with `gcs sitl --scenario`)")
    keep = args.keep_logs or args.out is not None
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix=f"quadarm-{stem}-"))
    out.mkdir(parents=True, exist_ok=True)
    failed = True                             # a failure keeps the files (and says where); Ctrl-C does not
    try:
        runs = _fly_all(args, sc, case, label, ports, stem, duration, out, keep)
        failed = False
    except KeyboardInterrupt:
        failed = False
        raise
    finally:
        if not keep and failed and any(out.iterdir()):
            print(f"gcs case: its logs are in {out}", file=sys.stderr, flush=True)
        elif not keep:
            shutil.rmtree(out, ignore_errors=True)
        elif args.out is None:
            print(f"gcs case: logs kept in {out}", flush=True)
    doc = {"file": grun.describe(s), "runs": runs, "duration_s": duration,
           "frame": "thesis (world z up, body z up); angles in degrees",
           "transport": "processes over UDP MAVLink 2 (lockstep)"}
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1))
        print(f"JSON: {args.json}")
    return 0


def _fly_all(args: argparse.Namespace, sc: fscen.FlightScenario, case: str, label: str, ports: Ports, stem: str,
             duration: float, out: Path, keep: bool) -> list[dict[str, Any]]:
    """Each controller's flight, its line printed; the rows (`fly`)."""
    runs = []
    from gcs import viewer
    vs = viewer.start(args)
    base_id = vs.recording_id
    if vs.web_url:
        print(f"web viewer at {vs.web_url}")
    controllers = [args.controller] if args.controller else list(sc.controllers)
    if args.controller:
        try:
            sc.params(args.controller)                  # refuses a controller the fcu does not have
        except ValueError as exc:
            raise UserError(str(exc)) from None
    for c in controllers:
        if len(controllers) > 1:
            vs.recording_id = f"{base_id}-{c}"      # one recording per run, all in the one --rrd file
        rec = vs.recorder("gcs")                    # the blueprint
        up: list[bool] = []
        try:
            r = fly(case, c, ports, args.instance, args.speed, out, duration, vs, args.sample, stem,
                    started=functools.partial(up.append, True))
        finally:
            with shielded(f"gcs case {args.file}"):
                if rec is not None:
                    rec.close()
                if up:
                    vs.merge_parts()
                else:                                # no flight: no recording of it
                    vs.discard_parts()
                    vs.stop_servers()
        th = r["thesis_rms_deg"]
        verdict = "holds" if r["holds"] else f"LOST ({r['lost_why']})"
        where = f"trajectory {r['trace']}" if keep else "--out DIR keeps its trajectory"
        print(f"case {label} {c:<8s}: RMS {r['rms_deg']:.4f} deg (thesis {th if th is not None else '-'}), "
              f"{verdict}, {r['plant']['steps']} steps over UDP, resends {r['plant']['resends']}, "
              f"{r['plant']['steps_per_s']:.0f} steps/s; {where}")
        for e in r["rate_events"]:                  # the fcu fell behind the asked --speed (and came back)
            print(f"  t={e['t_s']:.1f} s: {e['text']}")
        runs.append(r)
    vs.stop_servers()
    if vs.rrd is not None:
        print(f"recording: {vs.rrd}  (recording id{'s' if len(runs) > 1 else ''} "
              f"{', '.join(base_id + ('-' + r['controller'] if len(runs) > 1 else '') for r in runs)})")
    return runs


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs case`."""
    p = sub.add_parser("case", help=about("case"),
                       description="Fly a scenario file or one of the thesis' cases with each of its controllers over "
                                   "the wire (plant and fcu processes in lockstep over UDP MAVLink 2), and print the "
                                   "attitude RMS beside the thesis' Tables 4.7/4.8, held or lost, the step counts "
                                   "and the trajectory files. The same flight as `gcs run FILE`, bit for bit.")
    grun.add_scenario_args(p, "(the case: 1..7 or payload)")
    p.add_argument("--controller", choices=fscen.CONTROLLERS, default=None,
                   help="fly this controller only (default: each of the scenario's; any controller flies any scenario)")
    p.add_argument("--speed", type=argtypes.speed_text, default="max", help="plant speed: max (default), 1 or N")
    p.add_argument("--json", default=None, help="write the results as JSON (gcs reproduce's shape + transport)")
    p.add_argument("--out", default=None,
                   help="directory for trajectories, summaries and logs, kept (default: a temporary folder, deleted "
                        "after a good run, kept and named after a failed one)")
    p.add_argument("--keep-logs", action="store_true", help="keep the temporary folder (its path is printed)")
    p.add_argument("--duration", type=argtypes.positive_seconds, default=None,
                   help="simulated seconds per run (default: the scenario's own, 20 s for the thesis' cases, 30 s "
                   "for demo)")
    add_pair_flags(p)
    from gcs import viewer
    viewer.add_flags(p)
    p.set_defaults(func=_run)
