"""`gcs run FILE [--sample K]`: a scenario file flown in-process; what it prints and records; bad files in one line."""

from __future__ import annotations

import hashlib
import json
import pickle
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from gcs import cli, sim
from gcs import run as grun
from plant import scenario_file as sf

SAMPLED = """# a payload of unknown mass grabbed at an unknown time, and a gust
format = 1
name = "grab"
description = "phi1 roll, a payload of 0-0.5 kg held from 1-2 s on, a noisy Delta"
duration = 3
seed = 7
controllers = ["baseline", "adaptive"]

[commands]
filtered = false
thrust = "hold"

[[commands.roll]]
kind = "sine"
amplitude_deg = 6
omega = 1

[[delta.x]]
kind = "noise"
rms_nm = {uniform = [0.0, 0.3]}
cutoff_hz = 2

[payload]
mass = {uniform = [0.0, 0.5]}
held = [[{uniform = [1, 2]}, "inf"]]

[pass]
rms_deg_max = 5.0
holds = true

[pass.adaptive]
rms_deg_max = 0.01
"""


@pytest.fixture
def sampled(tmp_path) -> Path:
    p = tmp_path / "grab.toml"
    p.write_text(SAMPLED)
    return p


def test_run_flies_a_shipped_case_and_records_what_it_flew(tmp_path, capsys):
    # GIVEN case 5 by its name WHEN `gcs run 5` flies it
    out = tmp_path / "out"
    assert cli.main(["run", "5", "--out", str(out), "--no-figures"]) == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "results.json").read_text())
    # THEN each controller's RMS is the in-process path's (the numbers of `gcs reproduce`), and it holds
    for r in doc["runs"]:
        ref = sim.run("5", r["controller"]).metrics()
        assert r["rms_deg"] == ref["rms_deg"] and r["holds"] and not r["lost"]
        assert f"{r['controller']:<9s} RMS {ref['rms_deg']:.4f} deg (thesis {r['thesis_rms_deg']:.4f})" in text
    assert [r["controller"] for r in doc["runs"]] == ["baseline", "adaptive"] and "holds" in text
    # AND the output records the file's content hash (sha256 of its bytes), the sample, the seed and the version
    data = sf.shipped("5").read_bytes()
    f = doc["file"]
    assert f["content_hash"] == hashlib.sha256(data).hexdigest() and f["sample"] is None and f["seed"] == 0
    assert f["version"] == metadata.version("quadarm") and f["name"] == "5" and f["sampled"] == {}
    assert f"sha256 {f['content_hash'][:12]}, nominal flight, seed 0" in text
    # AND every trace carries the same record
    meta = json.loads(str(np.load(doc["runs"][1]["trace"])["meta"]))
    assert meta["file"]["content_hash"] == f["content_hash"] and meta["controller"] == "adaptive"


def test_run_flies_sample_k_as_the_file_draws_it(sampled, tmp_path, capsys):
    # GIVEN a file with distributions WHEN sample 3 is flown
    out = tmp_path / "out"
    assert cli.main(["run", str(sampled), "--sample", "3", "--out", str(out), "--no-figures"]) == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "results.json").read_text())
    s = sf.load(sampled).sample(3)
    # THEN it is the file's draw 3: its values recorded and printed, and the flights are that draw's
    assert doc["file"]["sample"] == 3 and doc["file"]["sampled"] == s.sampled and doc["file"]["seed"] == 7
    assert "drawn: delta.x[0].rms_nm = " in text and "payload.mass = " in text
    for r in doc["runs"]:
        ref = sim.run(sampled, r["controller"], sample=3)
        tr = np.load(r["trace"])
        assert np.array_equal(tr["x"], ref.x) and r["rms_deg"] == ref.metrics()["rms_deg"]
    assert Path(doc["runs"][0]["trace"]).name == "casegrab-s3_baseline.npz"
    # AND the pass criteria are judged per controller ([pass.adaptive] wins over [pass])
    by = {r["controller"]: r for r in doc["runs"]}
    assert by["baseline"]["pass"] is True and by["adaptive"]["pass"] is False
    assert by["adaptive"]["failures"] == [f"RMS {by['adaptive']['rms_deg']:.4f} deg > rms_deg_max 0.01"]
    assert "FAIL: RMS" in text
    # AND another sample is another flight
    other = sim.run(sampled, "baseline", sample=4)
    assert not np.array_equal(other.x, np.load(by["baseline"]["trace"])["x"])


