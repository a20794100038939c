"""`gcs reproduce`: the thesis' cases and the payload case, bounded, adaptive ahead of baseline, outputs described."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from fcu import scenarios as fscen
from gcs import cli, report, reproduce

MAX_ERR_DEG = 30.0           # "bounded": the largest Euler error norm of any run


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """All 13 runs of `gcs reproduce` (20 s each, two workers, no figures), once for the module."""
    out = tmp_path_factory.mktemp("reproduce")
    doc = reproduce.reproduce(list(fscen.REPRODUCE_CASES), 20.0, out, {}, jobs=2, figures=False, progress=False)
    return doc, out


def test_reproduce_all_runs_bounded(reproduced):
    # GIVEN the 13 runs of gcs reproduce (cases 1-3 baseline, 4-7 and payload with both controllers)
    doc, _ = reproduced
    # THEN there are 13, each bounded and finite, none saturating the NN projection
    assert [(r["case"], r["controller"]) for r in doc["runs"]] == [
        (1, "baseline"), (2, "baseline"), (3, "baseline"), (4, "baseline"), (4, "adaptive"), (5, "baseline"),
        (5, "adaptive"), (6, "baseline"), (6, "adaptive"), (7, "baseline"), (7, "adaptive"),
        ("payload", "baseline"), ("payload", "adaptive")]
    for r in doc["runs"]:
        assert r["finite"] and r["max_err_norm_deg"] < MAX_ERR_DEG, r
        assert r["counts"]["projections"] == 0 and r["counts"]["fallback_steps"] == 0


def test_reproduce_adaptive_beats_baseline_in_cases_4_to_7(reproduced):
    # GIVEN cases 4-7 flown by both controllers
    doc, _ = reproduced
    rms = {(str(r["case"]), r["controller"]): r["rms_deg"] for r in doc["runs"]}
    # THEN the adaptive RMS is below the baseline's in each (Table 4.8's finding)
    for c in ("4", "5", "6", "7"):
        assert rms[(c, "adaptive")] < rms[(c, "baseline")], c
    # AND the payload case's ratio is reported (a finding, not a target)
    assert any(n.startswith("payload case: adaptive/baseline") for n in doc["findings"])


def test_reproduce_prints_the_readme_table(reproduced):
    # GIVEN docs/results.md's table of the 13 runs (the numbers `gcs reproduce` printed before the cases were files)
    from pathlib import Path
    doc, _ = reproduced
    table = (Path(__file__).resolve().parents[2] / "docs" / "results.md").read_text()
    ours = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 8 and (cells[0].isdigit() or cells[0].startswith("payload")):
            for ctl, v in zip(cells[1].split(" / "), cells[3].split(" / "), strict=True):
                ours[(cells[0].split()[0], ctl)] = v
    # THEN the shipped files fly them to the printed digit
    assert len(ours) == 13
    for r in doc["runs"]:
        assert f"{r['rms_deg']:.4f}" == ours[(str(r["case"]), r["controller"])], r["case"]


def test_reproduce_outputs_record_version_seed_params(reproduced):
    doc, out = reproduced
    # the JSON's shape: runs, wall time, version; per run the seed, the parameters and the scores
    assert {"runs", "wall_s", "version"} <= set(doc)
    for r in doc["runs"]:
        assert {"case", "controller", "rms_deg", "rms_axis_deg", "joint_rms_deg", "max_err_norm_deg", "gamma",
                "seed"} <= set(r)
        assert len(r["rms_axis_deg"]) == 3 and len(r["joint_rms_deg"]) == 2
    # AND which shipped file each case is: its content hash (sha256 of the bytes), seed, nominal flight
    import hashlib

    from plant import scenario_file as sf
    for case, rec in doc["files"].items():
        assert rec["content_hash"] == hashlib.sha256(sf.shipped(case).read_bytes()).hexdigest()
        assert rec["sample"] is None and rec["seed"] == 0 and rec["name"] == case
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["runs"] == doc["runs"] and on_disk["params_default"]
    # traces carry their own metadata
    tr = np.load(doc["runs"][4]["trace"])
    meta = json.loads(str(tr["meta"]))
    assert meta["version"] == doc["version"] and meta["seed"] == 0 and meta["params"]["NN_ENABLE"] == 1.0
    assert meta["params"]["NN_GAMMA_W"] == float(np.float32(0.08))
    assert tr["x"].shape[0] == 8000
    table = (out / "table.md").read_text()
    assert "seed" in table and "SMC_LAM1_R" in table and doc["version"] in table


def test_reproduce_figures_carry_metadata(tmp_path, capsys):
    # GIVEN a short reproduce of case 4 from the command line
    rc = cli.main(["reproduce", "--cases", "4", "--duration", "0.5", "--out", str(tmp_path), "--json",
                   str(tmp_path / "r.json"), "--quiet", "--jobs", "1"])
    assert rc == 0
    # THEN the Euler and joint figures exist and say which version, seed and parameters drew them
    from PIL import Image

    for kind in ("euler", "joints"):
        img = Image.open(tmp_path / "figures" / f"case4_{kind}.png")
        info = json.loads(img.info["Description"])
        assert info["runs"]["adaptive"]["seed"] == 0 and "SMC_EPS" in info["runs"]["baseline"]["params"]
    assert json.loads((tmp_path / "r.json").read_text())["runs"][1]["controller"] == "adaptive"
    assert "thesis" in capsys.readouterr().out


@pytest.mark.parametrize("argv, words", [
    (["--cases", "9"], "unknown case"), (["--cases", "a-b"], "range"), (["--param", "SMC_EPS=0"], "out of range"),
    (["--param", "NOPE=1"], "unknown parameter"), (["--duration", "-1"], "positive")])
def test_reproduce_user_errors(argv, words, capsys, tmp_path):
    rc = cli.main(["reproduce", "--out", str(tmp_path), *argv])
    assert rc == 2
    assert words in capsys.readouterr().err


def test_the_table_has_the_robust_law_beside_the_thesis_nn(tmp_path) -> None:
    # GIVEN gcs reproduce of cases 1 and 5 (the robust law flies each case once more)
    doc = reproduce.reproduce(["1", "5"], 2.0, tmp_path, {}, jobs=1, figures=False, progress=False)
    rob = {str(r["case"]): r for r in doc["robust_runs"]}
    assert set(rob) == {"1", "5"} and all(r["controller"] == "robust" for r in rob.values())
    # THEN the thesis' runs are the same as without it, and the robust law has a row of its own after each case's
    # thesis rows, with its ratio to the baseline; no thesis row carries its figure
    plain = reproduce.reproduce(["1", "5"], 2.0, tmp_path / "plain", {}, jobs=1, figures=False, progress=False,
                                robust=False)
    assert [r["rms_deg"] for r in plain["runs"]] == [r["rms_deg"] for r in doc["runs"]] and not plain["robust_runs"]
    rows = report.table_rows(doc["runs"], doc["robust_runs"])
    assert [(r["case"], r["controller"]) for r in rows] == [("1", "baseline"), ("1", "robust"), ("5", "baseline"),
                                                            ("5", "adaptive"), ("5", "robust")]
    by = {(r["case"], r["controller"]): r for r in rows}
    assert by[("5", "robust")]["ours"] == rob["5"]["rms_deg"] and by[("5", "robust")]["thesis"] is None
    assert by[("5", "adaptive")]["ours"] == next(r["rms_deg"] for r in doc["runs"]
                                                 if (str(r["case"]), r["controller"]) == ("5", "adaptive"))
    assert by[("5", "robust")]["robust_ratio"] == rob["5"]["rms_deg"] / by[("5", "baseline")]["ours"]
    assert by[("5", "adaptive")]["robust_ratio"] is None and by[("1", "robust")]["ours"] == rob["1"]["rms_deg"]
    text = report.format_table(doc["runs"], robust=doc["robust_runs"]).splitlines()
    adaptive5 = next(line.split() for line in text if line.split()[:2] == ["5", "adaptive"])
    robust5 = next(line.split() for line in text if line.split()[:2] == ["5", "robust"])
    assert f"{rob['5']['rms_deg']:.4f}" not in adaptive5 and robust5[3] == f"{rob['5']['rms_deg']:.4f}"
    assert "| 5 | robust |" in (tmp_path / "table.md").read_text()


def test_the_progress_counts_each_step_once_and_draws_each_case_once(tmp_path, capsys) -> None:
    # GIVEN cases 1 (baseline) and 5 (baseline, adaptive), each with its robust run and its figures: 7 steps
    reproduce.reproduce(["1", "5"], 0.05, tmp_path, {}, jobs=1, figures=True, progress=True)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("reproduce [")]
    # THEN the bar counts 1/7 .. 7/7, never past its total, within its frame, and draws each case's figures once
    counts = [tuple(int(x) for x in re.search(r"\] *(\d+)/(\d+)", ln).groups()) for ln in lines]
    assert counts == [(i, 7) for i in range(1, 8)], counts
    assert all(len(re.search(r"\[(.*?)\]", ln)[1]) == reproduce.BAR_WIDTH for ln in lines)
    assert sum("figures case 1" in ln for ln in lines) == 1 and sum("figures case 5" in ln for ln in lines) == 1
