"""The report of `gcs reproduce`: the table beside the thesis' Tables 4.7/4.8, its findings, table.md."""

from __future__ import annotations

import json

from gcs import sim


def table_rows(runs: list[dict], robust: list[dict] | None = None) -> list[dict]:
    """Rows of the side-by-side table: thesis, ours, difference; the adaptive/baseline ratio per case; and, after
    each case's thesis rows, a row of the robust law (controller "robust", no thesis figure) with its ratio to the
    baseline (`robust_ratio`)."""
    by = {(str(r["case"]), r["controller"]): r for r in runs}
    rob = {str(r["case"]): r for r in robust or []}
    last = {str(r["case"]): i for i, r in enumerate(runs)}
    rows = []
    for i, r in enumerate(runs):
        th = r["thesis_rms_deg"]
        row = _row(r, th)
        if r["controller"] == "adaptive" and (row["case"], "baseline") in by:
            b = by[(row["case"], "baseline")]
            row["ratio"] = r["rms_deg"] / b["rms_deg"]
            if th is not None and b["thesis_rms_deg"]:
                row["thesis_ratio"] = th / b["thesis_rms_deg"]
        rows.append(row)
        if robust is not None and last[row["case"]] == i and row["case"] in rob:
            rr = _row(rob[row["case"]], None)
            base = by.get((row["case"], "baseline"))
            rr["robust_ratio"] = None if base is None else rr["ours"] / base["rms_deg"]
            rows.append(rr)
    return rows


def _row(r: dict, thesis: float | None) -> dict:
    return {"case": str(r["case"]), "controller": r["controller"], "thesis": thesis, "ours": r["rms_deg"],
            "diff": None if thesis is None else r["rms_deg"] - thesis, "axis": r["rms_axis_deg"],
            "joint": r["joint_rms_deg"], "max": r["max_err_norm_deg"], "ratio": None, "thesis_ratio": None,
            "robust_ratio": None}


def format_table(runs: list[dict], markdown: bool = False, robust: list[dict] | None = None) -> str:
    """The table beside Tables 4.7 (cases 1-3) and 4.8 (cases 4-7), RMS of ||e|| in degrees; with robust runs, a
    row of the robust law after each case's rows and a column r/b: its ratio to the baseline."""
    def f(v: float | None, fmt: str = "{:.4f}") -> str:
        return "-" if v is None else fmt.format(v)

    extra = ["r/b"] if robust is not None else []
    head = ["case", "controller", "thesis", "ours", "diff", "a/b thesis", "a/b ours", *extra, "roll", "pitch", "yaw",
            "q1", "q2", "max|e|"]
    body = []
    for r in table_rows(runs, robust):
        more = [f(r["robust_ratio"], "{:.3f}")] if robust is not None else []
        body.append([r["case"], r["controller"], f(r["thesis"]), f(r["ours"]), f(r["diff"], "{:+.4f}"),
                     f(r["thesis_ratio"], "{:.3f}"), f(r["ratio"], "{:.3f}"), *more,
                     *(f"{v:.3f}" for v in r["axis"]), *(f"{v:.2f}" for v in r["joint"]), f"{r['max']:.2f}"])
    if markdown:                        # a "|" inside a cell would split it: escaped
        lines = ["| " + " | ".join(h.replace("|", "\\|") for h in head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(b) + " |" for b in body]
        return "\n".join(lines)
    w = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w[i]) for i, h in enumerate(head))]
    lines += ["  ".join(c.rjust(w[i]) for i, c in enumerate(b)) for b in body]
    return "\n".join(lines)


def check_findings(runs: list[dict]) -> list[str]:
    """What a reader checks: no flight lost (`gcs.scoring.lost`), adaptive below baseline in cases 4-7, the
    payload ratio."""
    notes = []
    for r in runs:
        if r.get("lost") or not r["finite"]:
            notes.append(f"LOST: case {r['case']} {r['controller']}: {r.get('lost_why') or 'non-finite state'} "
                         f"(max |e| {r['max_err_norm_deg']:.1f} deg)")
        if r["counts"].get("projections"):
            notes.append(f"case {r['case']} {r['controller']}: the Assumption-4 projection acted "
                         f"{r['counts']['projections']} times")
        if r["counts"].get("fallback_steps"):
            notes.append(f"case {r['case']} {r['controller']}: NN fell back to baseline")
    for row in table_rows(runs):
        if row["ratio"] is None:
            continue
        if row["case"] in ("4", "5", "6", "7") and row["ratio"] >= 1.0:
            notes.append(f"case {row['case']}: adaptive NOT below baseline (ratio {row['ratio']:.3f})")
        if row["case"] == "payload":
            notes.append(f"payload case: adaptive/baseline = {row['ratio']:.3f}")
    return notes


def markdown(runs: list[dict], duration_s: float | None, findings: list[str], base: dict[str, float],
             params: dict[str, float], robust: list[dict] | None = None) -> str:
    """table.md: the table, the findings, the parameters the runs flew."""
    seeds = sorted({r["seed"] for r in runs})
    by_case = {str(r["case"]): float(r.get("duration_s", duration_s or 0.0)) for r in runs}
    common = max(set(by_case.values()), key=list(by_case.values()).count)
    odd = [f"case {c} {d:g} s" for c, d in by_case.items() if d != common]
    dur = f"Duration {common:g} s per run" + (f" ({', '.join(odd)})" if odd else "")
    md = [f"# quadarm {sim.version()}: thesis cases on the in-process path", "",
          f"{dur}, 400 Hz; seed(s) {seeds}; RMS of ||phi - phi_c_raw|| in degrees "
          "(thesis frame). Thesis: Tables 4.7 and 4.8." + (" robust: the robust law (`fcu.robust`), r/b its ratio "
          "to the baseline." if robust else ""), "", format_table(runs, markdown=True, robust=robust), "",
          "## Findings", "", *(f"- {n}" for n in findings), "",
          "## Parameters (defaults; per-run overrides in results.json)", "",
          "| name | value |", "|---|---|", *(f"| {k} | {v:.9g} |" for k, v in base.items()), "",
          f"User overrides: {json.dumps(params)}", ""]
    return "\n".join(md)