def test_fly_is_a_sweeps_unit_of_work(sampled):
    # GIVEN the parsed file as a sweep sends it to a worker (pickled) WHEN sample 5 is flown there
    f = sf.load(sampled)
    row = grun.fly(pickle.loads(pickle.dumps(f)), 5, "adaptive")
    # THEN it is the row `gcs run FILE --sample 5` gives, with the file's record
    ref = sim.run(sampled, "adaptive", sample=5).metrics()
    assert row["rms_deg"] == ref["rms_deg"] and row["lost"] == ref["lost"]
    assert row["file"]["sample"] == 5 and row["file"]["content_hash"] == f.content_hash
    assert row["file"]["sampled"] == f.sample(5).sampled
    assert grun.fly(sampled, 5, "adaptive")["rms_deg"] == row["rms_deg"]


def test_run_one_controller_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", "payload", "--controller", "adaptive", "--duration", "2", "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert [r["controller"] for r in doc["runs"]] == ["adaptive"] and doc["duration_s"] == 2.0
    from PIL import Image

    for kind in ("euler", "joints"):
        info = json.loads(Image.open(out / "figures" / f"casepayload_{kind}.png").info["Description"])
        assert info["file"]["content_hash"] == doc["file"]["content_hash"] and "adaptive" in info["runs"]


BAD = [
    ('name = "x"\n[payload]\nmass = "heavy"\nheld = [[0, 1]]\n',
     'bad.toml: payload.mass: expected a number of kg >= 0 or a distribution, got "heavy"'),
    ('name = "x"\nduration = = 3\n', "bad.toml: TOML syntax error: "),
    ('name = "x"\ncontrollers = ["adaptve"]\n', 'bad.toml: controllers[0]: unknown controller "adaptve"; did you mean '
                                                '"adaptive"?'),
    ('name = "x"\n[params]\nSMC_EPSS = 1\n', 'bad.toml: params.SMC_EPSS: unknown parameter; did you mean "SMC_EPS"?'),
    ('name = "x"\n[realism]\nenabled = true\n[[realism.faults.rotor]]\nrotor = 1\nefficiency = 0.5\n',
     "bad.toml: realism.faults: the plant does not simulate faults yet"),
    ('name = "x"\nduration = "inf"\n', 'bad.toml: duration: "inf" has no end to fly to; give --duration SECONDS'),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=[m[:40] for _, m in BAD])
def test_a_bad_file_is_one_clear_line_and_exit_2(tmp_path, capsys, monkeypatch, text, message):
    monkeypatch.chdir(tmp_path)
    Path("bad.toml").write_text(text)
    # WHEN `gcs run bad.toml` is given a file it cannot fly
    assert cli.main(["run", "bad.toml", "--no-figures"]) == 2
    err = capsys.readouterr().err
    # THEN one line names the command, the file, the key path and what was expected; no traceback, nothing flown
    assert err.count("\n") == 1 and err.startswith(f"gcs run: {message}"), err
    assert "Traceback" not in err and not Path("run-out").exists()


def test_run_refuses_what_it_cannot_do(tmp_path, capsys):
    assert cli.main(["run", "no-such.toml"]) == 2
    assert "gcs run: no-such.toml: no such file; shipped scenarios: 1, 2, 3" in capsys.readouterr().err
    assert cli.main(["run", "1", "--controller", "adaptve"]) == 2
    assert "unknown choice 'adaptve'; did you mean adaptive?" in capsys.readouterr().err
    assert cli.main(["run", "1", "--sample", "-1"]) == 2
    assert "a sample is a whole number >= 0" in capsys.readouterr().err


def test_run_records_the_files_own_plant_half(tmp_path, capsys):
    from rrdread import read_rows, scalars

    from plant.runtime import rrnames as rn

    # GIVEN a file named like a shipped case ("5") but with its own Delta
    p = tmp_path / "mine.toml"
    p.write_text('name = "5"\nduration = 1\n[[delta.y]]\nkind = "const"\nnm = 0.25\n')
    rrd = tmp_path / "mine.rrd"
    # WHEN `gcs run` records it
    assert cli.main(["run", str(p), "--rrd", str(rrd), "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    assert f"recording: {rrd}" in capsys.readouterr().out
    # THEN the recording's true Delta is the file's (0.25 N m about body y; FRD: -0.25), not case 5's Delta1
    rows, _, _ = read_rows(rrd)
    y = scalars(rows[rn.delta_path("y", rn.TRUE)])[:, 0]
    assert y.size == 400 and np.allclose(np.abs(y), 0.25, rtol=0, atol=1e-12)
