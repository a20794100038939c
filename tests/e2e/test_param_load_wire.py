"""`gcs param load` pipelined (every PARAM_SET sent at once, the echoes collected, the missing resent), and `gcs
watch` into a pipe without importing rerun, against one vehicle."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs.client import Vehicle

GCS = str(Path(sys.executable).parent / "gcs")


@pytest.fixture(scope="module")
def vehicle(module_procs):
    module_procs.pair(plant_args=["--status-s", "0"], fcu_args=["--status-s", "0"])
    with module_procs.vehicle() as v:
        v.param_get("SMC_EPS")                     # warmed up: the link and both processes answer
    return module_procs


def test_every_parameter_set_at_once_is_echoed_within_a_round_trip(vehicle):
    pr = vehicle
    with Vehicle("127.0.0.1", pr.api, 1) as v:
        table = {name: value for _, name, value in v.param_list()}
        assert len(table) >= 90
        new = dict(table, SMC_EPS=0.25)
        # WHEN every parameter is set in one pipelined burst (after warm-up)
        t0 = time.monotonic()
        answers = v.param_set_many(new)
        wall = time.monotonic() - t0
        # THEN each was echoed with the value sent, none refused, and the vehicle holds the change
        assert {n: a[0] for n, a in answers.items()} == pytest.approx(new, rel=1e-6)
        assert all(a[1] is None for a in answers.values()), [a for a in answers.values() if a[1]]
        assert v.param_get("SMC_EPS") == pytest.approx(0.25, rel=1e-6)
        # AND within the bound a user waits for (2 s; one at a time took 15 s), with margin for a loaded machine
        assert wall < 4.0, wall
        print(f"param_set_many of {len(new)} parameters: {wall:.3f} s")
        v.param_set_many({"SMC_EPS": table["SMC_EPS"]})


def test_gcs_param_load_of_the_saved_file_is_prompt(vehicle, tmp_path):
    pr = vehicle
    flags = ["--port", str(pr.api)]
    f = tmp_path / "p.params"
    r = subprocess.run([GCS, "param", "save", str(f), *flags], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    n = sum(1 for ln in f.read_text().splitlines() if ln and not ln.startswith("#"))
    lines = [ln if "\tSMC_EPS\t" not in ln else "\t".join([*ln.split("\t")[:3], "0.3", "9"])
             for ln in f.read_text().splitlines()]
    f.write_text("\n".join(lines) + "\n")
    # WHEN `gcs param load FILE` sets all of them
    t0 = time.monotonic()
    r = subprocess.run([GCS, "param", "load", str(f), *flags], capture_output=True, text=True, timeout=60)
    wall = time.monotonic() - t0
    # THEN all are loaded and the change is in force, with the interpreter's start in a generous bound
    assert r.returncode == 0 and f"loaded {n} parameters" in r.stdout, r.stdout + r.stderr
    assert wall < 8.0, wall              # one at a time it was 95 x (round trip + 0.1 s) > 9.5 s
    print(f"gcs param load of {n} parameters: {wall:.2f} s wall (interpreter start included)")
    with Vehicle("127.0.0.1", pr.api, 1) as v:
        assert v.param_get("SMC_EPS") == pytest.approx(0.3, rel=1e-6)


def test_gcs_watch_into_a_pipe_prints_at_once_without_rerun(vehicle):
    pr = vehicle
    code = ("import sys; from gcs.__main__ import main; rc = main(sys.argv[1:]); "
            "print('rerun imported' if 'rerun' in sys.modules else 'no rerun', rc)")
    # WHEN `gcs watch` writes into a pipe (no rerun sink asked)
    t0 = time.monotonic()
    p = subprocess.Popen([sys.executable, "-c", code, "watch", "--seconds", "3", "--port", str(pr.api)],
                         stdout=subprocess.PIPE, text=True)
    try:
        first = p.stdout.readline()
        t_first = time.monotonic() - t0
        rest = p.communicate(timeout=60)[0]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    # THEN its first status line comes promptly, and rerun (seconds to import) was never imported
    assert first.strip() and "no rerun 0" in rest, (first, rest)
    assert t_first < 8.0, t_first
    print(f"gcs watch: first line after {t_first:.2f} s")
