"""`gcs sweep`: a Monte Carlo sweep of a scenario file's samples on Dask distributed, each sample flown by every
controller (paired), scores kept as Parquet rows, and a report of who wins where."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcs.cli import UserError, about
from plant.runtime import args as argtypes

#: Work per Dask task, wall s: Dask adds ~1 ms per task, so a task carries several flights.
TASK_S = 1.0
#: Flights per second of one core, to size the first tasks before any is timed (the compiled flight: ~120x real time).
EST_RT_FACTOR = 100.0
BOOTSTRAP_REPS = 2000
WORST_SHOWN = 5
PARTS = "parts"                  # the directory of finished batches (one Parquet file each): what --resume reads


# --- the work of one task (runs in a Dask worker: imports the flight code there) -------------------------------


def fly_batch(text: str, source: str, samples: Sequence[int], controllers: Sequence[str]) -> list[dict[str, Any]]:
    """Score rows of samples x controllers of a scenario file's text: one flat row per flight (no traces).

    Every controller flies the same resolved sample (one vehicle, command timeline and Delta, laid out once)."""
    from fcu import scenarios as fscen
    from gcs import run as grun
    from gcs import sim
    from plant import scenario_file as sf
    from plant import scenarios as pscen

    f = sf.loads(text, source=source)
    fscen.check(f)
    rows = []
    for k in samples:
        s = f.sample(k)
        fs, ps = fscen.of(s), pscen.of(s)
        model = ps.model()
        drawn = {f"drawn.{key}": _cell(v) for key, v in s.sampled.items()}
        for i, c in enumerate(controllers):
            r = sim.run(fs, c, plant_scenario=ps, model=model)
            m = grun.row(r, fs)
            rows.append({"sample": k, "controller": c, "controller_index": i, "rms_deg": float(m["rms_deg"]),
                         "max_err_deg": float(m["max_err_norm_deg"]), "held": bool(m["holds"]),
                         "lost_reason": m.get("lost_why") or "", "pass": m["pass"],
                         "fallback_steps": int(r.counts.get("fallback_steps", 0)),
                         "sat_rotor_steps": int(r.counts.get("sat_rotor", 0)),
                         "content_hash": f.content_hash, "seed": s.seed, "version": r.version, "source": source,
                         **drawn})
    return rows


def _cell(v: Any) -> Any:
    """A drawn value as one Parquet cell: numbers as float, anything else as its text."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, (int, float)):
        return float(v)
    return str(v)


# --- the sweep ---------------------------------------------------------------------------------------------------


@dataclass
class Plan:
    """What to fly: a scenario file's text, its samples (those not yet done) and controllers, in batches."""

    text: str
    source: str
    name: str
    content_hash: str
    samples: list[int]
    controllers: list[str]
    per_task: int

    def batches(self) -> list[list[int]]:
        return [self.samples[i:i + self.per_task] for i in range(0, len(self.samples), self.per_task)]


def per_task(duration_s: float, n_controllers: int) -> int:
    """Samples per task so that a task is ~TASK_S of work."""
    flight_s = max(duration_s, 0.1) / EST_RT_FACTOR
    return max(1, int(round(TASK_S / (flight_s * max(n_controllers, 1)))))


def _client(args: argparse.Namespace) -> Any:
    """A Dask client: on the cluster at --scheduler, or on a local cluster (one worker process per core, 127.0.0.1,
    free ports, no dashboard)."""
    import logging

    from distributed import Client, LocalCluster

    if args.scheduler:
        try:
            return Client(args.scheduler, timeout=args.connect_timeout)
        except (OSError, TimeoutError) as exc:
            raise UserError(f"no Dask scheduler answers at {args.scheduler} within {args.connect_timeout:g} s "
                            f"({exc}); start one with `dask scheduler` and workers with `dask worker ADDRESS`, "
                            "or leave --scheduler out for a local cluster") from None
    workers = args.workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           scheduler_port=0, dashboard_address=None, silence_logs=logging.ERROR,
                           worker_dashboard_address=None)
    return Client(cluster)


