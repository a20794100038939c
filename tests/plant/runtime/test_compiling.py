"""What is said while numba compiles (`plant.runtime.compiling`): only a real compile, which one, for how long."""

from __future__ import annotations

import importlib.util
import io
import sys
from pathlib import Path

from plant.runtime import compiling

KERNEL = '''
from numba import njit


@njit(cache=True)
def quadarm_test_kernel(x):
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * x[i]
    return s
'''


def _load(path: Path, name: str) -> object:
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_a_compile_is_seen_by_name_and_a_load_from_the_cache_is_not(tmp_path):
    import numpy as np
    # GIVEN a module with a cached kernel that was never compiled (a cold cache)
    src = tmp_path / "qa_cold_kernels.py"
    src.write_text(KERNEL)
    seen: list[compiling.State] = []
    w = compiling.Watch(seen.append)
    stop = w.install()
    try:
        # WHEN it is first called
        mod = _load(src, "qa_cold_kernels")
        assert mod.quadarm_test_kernel(np.arange(3.0)) == 5.0
        # THEN the watch saw one compile start and end, named module.function
        assert [s.compiling for s in seen] == ["qa_cold_kernels.quadarm_test_kernel", None]
        assert w.state.compiled == 1 and w.state.seconds > 0
        # WHEN the module is loaded afresh (a new process would be the same) and the kernel called again
        seen.clear()
        mod = _load(src, "qa_cold_kernels")
        assert mod.quadarm_test_kernel(np.arange(4.0)) == 14.0
        # THEN it came from the on-disk cache: nothing compiled, nothing to say
        assert seen == [] and w.state.compiled == 1
    finally:
        stop()


def test_progress_says_what_compiles_with_the_time_and_nothing_when_nothing_does():
    # GIVEN a progress line fed the children's states on a fake clock
    now = [0.0]
    out = io.StringIO()
    p = compiling.Progress("gcs demo", out=out, clock=lambda: now[0], every_s=10.0)
    idle = {"plant": compiling.State(), "fcu": None}
    # WHEN nothing compiles for a while and the wait ends
    for t in range(30):
        now[0] = float(t)
        p.update(idle)
    p.done()
    # THEN nothing was said at all (a warm cache is silent)
    assert out.getvalue() == ""
    # WHEN the fcu compiles a kernel for 25 s
    busy = {"plant": compiling.State(), "fcu": compiling.State(compiling="fcu.kernels.control_kernel")}
    for t in range(30, 56):
        now[0] = float(t)
        p.update(busy)
    now[0] = 57.0
    p.update(idle)
    p.done()
    lines = out.getvalue().splitlines()
    # THEN it was said at once (which process, which kernel), again every 10 s with the time so far, and the end
    assert lines[0].startswith("gcs demo: compiling the kernels (a first run after an install or an update")
    assert lines[0].endswith(": fcu fcu.kernels.control_kernel")
    assert lines[1:3] == ["gcs demo: still compiling, 10 s so far: fcu fcu.kernels.control_kernel",
                          "gcs demo: still compiling, 20 s so far: fcu fcu.kernels.control_kernel"]
    assert lines[3] == "gcs demo: kernels compiled in 27 s; they load from the cache next time"
    assert len(lines) == 4


def test_announce_says_an_in_process_compile_while_it_happens():
    import numpy as np
    from numba import njit

    # GIVEN a kernel that is not compiled yet (no cache)
    @njit(cache=False)
    def quadarm_announce_kernel(x):
        s = 0.0
        for i in range(x.shape[0]):
            s += np.sin(x[i]) * np.cos(x[i]) + np.sqrt(abs(x[i]))
        return s

    out = io.StringIO()
    # WHEN it is called inside `announce`
    with compiling.announce("gcs run", out=out):
        quadarm_announce_kernel(np.arange(5.0))
    # THEN the kernel was named while it compiled, and the end said with the time
    text = out.getvalue()
    assert "gcs run: compiling the kernels" in text and "quadarm_announce_kernel" in text
    assert "gcs run: kernels compiled in 0 s" in text or "gcs run: kernels compiled in 1 s" in text
    # AND a block that compiles nothing says nothing
    out = io.StringIO()
    with compiling.announce("gcs run", out=out):
        quadarm_announce_kernel(np.arange(6.0))
    assert out.getvalue() == ""


def test_a_state_file_round_trips_and_a_missing_one_reads_none(tmp_path):
    s = compiling.State(compiling="plant.kernels.plant_step_kernel", since=12.5, compiled=3, first=10.0, seconds=2.0)
    compiling.write(tmp_path / "plant.json", s)
    assert compiling.read(tmp_path / "plant.json") == s
    assert compiling.read(tmp_path / "fcu.json") is None
    assert [compiling.elapsed(x) for x in (0.4, 42.9, 60.0, 185.0)] == ["0 s", "42 s", "1 min 00 s", "3 min 05 s"]


def test_the_font_cache_is_said_only_when_matplotlib_has_none(tmp_path):
    import time as _t
    cold, warm = tmp_path / "cold", tmp_path / "warm"
    cold.mkdir()
    warm.mkdir()
    (warm / "fontlist-v390.json").write_text("{}")
    assert compiling.font_cache_cold(cold) and not compiling.font_cache_cold(warm)
    # WHEN a slow first import of the figures runs with no font cache, then with one
    said = io.StringIO()
    with compiling.fonts("gcs run", out=said, cachedir=cold):
        _t.sleep(1.4)
    with compiling.fonts("gcs run", out=said, cachedir=warm):
        _t.sleep(1.4)
    # THEN the wait was said once, with its time, and only for the cold cache
    assert said.getvalue() == f"gcs run: {compiling.FONTS} (1 s)\n"


def test_gcs_run_says_what_compiles_while_it_compiles(tmp_path, monkeypatch, capsys):
    import numpy as np
    from numba import njit

    from gcs import cli, sim

    real = sim.run

    def cold_run(*a: object, **kw: object) -> object:     # a flight whose kernel is not in the cache yet
        @njit(cache=False)
        def quadarm_cold_flight_kernel(x):
            s = 0.0
            for i in range(x.shape[0]):
                s += np.sin(x[i]) * np.cos(x[i]) + np.sqrt(abs(x[i])) + np.tanh(x[i])
            return s
        quadarm_cold_flight_kernel(np.arange(3.0))
        return real(*a, **kw)

    monkeypatch.setattr(sim, "run", cold_run)
    # WHEN `gcs run` flies with a kernel to compile
    assert cli.main(["run", "5", "--duration", "0.1", "--no-figures", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    # THEN it said so, naming the kernel, and when it was done
    assert "gcs run: compiling the kernels (a first run after an install or an update" in err, err
    assert "quadarm_cold_flight_kernel" in err and "gcs run: kernels compiled in" in err, err
