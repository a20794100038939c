"""The recorder: bounded buffers, batches sent by age, a file rerun verifies, signals and kill -9 survived."""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from recordings import STILL, record_truth
from rerun.chunk import RrdReader
from rrdread import read_rows
from states import random_states

from plant.dynamics import DT_US
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn
from plant.sim.record import TruthLogger

RERUN = str(Path(sys.executable).with_name("rerun"))


def test_buffers_stay_bounded(tmp_path: Path, model, rng) -> None:
    # GIVEN a truth logger with a 100-row batch
    r = rrlog.open_recorder("test-bounded", rrd=tmp_path / "b.rrd", on_exit=False)
    tl = r.attach(TruthLogger, model, capacity=100, clock=STILL)
    x = random_states(model, rng, 1)[0]
    before = (tl.buf.rows.shape, tl.buf.t_us.shape)
    # WHEN 25 batches' worth of steps go through
    for k in range(2537):
        tl.log_step(k * DT_US, x)
        assert tl.buf.n < 100
    # THEN the buffer never grew and everything but the last partial batch was sent
    assert (tl.buf.rows.shape, tl.buf.t_us.shape) == before
    assert tl.rows_sent == 2500
    r.close()
    assert tl.rows_sent == 2537


def test_a_batch_is_sent_once_its_oldest_row_is_too_old(tmp_path: Path, model, rng) -> None:
    # GIVEN a recorder's truth logger writing a file (FILE_BATCH rows, FLUSH_S wall, FLUSH_SIM_S sim) on a clock
    # we move by hand
    now = [0.0]
    r = rrlog.open_recorder("test-age", rrd=tmp_path / "a.rrd", on_exit=False)
    tl = r.attach(TruthLogger, model, clock=lambda: now[0])
    x = random_states(model, rng, 1)[0]
    per_s = round(1e6 / DT_US)
    n = round(rrlog.FLUSH_SIM_S * per_s)
    # WHEN steps come faster than real time (--speed max: the wall clock stands still)
    for k in range(n):
        tl.log_step(k * DT_US, x)
    # THEN nothing is sent until the oldest row is FLUSH_SIM_S of sim time old, then the batch is
    assert rrlog.FILE_BATCH > n
    assert tl.rows_sent == 0
    tl.log_step(n * DT_US, x)
    assert tl.rows_sent == n + 1
    # WHEN steps come slower than real time: THEN a batch waits at most FLUSH_S of wall time
    tl.log_step((n + 1) * DT_US, x)
    now[0] += rrlog.FLUSH_S - 1e-3
    tl.log_step((n + 2) * DT_US, x)
    assert tl.rows_sent == n + 1
    now[0] += 2e-3
    tl.log_step((n + 3) * DT_US, x)
    assert tl.rows_sent == n + 4
    r.close()


def test_rrd_verify_passes(tmp_path: Path, model, rng, procs) -> None:
    path = tmp_path / "v.rrd"
    record_truth(path, model, random_states(model, rng, 50))
    out = procs.run([RERUN, "rrd", "verify", str(path)])
    assert out.returncode == 0, out.stdout + out.stderr


CHILD = textwrap.dedent("""
    import atexit, sys
    import numpy as np
    from plant.runtime import cache
    cache.setup()
    from plant.runtime import recording as rrlog
    from plant.sim.record import TruthLogger
    from plant.model import default_model
    from plant.state import initial_state
    count = [0]
    # registered first, so it runs after the recorder's close: steps logged, rows the logger sent
    atexit.register(lambda: open(sys.argv[2], "w").write(f"{count[0]} {tl.rows_sent}"))
    m = default_model()
    x = initial_state(m)
    r = rrlog.open_recorder("test-signal", rrd=sys.argv[1])
    tl = r.attach(TruthLogger, m, capacity=50, flush_s=1e9)
    print("ready", flush=True)
    said = False
    while True:
        tl.log_step(count[0] * 2500, x)
        count[0] += 1
        if not said and tl.rows_sent >= 200:        # a full batch is flushed to the file descriptor when sent
            print("flushed", flush=True)
            said = True
""")


def _start_child(tmp_path: Path, procs) -> tuple[subprocess.Popen, Path, Path]:
    rrd, count = tmp_path / "sig.rrd", tmp_path / "count.txt"
    p, _ = procs.start("child", [sys.executable, "-c", CHILD, str(rrd), str(count)], capture=True,
                       stderr=subprocess.PIPE)
    assert p.stdout.readline().strip() == "ready"
    assert p.stdout.readline().strip() == "flushed"        # some batches of rows are on disk
    return p, rrd, count


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_leaves_a_complete_recording(tmp_path: Path, procs, sig) -> None:
    # GIVEN a process writing the full-rate truth to an .rrd
    p, rrd, count = _start_child(tmp_path, procs)
    # WHEN it is stopped mid-run by a signal
    if sig == signal.SIGTERM:
        procs.term(p, 60)
    else:
        procs.interrupt(p, timeout=60)
    # THEN the file has its footer (rerun rrd verify) and holds every step the process logged
    out = procs.run([RERUN, "rrd", "verify", str(rrd)])
    assert out.returncode == 0, out.stdout + out.stderr
    n, sent = (int(v) for v in count.read_text().split())
    rows, _, _ = read_rows(rrd)
    t_ns = rows[rn.euler_path("roll", rn.TRUE)].t_ns
    assert n > 0
    assert sent in (n, n + 1)          # the signal may land between log_step and the child's count
    assert np.array_equal(t_ns, np.arange(sent) * DT_US * 1000)


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_sigkill_leaves_a_readable_recording_up_to_the_last_flush(tmp_path: Path, procs) -> None:
    p, rrd, _ = _start_child(tmp_path, procs)
    procs.kill9(p)
    # no footer after kill -9, but rerun's reader streams every chunk that reached the file
    n = sum(ch.num_rows for ch in RrdReader(str(rrd)).stream()
            if ch.entity_path == rn.euler_path("roll", rn.TRUE) and not ch.is_static)
    assert n > 0 and n % 50 == 0


def test_process_flags_open_a_recorder(tmp_path: Path) -> None:
    p = argparse.ArgumentParser()
    rrlog.add_flags(p)
    assert rrlog.recorder_from_args(p.parse_args([])) is None
    a = p.parse_args(["--rrd", str(tmp_path / "p.rrd"), "--rrd-no-footer", "--recording-id", "r-9"])
    r = rrlog.recorder_from_args(a)
    r.close()
    assert [x.recording_id for x in RrdReader(str(tmp_path / "p.rrd")).recordings()] == ["r-9"]