def _progress(done: int, total: int, t0: float, final: bool = False) -> None:
    """One progress line on stderr: in place on a terminal, else every call (the caller paces it)."""
    el = time.monotonic() - t0
    rate = done / el if el > 0 else 0.0
    eta = (total - done) / rate if rate > 0 else math.inf
    eta_s = "" if final else (f", ETA {eta:.0f} s" if math.isfinite(eta) else ", ETA -")
    line = f"gcs sweep: {done}/{total} flights, {el:.0f} s, {rate:.1f} flights/s{eta_s}"
    if sys.stderr.isatty():
        print("\r" + line + ("\n" if final else ""), end="", file=sys.stderr, flush=True)
    else:
        print(line, file=sys.stderr, flush=True)


def sweep(plan: Plan, out: Path, submit: Callable[..., Any], as_completed: Callable[..., Any],
          total: int) -> int:
    """Fly the plan's batches, writing each finished batch to out/parts as it comes; returns the flights done.

    submit(fn, *args) -> future and as_completed(futures) are the Dask client's (any executor's with the same
    shape). Ctrl-C stops after the batches already finished are written (the rest is cancelled).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = out / PARTS
    parts.mkdir(parents=True, exist_ok=True)
    futures = [submit(fly_batch, plan.text, plan.source, b, plan.controllers) for b in plan.batches()]
    done = total - len(plan.samples) * len(plan.controllers)
    t0, last = time.monotonic(), 0.0
    grand = total
    from plant.runtime import compiling
    first_wait = contextlib.ExitStack()             # until the first batch: said with the time (the workers start,
    first_wait.enter_context(compiling.waiting(     # load their kernels, or compile them on a first run)
        "gcs sweep", "waiting for the first flights (the workers load their kernels, or compile them: minutes on a "
        "first run)", every_s=15.0))
    try:
        for fut in as_completed(futures):
            first_wait.close()
            rows = fut.result()
            first = rows[0]["sample"] if rows else 0
            tmp = parts / f".batch-{first:07d}.parquet"
            pq.write_table(pa.Table.from_pylist(rows), tmp)
            tmp.replace(parts / f"batch-{first:07d}.parquet")          # whole or absent, never half-written
            done += len(rows)
            if time.monotonic() - last > (0.2 if sys.stderr.isatty() else 5.0):
                _progress(done, grand, t0)
                last = time.monotonic()
    except KeyboardInterrupt:
        for f in futures:
            f.cancel()
        raise
    finally:
        first_wait.close()
    _progress(done, grand, t0, final=True)
    return done


def read_rows(out: Path) -> list[dict[str, Any]]:
    """Every finished flight's row under out/parts (sorted by sample, then controller order as flown)."""
    import pyarrow.parquet as pq

    rows: list[dict[str, Any]] = []
    for f in sorted((out / PARTS).glob("batch-*.parquet")):
        rows.extend(pq.read_table(f).to_pylist())
    rows.sort(key=lambda r: (r["sample"], r["controller_index"]))
    return rows


# --- the report ----------------------------------------------------------------------------------------------------


def _pct(values: list[float], q: float) -> float:
    import numpy as np

    return float(np.percentile(values, q)) if values else math.nan


def paired_wins(rows: list[dict[str, Any]], a: str, b: str, reps: int = BOOTSTRAP_REPS, seed: int = 0
                ) -> tuple[float, float, float, int]:
    """The share of samples where controller a scores better than b (lower RMS; a lost flight is worse than any
    held one; a tie counts half) and its 95 % percentile-bootstrap interval over samples: (rate, lo, hi, pairs)."""
    import numpy as np

    by: dict[int, dict[str, dict[str, Any]]] = {}
    for r in rows:
        by.setdefault(r["sample"], {})[r["controller"]] = r
    w = []
    for pair in by.values():
        if a in pair and b in pair:
            ka, kb = _rank_key(pair[a]), _rank_key(pair[b])
            w.append(1.0 if ka < kb else 0.0 if ka > kb else 0.5)
    if not w:
        return math.nan, math.nan, math.nan, 0
    x = np.array(w)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, (reps, x.size))].mean(axis=1)
    return float(x.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5)), int(x.size)


