"""`gcs run FILE`: fly a scenario file in-process with each of its controllers; summary, JSON, traces, figures.

FILE is a scenario file (plant/scenario_files/FORMAT.md) or a shipped scenario's name ("5", "payload", "demo",
...). `--sample K` flies draw K of its distributions (the same flight on any machine: `gcs case FILE --sample K`
flies it over the wire bit for bit), without it the nominal flight. Writes into --out: `results.json` (the scores
of every run, held or lost, the pass criteria, and what every output records: the file's content hash, the
sample index, the seed and the version), `traces/<stem>_<controller>.npz` (`gcs.sim.RunResult.save`) and
`figures/<stem>_euler.png`, `<stem>_joints.png`; `--rrd FILE` also records each run for rerun.

`fly(file, k, controller)` is the unit a sweep distributes: one flight of sample k, in-process, to its row.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fcu import params as fparams
from fcu import scenarios as fscen
from gcs import scoring, sim
from gcs.cli import UserError, about
from plant import scenario_file as sf
from plant import scenarios as pscen
from plant.runtime import args as argtypes
from plant.runtime import compiling

if TYPE_CHECKING:
    from gcs.viewer import ViewerSession


def open_scenario(arg: str | Path, sample: int | None) -> tuple[sf.ScenarioFile, sf.Scenario]:
    """A shipped name or a file, parsed and checked by both interpreters, and its flight `sample` (UserError: one
    line naming the file, the key path and what was expected)."""
    try:
        f = fscen.load_file(arg)
        s = f.sample(sample)
        pscen.of(s)                          # what the plant cannot fly is refused before anything flies
    except sf.ScenarioError as exc:
        raise UserError(str(exc)) from None
    return f, s


def stem(s: sf.Scenario) -> str:
    """The file-name stem of a flight's outputs: case<name> (today's names for the shipped ones), -s<k> for a sample."""
    return f"case{s.name}" + ("" if s.sample is None else f"-s{s.sample}")


def describe(s: sf.Scenario) -> dict[str, Any]:
    """What every output records about the flight: the file (name, source, content hash), sample, seed, version,
    and the value each distributed key took."""
    return {**s.meta(), "source": s.source, "version": sim.version(), "sampled": dict(s.sampled)}


def row(r: sim.RunResult, fs: fscen.FlightScenario) -> dict[str, Any]:
    """One run's JSON row: scores, held or lost, the pass criteria it misses, counts, seed, the parameters flown
    that differ from the defaults."""
    m = r.metrics()
    base = fparams.defaults()
    crit = fs.scenario.criteria.for_controller(r.controller)
    out = {"controller": r.controller, "duration_s": r.time_us.size * sim.DT_US * 1e-6, **m,
           "holds": not m["lost"], "gamma": r.gamma, "seed": r.seed, "counts": r.counts,
           "thesis_rms_deg": fs.thesis_rms_deg.get(r.controller),
           "params": {k: v for k, v in r.params.items() if v != base.get(k)}}
    fails = scoring.failures(crit, out)
    out["pass"] = None if crit.empty else not fails
    out["failures"] = fails
    return out


def fly(file: sf.ScenarioFile | str | Path, sample: int | None, controller: str,
        duration_s: float | None = None, params: dict[str, float] | None = None) -> dict[str, Any]:
    """Fly sample `sample` (None: nominal) of a scenario file with one controller in-process; its row, and the file's
    record (`describe`) under "file". The unit of work of a sweep: a pure function of (file, sample, controller),
    so a worker given the parsed file (picklable) or its path flies the same flight as `gcs run FILE --sample K`.
    """
    f = file if isinstance(file, sf.ScenarioFile) else fscen.load_file(file)
    s = f.sample(sample)
    fs = fscen.of(s)
    r = sim.run(s, controller, duration_s, params)
    return {**row(r, fs), "file": describe(s)}


def _result_line(r: dict[str, Any]) -> str:
    th = r["thesis_rms_deg"]
    verdict = "holds" if r["holds"] else f"LOST ({r['lost_why']})"
    crit = "" if r["pass"] is None else ("; pass" if r["pass"] else f"; FAIL: {'; '.join(r['failures'])}")
    fb = "; NN fell back to baseline" if r["counts"].get("fallback_steps") else ""
    return (f"  {r['controller']:<9s} RMS {r['rms_deg']:.4f} deg (thesis {'-' if th is None else f'{th:.4f}'}), "
            f"max |e| {r['max_err_norm_deg']:.2f} deg: {verdict}{fb}{crit}")


def _record(vs: ViewerSession, results: list[sim.RunResult], ps: pscen.PlantScenario, name: str) -> list[Path]:
    """Each run into rerun: --rrd FILE for one run, FILE-<controller>.rrd for several (`gcs reproduce`'s naming)."""
    from gcs import record, viewer
    from gcs.reproduce import run_recording_path
    from plant.runtime import recording as rrlog

    files: list[Path] = []
    for r in results:
        path = None
        if vs.rrd is not None:
            path = vs.rrd if len(results) == 1 and vs.rrd.suffix == ".rrd" else \
                run_recording_path(vs.rrd, f"{name}-{r.controller}")
            path.parent.mkdir(parents=True, exist_ok=True)
            files.append(path)
        rec = rrlog.open_recorder(f"{vs.recording_id}-{r.controller}", rrd=path, connect=vs.connect,
                                  blueprint=viewer.blueprint(), on_exit=False)
        if rec is None:
            continue
        try:
            record.log_run(rec, r, plant=ps)
        finally:
            rec.close()
    return files


def _run(args: argparse.Namespace) -> int:
    f, s = open_scenario(args.file, args.sample)
    fs, ps = fscen.of(s), pscen.of(s)
    controllers = fs.controllers
    if args.controller is not None:                # any controller flies any file (the file's are the default)
        controllers = (args.controller,)
    duration = args.duration if args.duration is not None else fs.duration_s
    if not math.isfinite(duration):
        raise UserError(f"{f.source}: duration: \"inf\" has no end to fly to; give --duration SECONDS (or fly it "
                        "with `gcs sitl --scenario`)")
    out = Path(args.out)
    from gcs import viewer
    vs = viewer.start(args)
    t0 = time.perf_counter()
    with compiling.announce("gcs run"):          # a cold kernel cache: says what compiles, and for how long
        results = [sim.run(s, c, duration) for c in controllers]
    rows, name = [], stem(s)
    try:
        (out / "traces").mkdir(parents=True, exist_ok=True)
        for r in results:
            rr = row(r, fs)
            rr["trace"] = str(r.save(out / "traces" / f"{name}_{r.controller}.npz"))
            rows.append(rr)
        figs: list[str] = []
        if not args.no_figures:
            import matplotlib
            matplotlib.use("Agg")
            with compiling.fonts("gcs run"):
                from gcs.figures import case_figures
            figs = case_figures(s.name, {r["controller"]: r["trace"] for r in rows}, str(out), fs, name)
        rrds = _record(vs, results, ps, name) if vs.enabled else []
        doc = {"file": describe(s), "description": s.description, "duration_s": duration, "runs": rows,
               "frame": "thesis (world z up, body z up); angles in degrees", "transport": "in-process",
               "figures": figs, "wall_s": time.perf_counter() - t0}
        (out / "results.json").write_text(json.dumps(doc, indent=1))
        if args.json:
            Path(args.json).write_text(json.dumps(doc, indent=1))
    except OSError as exc:
        raise UserError(f"cannot write the results: {exc}") from None
    finally:
        vs.stop_servers()
    print(summary_head(s, duration))
    for line in rows:
        print(_result_line(line))
    print(f"wrote {out}/results.json, traces/" + (", figures/" if figs else "") +
          f"  ({doc['wall_s']:.1f} s wall)")
    for p in rrds:
        print(f"recording: {p}  (`rerun {p}` opens it)")
    return 0


def summary_head(s: sf.Scenario, duration_s: float) -> str:
    """The summary's first lines: the flight (name, file, its hash, sample, seed) and what was drawn."""
    which = "nominal flight" if s.sample is None else f"sample {s.sample}"
    head = (f"quadarm {sim.version()}: scenario {s.name} ({s.source}, sha256 {s.content_hash[:12]}, {which}, seed "
            f"{s.seed}), {duration_s:g} s; RMS of ||phi - phi_c|| (deg, thesis frame)")
    if s.description:
        head += f"\n  {s.description}"
    if s.sampled:
        drawn = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in s.sampled.items())
        head += f"\n  {'nominal' if s.sample is None else 'drawn'}: {drawn}"
    return head


