"""`gcs reproduce`: the thesis' seven cases and the payload case on the fast in-process path, beside Tables 4.7/4.8.

Flies cases 1-3 with the baseline and cases 4-7 and "payload" with both controllers (13 runs by default) over a
process pool, prints the table (thesis, ours, difference), and writes into --out: `results.json`, `table.md`,
`traces/case<N>_<controller>.npz` (per-step traces, see `gcs.sim.RunResult.save`) and
`figures/case<N>_euler.png`, `figures/case<N>_joints.png` (like the thesis' Figs. 4.1-4.12). Every file records
the version, the seed and the parameter values it ran with, and the scenario file each case is (its content
hash; `results.json`'s "files"). Angles are in the thesis' frame.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import TYPE_CHECKING

from fcu import params as fparams
from fcu import scenarios as fscen
from gcs import report, sim
from gcs.cli import UserError, about
from gcs.figures import case_figures
from plant.runtime import args as argtypes
from plant.runtime import compiling

if TYPE_CHECKING:
    from gcs.viewer import ViewerSession

BAR_WIDTH = 30


def parse_cases(spec: str) -> list[str]:
    """'1-7,payload' -> ['1', ..., '7', 'payload'] in the given order, without repeats; UserError if unknown.

    An item is a shipped scenario's name (any of `fcu.scenarios.NAMES`, dashes and all: stress-payload0) or a range
    of numbered cases LO-HI.
    """
    import re

    from plant.suggest import did_you_mean
    known = list(fscen.NAMES)
    out: list[str] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        rng = re.fullmatch(r"(\d+)\s*-\s*(\d+)", part)
        if part in known:
            names = [part]
        elif rng:
            lo, hi = int(rng[1]), int(rng[2])
            if lo > hi:
                raise UserError(f"--cases: the range {part} runs backwards; did you mean {hi}-{lo}?")
            names = [str(i) for i in range(lo, hi + 1)]
            missing = [n for n in names if n not in known]
            if missing:
                numbered = sorted(int(n) for n in known if n.isdigit())
                raise UserError(f"--cases: the range {part} includes case {missing[0]}, which does not exist "
                                f"(the numbered cases are {numbered[0]}-{numbered[-1]})")
        else:
            hint = did_you_mean(part, known, n=3)
            raise UserError(f"--cases: unknown case {part!r}" + (f" ({hint})" if hint else "")
                            + f"; the cases: {', '.join(known)}, and ranges like 1-7")
        for nm in names:
            if nm not in out:
                out.append(nm)
    if not out:
        raise UserError(f"--cases: no case in {spec!r}; give names or ranges, e.g. 1-7,payload")
    return out


def parse_params(items: list[str]) -> dict[str, float]:
    """['SMC_EPS=0.2', ...] -> {'SMC_EPS': 0.2}, each checked against the parameter table (UserError)."""
    out: dict[str, float] = {}
    for it in items:
        name, sep, value = it.partition("=")
        if not sep:
            raise UserError(f"--param: expected NAME=VALUE, got {it!r}")
        try:
            out[name.strip()] = fparams.validate(name.strip(), value)
        except ValueError as exc:
            raise UserError(f"--param: {exc}") from None
    return out


def _json_case(case: str) -> int | str:
    return int(case) if case.isdigit() else case


def _fly(case: str, controller: str, duration_s: float | None, params: dict[str, float], out: str) -> dict:
    """Worker: one run; saves its traces; returns its summary row (metrics, seed, params, trace path)."""
    t0 = time.perf_counter()
    r = sim.run(case, controller, duration_s, params)
    path = Path(out) / "traces" / f"case{case}_{controller}.npz"
    r.save(path)
    m = r.metrics()
    return {"case": _json_case(case), "controller": controller, "duration_s": r.time_us.size * sim.DT_US * 1e-6,
            **m, "gamma": r.gamma, "seed": r.seed,
            "counts": r.counts, "thesis_rms_deg": fscen.get(case).thesis_rms_deg.get(controller),
            "trace": str(path), "wall_s": time.perf_counter() - t0, "params": r.params, "version": r.version}


def _file_record(case: str) -> dict:
    """Which shipped scenario file a case is: name, content hash, sample (None), seed, format, source."""
    s = fscen.get(case).scenario
    return {**s.meta(), "source": s.source}


def run_recording_path(rrd: Path, name: str) -> Path:
    """Where run `name` (e.g. case5-adaptive) is recorded: `--rrd DIR` -> DIR/name.rrd, `--rrd X.rrd` -> X-name.rrd."""
    if rrd.suffix == ".rrd":
        return rrd.with_name(f"{rrd.stem}-{name}.rrd")
    return rrd / f"{name}.rrd"


def record_runs(vs: ViewerSession, runs: list[dict]) -> list[Path]:
    """Log each run's saved traces into rerun (its own recording id; a file each with --rrd); the files."""
    from gcs import record, viewer
    from plant.runtime import recording as rrlog

    files: list[Path] = []
    for r in runs:
        name = f"case{r['case']}-{r['controller']}"
        path = None
        if vs.rrd is not None:
            path = run_recording_path(vs.rrd, name)
            path.parent.mkdir(parents=True, exist_ok=True)
            files.append(path)
        rec = rrlog.open_recorder(f"{vs.recording_id}-{name}", rrd=path, connect=vs.connect,
                                  blueprint=viewer.blueprint(), on_exit=False)
        if rec is None:
            continue
        try:
            record.log_trace_file(rec, r["trace"], str(r["case"]))
        finally:
            rec.close()
    return files