def _rank_key(r: dict[str, Any]) -> tuple[int, float]:
    rms = r["rms_deg"]
    return (0 if r["held"] else 1, rms if rms is not None and math.isfinite(rms) else math.inf)


def report(rows: list[dict[str, Any]], plan: Plan, file_arg: str, out: Path, wall_s: float | None) -> dict:
    """The sweep's report: JSON-able dict, also written as out/report.json and out/report.md, with figures."""
    controllers = plan.controllers
    per: dict[str, dict[str, Any]] = {}
    for c in controllers:
        rs = [r for r in rows if r["controller"] == c]
        held = [r["rms_deg"] for r in rs if r["held"]]
        worst = sorted(rs, key=_rank_key, reverse=True)[:WORST_SHOWN]
        per[c] = {"flights": len(rs), "held": len(held), "lost": len(rs) - len(held),
                  "median_rms_deg": _pct(held, 50), "p95_rms_deg": _pct(held, 95),
                  "max_rms_deg": max(held) if held else math.nan,
                  "fallback_flights": sum(1 for r in rs if r.get("fallback_steps", 0) > 0),
                  "lost_samples": [r["sample"] for r in rs if not r["held"]][:50],
                  "worst": [{"sample": r["sample"], "rms_deg": r["rms_deg"], "held": r["held"],
                             "why": r.get("lost_reason") or "",
                             "refly": f"gcs run {file_arg} --sample {r['sample']} --controller {c}"} for r in worst]}
    wins = []
    for i, a in enumerate(controllers):
        for b in controllers[i + 1:]:
            rate, lo, hi, n = paired_wins(rows, a, b)
            wins.append({"a": a, "b": b, "a_better": rate, "ci95": [lo, hi], "pairs": n})
    holds_lost = []
    if len(controllers) > 1:
        by: dict[int, dict[str, dict[str, Any]]] = {}
        for r in rows:
            by.setdefault(r["sample"], {})[r["controller"]] = r
        for c in controllers:
            others = [o for o in controllers if o != c]
            holds_lost.append({"controller": c, "lost_where_another_held": sum(
                1 for p in by.values() if c in p and not p[c]["held"] and any(o in p and p[o]["held"]
                                                                               for o in others))})
    samples = sorted({r["sample"] for r in rows})
    rep = {"scenario": plan.name, "file": plan.source, "content_hash": plan.content_hash, "samples": len(samples),
           "controllers": controllers, "flights": len(rows), "wall_s": wall_s, "per_controller": per,
           "paired": wins, "lost_where_another_held": holds_lost,
           "version": rows[0].get("version", "") if rows else ""}
    (out / "report.json").write_text(json.dumps(rep, indent=1, default=_json_default) + "\n")
    (out / "report.md").write_text(markdown(rep))
    _figures(rows, controllers, out)
    return rep


def _json_default(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else str(v)


def _f(v: float | None, d: int = 3) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:.{d}f}"