def add_scenario_args(p: argparse.ArgumentParser, what: str) -> None:
    """The FILE argument and --sample K of `gcs run` and `gcs case`."""
    p.add_argument("file", metavar="FILE", help=f"a scenario file (TOML, plant/scenario_files/FORMAT.md) or a shipped "
                   f"scenario's name: 1..7, payload, demo, stress-... {what}")
    p.add_argument("--sample", type=argtypes.sample, default=None, metavar="K",
                   help="fly draw K of the file's distributions (the same flight everywhere); default: the nominal")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs run`."""
    p = sub.add_parser("run", help=about("run"), description=__doc__.split("\n\n")[0])
    add_scenario_args(p, "")
    p.add_argument("--controller", type=str.lower, choices=fscen.CONTROLLERS, default=None,
                   help=f"fly this controller only, whichever the file lists ({', '.join(fscen.CONTROLLERS)}; "
                   "default: each of the file's)")
    p.add_argument("--duration", type=argtypes.positive_seconds, default=None,
                   help="simulated seconds (default: the file's duration)")
    p.add_argument("--out", default="run-out", help="output directory (default ./run-out)")
    p.add_argument("--json", default=None, help="also write the results JSON to this file")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    from gcs import viewer
    viewer.add_flags(p)
    for a in p._actions:
        if a.dest == "rrd":
            a.help = "record the run (one controller: FILE; several: FILE-<name>-<controller>.rrd each)"
    p.set_defaults(func=_run)