def _bar(done: int, total: int, t0: float, note: str) -> None:
    fill = min(BAR_WIDTH, int(round(BAR_WIDTH * done / total)))
    line = f"\rreproduce [{'#' * fill}{'-' * (BAR_WIDTH - fill)}] {done:2d}/{total} {time.perf_counter() - t0:5.1f} s"
    line += f"  {note}"
    if sys.stderr.isatty():
        print(f"{line:<100}", end="" if done < total else "\n", file=sys.stderr, flush=True)
    else:
        print(line.strip("\r"), file=sys.stderr, flush=True)


def reproduce(cases: list[str], duration_s: float | None, out: Path, params: dict[str, float], jobs: int,
              figures: bool = True, progress: bool = True, robust: bool = True) -> dict:
    """Fly the runs, write traces, figures, table and JSON; returns the JSON document.

    duration_s: simulated seconds per run; None: each scenario's own (`FlightScenario.duration_s`)."""
    t0 = time.perf_counter()
    (out / "traces").mkdir(parents=True, exist_ok=True)
    if figures:
        (out / "figures").mkdir(parents=True, exist_ok=True)
        import matplotlib
        matplotlib.use("Agg")
        with compiling.fonts("gcs reproduce"):
            import matplotlib.pyplot  # noqa: F401 - imported once here, inherited by forked workers
    plan = [(c, ctl) for c in cases for ctl in fscen.get(c).controllers]
    rplan = [(c, "robust") for c in cases if "robust" not in fscen.get(c).controllers] if robust else []
    with compiling.announce("gcs reproduce"):      # warm (the workers inherit it): said if it compiles
        sim.run(cases[0], "adaptive" if "adaptive" in fscen.get(cases[0]).controllers else "baseline", 0.01)
    total = len(plan) + len(rplan) + (len(cases) if figures else 0)
    results: dict[tuple[str, str], dict] = {}
    fig_paths: list[str] = []
    drawn: set[str] = set()                             # the cases whose figures are submitted
    done = 0
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        pending: dict[Future, tuple[str, str]] = {
            pool.submit(_fly, c, ctl, duration_s, params, str(out)): (c, ctl) for c, ctl in plan + rplan}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                kind, ctl = pending.pop(fut)
                done += 1
                if ctl == "figures":
                    fig_paths += fut.result()
                    note = f"figures case {kind}"
                else:
                    res = fut.result()
                    results[(kind, ctl)] = res
                    note = f"case {kind} {ctl}: {res['rms_deg']:.4f} deg"
                    if figures and kind not in drawn and all((kind, c) in results
                                                             for c in fscen.get(kind).controllers):
                        drawn.add(kind)                 # once a case, not again when its robust run ends
                        traces = {c: results[(kind, c)]["trace"] for c in fscen.get(kind).controllers}
                        pending[pool.submit(case_figures, kind, traces, str(out))] = (kind, "figures")
                if progress:
                    _bar(done, total, t0, note)
    runs = [results[k] for k in plan]
    rruns = [results[k] for k in rplan]
    base = fparams.defaults()
    doc = {
        "runs": [{k: v for k, v in r.items() if k not in ("params", "version", "wall_s")} |
                 {"params": {k: v for k, v in r["params"].items() if v != base.get(k)}} for r in runs],
        "wall_s": time.perf_counter() - t0,
        "version": sim.version(),
        "duration_s": duration_s,
        "frame": "thesis (world z up, body z up); angles in degrees",
        "params_default": base,
        "params_user": params,
        "figures": sorted(fig_paths),
        "findings": report.check_findings(runs),
        "files": {c: _file_record(c) for c in cases},
        "robust_runs": [{k: v for k, v in r.items() if k not in ("params", "version", "wall_s")} for r in rruns],
    }
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    (out / "table.md").write_text(report.markdown(runs, duration_s, report.check_findings(runs), base, params,
                                                  rruns or None))
    return doc