def markdown(rep: dict) -> str:
    """The report as Markdown: per-controller scores, paired win rates, the worst samples and how to re-fly them."""
    L = [f"# Sweep of `{rep['scenario']}`: {rep['samples']} samples x {len(rep['controllers'])} controllers", "",
         f"File `{rep['file']}` (sha256 {rep['content_hash'][:16]}…), {rep['flights']} flights"
         + (f", {rep['wall_s']:.0f} s wall" if rep.get("wall_s") else "") + ". RMS of ‖ϕ − ϕc‖ in degrees over "
         "the held flights; a flight is lost by `gcs.scoring.lost`.", "",
         "| controller | flights | held | lost | median | p95 | max | NN fallback flights |",
         "|---|---|---|---|---|---|---|---|"]
    for c, p in rep["per_controller"].items():
        L.append(f"| {c} | {p['flights']} | {p['held']} | {p['lost']} | {_f(p['median_rms_deg'])} | "
                 f"{_f(p['p95_rms_deg'])} | {_f(p['max_rms_deg'])} | {p['fallback_flights']} |")
    if rep["paired"]:
        L += ["", "| paired | a better than b (95 % bootstrap) | pairs |", "|---|---|---|"]
        for w in rep["paired"]:
            L.append(f"| {w['a']} vs {w['b']} | {_f(100 * w['a_better'], 1)} % "
                     f"[{_f(100 * w['ci95'][0], 1)}, {_f(100 * w['ci95'][1], 1)}] | {w['pairs']} |")
        for h in rep["lost_where_another_held"]:
            L.append(f"\n{h['controller']} lost {h['lost_where_another_held']} flights that another controller held.")
    for c, p in rep["per_controller"].items():
        L += ["", f"Worst samples of {c}:", ""]
        L += [f"- sample {w['sample']}: {_f(w['rms_deg'])}°{'' if w['held'] else ' LOST: ' + w['why']} — "
              f"`{w['refly']}`" for w in p["worst"]]
    return "\n".join(L) + "\n"


