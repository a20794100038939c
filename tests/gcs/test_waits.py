"""How `gcs demo|sitl|case` wait for their own plant and fcu (`gcs.sitl.Pair`): said while they compile, never
blamed on a missing `gcs sitl`; and the checks `gcs.precheck` makes before the numerical stack is imported."""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fcu.ground.contract import Ports
from gcs import precheck
from gcs.cli import UserError
from gcs.sitl import Pair
from plant.runtime import compiling

ROOT = Path(__file__).resolve().parents[2]


class _Alive:
    """A child that runs on (poll None) and is never signalled (the test replaces Pair.stop)."""

    pid = -1
    returncode = None

    def poll(self) -> None:
        return None


def _silent_ports() -> Ports:
    """Ports where nothing answers: the fcu's API port is a free one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        api = s.getsockname()[1]
    return Ports(1, 2, api, 3, 4)


def _pair(tmp_path: Path, monkeypatch, fcu_state: compiling.State) -> tuple[Pair, dict[str, Path], list]:
    pair = Pair(_silent_ports(), what="gcs case")
    pair.procs = {"plant": _Alive(), "fcu": _Alive()}    # type: ignore[dict-item]
    stopped: list = []
    monkeypatch.setattr(pair, "stop", lambda **kw: stopped.append(kw) or {})
    status = {"plant": tmp_path / "plant.json", "fcu": tmp_path / "fcu.json"}
    compiling.write(status["plant"], compiling.State())
    compiling.write(status["fcu"], fcu_state)
    return pair, status, stopped


def test_a_slow_start_without_compiling_never_says_compiling(tmp_path, monkeypatch, capsys):
    # GIVEN children that run but do not answer, and compile nothing (a warm cache, a busy machine)
    pair, status, stopped = _pair(tmp_path, monkeypatch, compiling.State())
    monkeypatch.setattr("gcs.sitl.START_NOTE_S", 0.5)
    # WHEN the pair waits for them, briefly
    with pytest.raises(UserError) as e:
        pair._wait(status, 2.5, compiling.Progress("gcs case"))
    err = capsys.readouterr().err
    # THEN the wait was said with its time, but nothing about compiling; the children were stopped
    assert "gcs case: waiting for the plant and the fcu to start (" in err
    assert "compil" not in err and "compil" not in str(e.value)
    assert stopped
    # AND the refusal names its own children's API port, never a `gcs sitl` to start
    assert f"the fcu's API port udp 127.0.0.1:{pair.ports.api} gave no answer within" in str(e.value)
    assert "gcs sitl" not in str(e.value)


def test_a_wait_that_ends_while_compiling_says_which_kernel(tmp_path, monkeypatch, capsys):
    # GIVEN an fcu compiling its control kernel (a cold cache)
    state = compiling.State(compiling="fcu.kernels.control_kernel", since=time.time(), compiled=1)
    pair, status, _ = _pair(tmp_path, monkeypatch, state)
    # WHEN the wait's limit passes first
    with pytest.raises(UserError) as e:
        pair._wait(status, 2.5, compiling.Progress("gcs case"))
    err = capsys.readouterr().err
    # THEN what compiled was said while waiting, and the refusal says the fcu was still compiling it
    assert "gcs case: compiling the kernels (a first run after an install or an update" in err
    assert "fcu fcu.kernels.control_kernel" in err
    assert "(the fcu was still compiling fcu.kernels.control_kernel)" in str(e.value)
    assert "gcs sitl" not in str(e.value)


# --- gcs.precheck -----------------------------------------------------------------------------------------------

def test_the_light_names_are_the_scenario_files():
    from fcu import scenarios as fscen
    from plant import scenario_file as sf
    assert precheck.SHIPPED == sf.shipped_names()
    assert precheck.CASE_NAMES == fscen.NAMES


@pytest.mark.parametrize("arg", ["9", "nope.toml", "some/dir/case.toml", "paylod"])
def test_a_bad_scenario_is_refused_in_the_commands_own_words(arg):
    from gcs import run as grun
    # GIVEN a FILE argument that names no scenario
    with pytest.raises(UserError) as e:
        grun.open_scenario(arg, None)
    # THEN the check without numpy says exactly what the command says
    assert precheck.check(["run", arg]) == f"gcs run: {e.value}"
    assert precheck.check(["case", arg, "--speed", "1"]) == f"gcs case: {e.value}"
    assert precheck.check(["sitl", "--scenario", arg]) == f"gcs sitl: {e.value}"


@pytest.mark.parametrize("spec", ["1,paylod", "stress", "0"])
def test_an_unknown_case_is_refused_in_reproduces_words(spec):
    from gcs import reproduce
    with pytest.raises(UserError) as e:
        reproduce.parse_cases(spec)
    assert precheck.check(["reproduce", "--cases", spec]) == f"gcs reproduce: {e.value}"


def test_good_or_uncertain_lines_are_left_to_the_command(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text("")
    for argv in (["run", "5"], ["run", str(f), "--sample", "3"], ["case", "case5"], ["reproduce", "--cases", "1-7"],
                 ["run", "9", "--help"], ["run", "9", "--dur", "3"], ["watch"], []):
        assert precheck.check(argv) is None, argv


@pytest.mark.parametrize("argv", [["run", "5", "--frobnicate"], ["case", "--controler", "robust", "5"],
                                  ["run", "5", "extra"], ["demo", "--sped", "4"], ["reproduce", "--cazes", "1"]])
def test_an_unknown_option_is_refused_in_the_parsers_own_words(argv, capsys):
    from gcs import cli
    # GIVEN an option or argument the command does not have; WHEN the full command line parser reads it
    assert cli.main(argv) == 2
    said = capsys.readouterr().err.strip()
    # THEN the check without the numerical stack says exactly that (did-you-mean included)
    assert precheck.check(argv) == said


def test_the_light_parser_reads_each_option_as_the_command_declares_it():
    from gcs import cli
    for command in precheck.CHECKED:
        real = cli.build_parser([command])._subparsers._group_actions[0].choices[command]
        takes = {o: a.nargs != 0 for a in real._actions for o in a.option_strings}
        light = precheck._parser(command)
        # every option of the command is the light parser's too (so an unknown one is known to be unknown)
        assert {o for a in light._actions for o in a.option_strings} == set(takes) - {"-h", "--help"}, command
        types = {o: a.type for a in real._actions for o in a.option_strings}
        for a in light._actions:
            for o in a.option_strings:
                assert o in takes, (command, o)
                assert (a.nargs != 0) == takes[o], (command, o)
                assert a.type is None or a.type is types[o], (command, o)


@pytest.mark.parametrize("argv", [["demo", "--instance", "x"], ["demo", "--speed", "abc"], ["case", "5", "--sample",
                                  "-1"], ["run", "5", "--duration", "0"], ["reproduce", "--jobs", "x"],
                                  ["sitl", "--api-port", "99999"]])
def test_a_bad_value_is_refused_in_the_parsers_own_words(argv, capsys):
    from gcs import cli
    # GIVEN a value its option's type refuses; WHEN the full command line parser reads it
    assert cli.main(argv) == 2
    said = capsys.readouterr().err.strip()
    # THEN the check without the numerical stack says exactly that
    assert precheck.check(argv) == said


@pytest.mark.process
def test_refusals_come_before_the_numerical_stack(tmp_path):
    # GIVEN a port in use and a command line per refusal
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        code = ("import sys, time; t = time.monotonic(); from gcs.__main__ import main; "
                "rc = main(sys.argv[1:]); print(rc, time.monotonic() - t, "
                "sorted(m for m in ('numpy', 'numba', 'rerun', 'matplotlib') if m in sys.modules))")
        for argv in (["demo", "--api-port", str(port)], ["case", "5", "--hil-port", str(port)],
                     ["sitl", "--gcs-port", str(port)], ["run", "9"], ["demo", "--speed", "fast"],
                     ["case", str(tmp_path / "missing.toml")],
                     ["reproduce", "--cases", "1,paylod"], ["run", "5", "--bogus"],
                     ["case", "5", "--controler", "robust"]):
            # WHEN `gcs ARGV` runs in a fresh interpreter
            t0 = time.monotonic()
            r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=60,
                               cwd=ROOT)
            wall = time.monotonic() - t0
            rc, inside, mods = r.stdout.split(" ", 2)
            # THEN it is refused in one line, exit 2, without importing numpy, numba, rerun or matplotlib
            assert rc == "2" and mods.strip() == "[]", (argv, r.stdout, r.stderr)
            assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith(f"gcs {argv[0]}: "), r.stderr
            # AND promptly (a generous bound for a loaded 2-core machine: the stack alone takes 3-16 s there)
            assert float(inside) < 3.0 and wall < 10.0, (argv, inside, wall)


def _ns(**kw: object) -> argparse.Namespace:
    return argparse.Namespace(**{"instance": 0, "hil_port": None, "gcs_port": None, "api_port": None,
                                 "api_remote": None, "gcs_remote": 14550, **kw})


def test_the_busy_port_message_names_the_port_and_a_free_instance():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        why = precheck.busy_message(_ns(api_port=port), "gcs demo")
    assert why is not None and why.startswith(f"UDP port {port} (the fcu's API port of instance 0) is in use")