def _run(args: argparse.Namespace) -> int:
    cases = parse_cases(args.cases)
    params = parse_params(args.param or [])
    if args.jobs < 1:
        raise UserError(f"--jobs must be at least 1, got {args.jobs}")
    out = Path(args.out)
    from gcs import viewer
    vs = viewer.start(args)
    if vs.web_url:
        print(f"web viewer at {vs.web_url}")
    try:
        doc = reproduce(cases, args.duration, out, params, args.jobs, figures=not args.no_figures,
                        progress=not args.quiet, robust=not args.no_robust)
        rrds = record_runs(vs, doc["runs"]) if vs.enabled else []
    except OSError as exc:
        raise UserError(f"cannot write to {out}: {exc}") from None
    finally:
        vs.stop_servers()
    if args.json:
        try:
            Path(args.json).write_text(json.dumps(doc, indent=1))
        except OSError as exc:
            raise UserError(f"--json: cannot write {args.json}: {exc}") from None
    runs = [dict(r, thesis_rms_deg=fscen.get(str(r["case"])).thesis_rms_deg.get(r["controller"]))
            for r in doc["runs"]]
    print(f"quadarm {doc['version']}: RMS Euler error (deg, thesis frame) beside thesis Tables 4.7/4.8 "
          f"({_durations(runs)}, seed {sorted({int(r['seed']) for r in doc['runs']})})")
    print(report.format_table(runs, robust=doc["robust_runs"] or None))
    for n in doc["findings"]:
        print(f"  {n}")
    print(f"wrote {out}/results.json, table.md, traces/, figures/  ({doc['wall_s']:.1f} s wall)")
    if rrds:
        print(f"recordings: {len(rrds)} files, e.g. {rrds[0]}  (one per run; `rerun FILE` opens one)")
    return 0


def _durations(runs: list[dict]) -> str:
    """'20 s per run', or each case's when they differ ('20 s per run, demo 30 s')."""
    by_case = {str(r["case"]): r["duration_s"] for r in runs}
    common = max(set(by_case.values()), key=list(by_case.values()).count)
    odd = [f"{c} {d:g} s" for c, d in by_case.items() if d != common]
    return f"{common:g} s per run" + (f", {', '.join(odd)}" if odd else "")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs reproduce`."""
    p = sub.add_parser("reproduce", help=about("reproduce"),
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", default="1-7,payload", help="cases to fly, e.g. 1-7,payload (default) or 4,7")
    p.add_argument("--duration", type=argtypes.positive_seconds, default=None,
                   help="simulated seconds per run (default: each scenario's own: 20 s for the thesis' cases, "
                   "30 s for demo)")
    p.add_argument("--out", default="reproduce-out", help="output directory (default ./reproduce-out)")
    p.add_argument("--json", help="also write the results JSON to this file")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="override a controller parameter for every run (repeatable), e.g. SMC_EPS=0.2")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="worker processes (default: 2 or the CPU count if smaller)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-robust", action="store_true", help="skip the robust law's column (one more run per case)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    from gcs import viewer
    viewer.add_flags(p)
    for a in p._actions:
        if a.dest == "rrd":
            a.help = ("record every run: a directory (DIR/case<N>-<controller>.rrd) or X.rrd "
                      "(X-case<N>-<controller>.rrd), one recording per run")
    p.set_defaults(func=_run)