def _figures(rows: list[dict[str, Any]], controllers: list[str], out: Path) -> None:
    """rms.png (the RMS distribution per controller, held flights) and paired.png (first two controllers)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for c in controllers:
        v = np.sort([r["rms_deg"] for r in rows if r["controller"] == c and r["held"]])
        if v.size:
            ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=f"{c} (n={v.size})")
    ax.set_xscale("log")
    ax.set_xlabel("RMS of ‖ϕ − ϕc‖, deg (held flights)")
    ax.set_ylabel("fraction of flights ≤")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "rms.png", dpi=120)
    plt.close(fig)
    if len(controllers) >= 2:
        a, b = controllers[0], controllers[1]
        by: dict[int, dict[str, float]] = {}
        for r in rows:
            by.setdefault(r["sample"], {})[r["controller"]] = r["rms_deg"] if r["held"] else math.nan
        pts = np.array([(p[a], p[b]) for p in by.values() if a in p and b in p], dtype=float)
        fig, ax = plt.subplots(figsize=(4.8, 4.8))
        if pts.size:
            ok = np.all(np.isfinite(pts), axis=1)
            ax.scatter(pts[ok, 0], pts[ok, 1], s=6, alpha=0.6)
            lim = [max(np.nanmin(pts[ok]) * 0.8, 1e-3), np.nanmax(pts[ok]) * 1.2] if ok.any() else [0.1, 10]
            ax.plot(lim, lim, "k--", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel(f"{a}: RMS, deg")
        ax.set_ylabel(f"{b}: RMS, deg")
        ax.set_title("paired samples (below the line: the second wins)", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / "paired.png", dpi=120)
        plt.close(fig)


# --- the command -----------------------------------------------------------------------------------------------


def _plan(args: argparse.Namespace, out: Path) -> tuple[Plan, int]:
    from fcu import scenarios as fscen
    from plant import scenario_file as sfile
    try:
        path = sfile.resolve(args.file)
        text = Path(path).read_text()
        sf = sfile.loads(text, source=str(path))
        fscen.check(sf)
    except (OSError, ValueError) as exc:
        raise UserError(str(exc)) from None
    nominal = sf.nominal()
    controllers = [c.strip() for c in args.controllers.split(",")] if args.controllers else list(nominal.controllers)
    bad = [c for c in controllers if c not in fscen.CONTROLLERS]
    if bad or not controllers or len(set(controllers)) != len(controllers):
        raise UserError(f"--controllers: a comma-separated list of distinct names from "
                        f"{', '.join(fscen.CONTROLLERS)}, got {args.controllers!r}")
    done_samples: set[int] = set()
    if (out / PARTS).exists() and any((out / PARTS).glob("batch-*.parquet")):
        if not args.resume:
            raise UserError(f"{out} holds an earlier sweep's results: continue it with --resume, or give another "
                            "--out")
        old = read_rows(out)
        if old and (old[0].get("content_hash") != sf.content_hash
                    or sorted({r["controller"] for r in old}) != sorted(controllers)):
            raise UserError(f"--resume: {out} is a sweep of another file or other controllers (its rows say "
                            f"{old[0].get('source')!r}, {sorted({r['controller'] for r in old})})")
        done_samples = {r["sample"] for r in old}
    todo = [k for k in range(args.samples) if k not in done_samples]
    if not math.isfinite(float(nominal.duration)):
        raise UserError(f"{path}: duration: a sweep flies to the file's end; \"inf\" has none")
    n = per_task(float(nominal.duration), len(controllers))
    plan = Plan(text, str(path), sf.name, sf.content_hash, todo, controllers, n)
    return plan, args.samples * len(controllers)


def _run(args: argparse.Namespace) -> int:
    out = Path(args.out or f"sweep-{Path(args.file).stem}")
    plan, total = _plan(args, out)
    where = args.scheduler or f"a local Dask cluster of {args.workers or os.cpu_count()} worker processes"
    print(f"gcs sweep: {plan.name}: {args.samples} samples x {', '.join(plan.controllers)} = {total} flights "
          f"({total - len(plan.samples) * len(plan.controllers)} done already) on {where}, "
          f"{plan.per_task} samples per task; results in {out}/", flush=True)
    t0 = time.monotonic()
    if plan.samples:
        client = _client(args)
        from distributed import as_completed
        old = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
        try:
            sweep(plan, out, lambda fn, *a: client.submit(fn, *a, pure=False), as_completed, total)
        except KeyboardInterrupt:
            kept = len(read_rows(out))
            print(f"\ngcs sweep: interrupted; {kept} flights kept in {out}/{PARTS} — continue with the same "
                  "command and --resume", file=sys.stderr)
            return 130
        finally:
            signal.signal(signal.SIGTERM, old)
            try:
                cluster = getattr(client, "cluster", None)
                client.close()
                if cluster is not None and not args.scheduler:
                    cluster.close()
            except Exception:                   # noqa: BLE001 - shutting down: nothing left to save
                pass
    rows = read_rows(out)
    _write_table(rows, out)
    rep = report(rows, plan, args.file, out, time.monotonic() - t0)
    print(markdown(rep))
    print(f"gcs sweep: {out}/flights.parquet ({len(rows)} rows), report.md, report.json, rms.png"
          + (", paired.png" if len(plan.controllers) > 1 else ""))
    return 0


def _write_table(rows: list[dict[str, Any]], out: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.Table.from_pylist(rows), out / "flights.parquet")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs sweep`."""
    p = sub.add_parser("sweep", help=about("sweep"),
                       description="Fly samples 0..N-1 of a scenario file (its distributions drawn from the file's "
                                   "seed and the sample index) with every controller, in-process, on Dask "
                                   "distributed: a local cluster by default, an existing one with --scheduler. "
                                   "Writes one Parquet row per flight, a Markdown/JSON report and figures.")
    p.add_argument("file", help="a scenario file (.toml) or the name of a shipped one (e.g. payload)")
    p.add_argument("--samples", type=argtypes.positive_int, required=True, help="how many samples (0..N-1)")
    p.add_argument("--controllers", default=None,
                   help="comma-separated controllers to fly each sample with (default: the file's)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=argtypes.positive_int, default=None,
                   help="local cluster: worker processes (default: one per core)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask cluster's scheduler, e.g. tcp://10.0.0.5:8786 (`dask scheduler` there, "
                        "`dask worker ADDRESS` on each machine, quadarm installed on each)")
    p.add_argument("--connect-timeout", type=argtypes.positive_seconds, default=10.0,
                   help="how long to wait for --scheduler (s, default 10)")
    p.add_argument("--out", default=None, help="output directory (default ./sweep-NAME)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    p.set_defaults(func=_run)
