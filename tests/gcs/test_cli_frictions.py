"""The ground tool as a new user meets it, in-process: one clear line for a bad argument, refusals explained, the
route to a host, cases by name, the scenario's own duration, a lost flight, parameters for people, the trajectory
file's named columns, table.md that renders."""

from __future__ import annotations

import math
import socket
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fcu import scenarios as fscen
from fcu.ground.commands import arm_disarm, reboot, set_actuator, set_mode
from fcu.ground.core import Ground
from fcu.params import BY_NAME, f32_text
from fcu.process.cli import build_parser as fcu_parser
from gcs import advice, cli, client, reproduce, scoring
from gcs.commands import _param_line, _unknown
from gcs.report import format_table
from plant.process.cli import build_parser as plant_parser
from plant.sim.trajectory import TrajectoryWriter, read_trajectory

# --- item 5: a bad argument is one line that says what is wrong, exit 2, no traceback, no usage dump ---------------


@pytest.mark.parametrize("argv, says", [
    (["send-attitude", "0", "0", "0", "--instance", "99999"], "--instance: an instance is a whole number 0..46965"),
    (["send-attitude", "0", "0", "0", "--timeout", "-1"], "--timeout: expected a positive number of seconds"),
    (["sitl", "--speed", "abc"], "--speed: speed must be a positive number or 'max', got 'abc'"),
    (["demo", "--speed", "0"], "--speed: speed must be a positive number or 'max', got '0'"),
    (["case", "5", "--duration", "nan"], "--duration: expected a positive number of seconds"),
    (["send-joints", "inf", "0"], "expected a finite number"),
    (["watch", "--port", "70000"], "a port is a whole number 1..65535"),
    (["arm", "--signing-key", "/nonexistent/key"], "--signing-key: no key file /nonexistent/key"),
    (["arm", "--signing-key", "k", "--signing-passphrase", "p"], "not both"),
])
def test_a_bad_argument_is_one_clear_line(argv, says, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    # WHEN a user gives gcs a bad value
    rc = cli.main(argv)
    out = capsys.readouterr()
    # THEN it exits 2 with one line on stderr naming the flag and what it takes, and nothing else
    lines = out.err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and says in lines[0], out.err
    assert "Traceback" not in out.err and "usage:" not in out.err and out.out == ""
    assert list(tmp_path.iterdir()) == []                   # nothing was created (no recording rewritten)


@pytest.mark.parametrize("parser, argv, says", [
    (plant_parser, ["--speed", "0"], "plant: argument --speed"),
    (plant_parser, ["--instance", "-1"], "plant: argument --instance"),
    (fcu_parser, ["--api-port", "0"], "fcu: argument --api-port: a port is a whole number 1..65535"),
    (fcu_parser, ["--stall-ms", "-5"], "fcu: argument --stall-ms"),
])
def test_the_processes_refuse_bad_values_in_one_line_too(parser, argv, says, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        parser().parse_args(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and err[0].startswith(says), err


@pytest.mark.parametrize("prog", ["gcs", "plant", "fcu"])
def test_version(prog, capsys) -> None:
    from importlib import metadata
    parser = {"gcs": cli.build_parser, "plant": plant_parser, "fcu": fcu_parser}[prog]()
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith(f"{prog} {metadata.version('quadarm')} ")


# --- item 5: the client binds the local address of the route to its host --------------------------------------------

def test_the_route_to_a_loopback_host_leaves_from_loopback() -> None:
    remote, local = client.route("127.0.0.2", 14580)
    assert remote == "127.0.0.2" and local.startswith("127.")
    assert client.route("localhost", 14580) == ("127.0.0.1", "127.0.0.1")


def test_the_route_lookup_decides_the_bound_address(monkeypatch) -> None:
    # GIVEN a route lookup that answers as a LAN would (stubbed: the test sends nothing off this machine)
    seen = {}

    class FakeSocket:
        def __init__(self, *a: object) -> None:
            pass

        def connect(self, addr: tuple[str, int]) -> None:
            seen["connect"] = addr

        def getsockname(self) -> tuple[str, int]:
            return ("192.0.2.7", 40000)

        def close(self) -> None:
            pass

    monkeypatch.setattr(client.socket, "socket", FakeSocket)
    monkeypatch.setattr(client.socket, "getaddrinfo", lambda h, p, *a: [(0, 0, 0, "", ("192.0.2.20", p))])
    # THEN the client binds the interface that reaches the host, not loopback (which fails with EINVAL)
    assert client.route("vehicle.lan", 14580) == ("192.0.2.20", "192.0.2.7")
    assert seen["connect"] == ("192.0.2.20", 14580)


def test_an_unknown_host_or_no_route_is_one_clear_error(monkeypatch) -> None:
    with pytest.raises(cli.UserError, match="--host no.such.host.invalid: cannot resolve it"):
        client.route("no.such.host.invalid", 14580)

    def unreachable(self: socket.socket, addr: object) -> None:
        raise OSError(101, "Network is unreachable")

    monkeypatch.setattr(socket.socket, "connect", unreachable)
    with pytest.raises(cli.UserError, match="no route to 127.0.0.9 from this machine"):
        client.route("127.0.0.9", 14580)


# --- item 2: every refusal says the vehicle's reason and what to do -----------------------------------------------

def _reason(outs: list) -> str:
    return next(o.msg.text for o in outs if o.msg.get_type() == "STATUSTEXT")


@pytest.mark.parametrize("refusal, then", [
    (lambda g: arm_disarm(g, [0.0, 0.0], 0.0), "gcs disarm --force"),
    (lambda g: set_actuator(g, [121 / 180, 0.0, math.nan, math.nan, math.nan, math.nan, 0.0], 0.0),
     "gcs send-joints"),
    (lambda g: set_mode(g, [1.0, 6.0, 0.0], 0.0), "gcs send-attitude R P Y --stream --offboard"),
    (lambda g: reboot(g, [1.0, 0, 0, 0, 0, 0, 0], 0.0), "gcs reset --force"),
])
def test_the_fcus_refusals_come_with_what_to_do(refusal, then) -> None:
    # GIVEN the fcu's own ground contract (armed, in flight, no setpoint yet, a plant paired)
    g = Ground(hil_up=True)
    _, outs = refusal(g)
    reason = _reason(outs)
    # WHEN gcs explains the refusal
    text = advice.explain("the command", "DENIED", reason)
    # THEN the user reads the vehicle's reason and the command that does what they wanted
    assert reason in text and then in text, text


def test_a_refusal_without_a_reason_still_says_what_the_result_means() -> None:
    assert "does not implement" in advice.explain("x", "UNSUPPORTED", None)


# --- item 9: cases by name, bad ranges explained, the scenario's own duration, no false alarm on a yaw step --------

DEMO_S = 30.0                  # the demo profile's length (gcs.demo.PROFILE ends there)

def test_cases_by_name_and_range() -> None:
    assert reproduce.parse_cases("stress-payload0, 4-5,demo,4") == ["stress-payload0", "4", "5", "demo"]
    with pytest.raises(cli.UserError, match="runs backwards; did you mean 4-7"):
        reproduce.parse_cases("7-4")
    with pytest.raises(cli.UserError, match="case 8, which does not exist .*1-7"):
        reproduce.parse_cases("1-9")
    with pytest.raises(cli.UserError, match="did you mean stress-payload0"):
        reproduce.parse_cases("stres-payload0")


def test_a_scenario_carries_its_own_duration_used_by_case_and_reproduce(monkeypatch, tmp_path) -> None:
    from gcs import case as gcase
    assert fscen.get("demo").duration_s == DEMO_S and fscen.get("5").duration_s == 20.0
    flown = []

    def fly(case, controller, ports, instance, speed, out, duration_s=None, vs=None, sample=None, stem=None, **kw):
        flown.append(duration_s)
        raise cli.UserError("stop here")

    monkeypatch.setattr(gcase, "fly", fly)
    monkeypatch.setattr(gcase, "ensure_free", lambda args, what: None)
    assert cli.main(["case", "demo", "--out", str(tmp_path)]) == 2
    assert flown == [DEMO_S]
    (tmp_path / "traces").mkdir()
    row = reproduce._fly("demo", "baseline", None, {}, str(tmp_path))
    assert row["duration_s"] == DEMO_S


def test_body_z_against_scipy() -> None:
    from scipy.spatial.transform import Rotation
    e = np.random.default_rng(3).uniform(-3, 3, (50, 3))
    ref = Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix()[:, :, 2]
    assert np.allclose(scoring.body_z(e), ref, atol=1e-12)


# --- item 11: parameters for people ----------------------------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(st.floats(width=32, allow_nan=False, allow_infinity=False))
def test_a_parameter_prints_as_the_shortest_decimal_that_reads_back(v) -> None:
    text = f32_text(v)
    back = struct.unpack("<f", struct.pack("<f", float(text)))[0]
    assert back == v or (v == 0 and back == 0)
    # no longer than numpy's shortest float32 repr (the independent reference)
    ref = np.format_float_positional(np.float32(v), unique=True, trim="-")
    sci = np.format_float_scientific(np.float32(v), unique=True, trim="-")
    def significant(s: str) -> int:
        return len(s.lstrip("-").split("e")[0].replace(".", "").strip("0")) or 1

    assert significant(text) <= min(significant(ref), significant(sci)), (text, ref, sci)


def test_parameter_lines_show_value_unit_and_description() -> None:
    assert f32_text(0.1) == "0.1" and f32_text(90.0) == "90" and f32_text(2.5e-3) == "0.0025"
    line = _param_line("SAF_TILT_MAX", 35.0)
    assert "= 35 deg" in line and BY_NAME["SAF_TILT_MAX"].description in line
    msg = _unknown("SMC_LAMI_R", cli.UserError("SMC_LAMI_R: unknown parameter SMC_LAMI_R"))
    assert "did you mean SMC_LAM1_R" in msg and "gcs param list" in msg


# --- item 12: the trajectory file's named columns and version; table.md renders -----------------------------------

def test_the_trajectory_file_has_named_columns_and_a_version(tmp_path, model) -> None:
    from plant.state import Layout, initial_state
    x = initial_state(model)
    w = TrajectoryWriter(tmp_path / "t.npy", model.n_links, flush_rows=3)
    for k in range(7):
        w.append(k * 2500, x + k, np.full(16, k, dtype=np.float32))
    w.close()
    a = np.load(tmp_path / "t.npy")                          # a user reads it with numpy alone
    lay = Layout(model.n_links)
    assert a.dtype.fields["t_us"][2] == "quadarm-trajectory 2"
    assert np.array_equal(a["t_us"], np.arange(7) * 2500) and np.array_equal(a["q"][4], (x + 4)[lay.q])
    assert np.array_equal(a["quat"][6], (x + 6)[lay.quat]) and np.all(a["controls"][5] == 5)
    tr = read_trajectory(tmp_path / "t.npy")
    assert tr.version == 2 and tr.n_links == model.n_links and np.array_equal(tr.x[3], x + 3)
    old = np.hstack([np.arange(4)[:, None] * 2500.0, np.tile(x, (4, 1)), np.zeros((4, 16))])
    np.save(tmp_path / "v1.npy", old)                        # version 1 files still read
    assert read_trajectory(tmp_path / "v1.npy").version == 1


def test_table_md_header_has_as_many_cells_as_its_separator() -> None:
    run = {"case": 4, "controller": "baseline", "thesis_rms_deg": 3.3648, "rms_deg": 3.0, "rms_axis_deg": [1, 2, 3],
           "joint_rms_deg": [1, 2], "max_err_norm_deg": 9.0}
    head, sep, row = format_table([run], markdown=True).splitlines()
    cells = [len(s.replace("\\|", "").split("|")) for s in (head, sep, row)]
    assert cells[0] == cells[1] == cells[2], cells


# --- item 13: a peer that speaks MAVLink 1 only is named as such ------------------------------------------------------

def test_a_mavlink1_only_vehicle_is_explained() -> None:
    import threading

    from pymavlink.dialects.v20 import common as mav
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(0.1)
    stop = threading.Event()

    def answer() -> None:                       # a vehicle that answers everything with a MAVLink 1 heartbeat
        tx = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        while not stop.is_set():
            try:
                _, addr = peer.recvfrom(2048)
            except TimeoutError:
                continue
            peer.sendto(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(tx, force_mavlink1=True), addr)

    t = threading.Thread(target=answer, daemon=True)
    t.start()
    try:
        with pytest.raises(cli.UserError, match="speaks MAVLink 1 only, and gcs speaks MAVLink 2"):
            client.Vehicle("127.0.0.1", peer.getsockname()[1], 1, timeout=1.0)
    finally:
        stop.set()
        t.join(2)
        peer.close()


# --- item 7: the watch line fits any width ----------------------------------------------------------------------------

@pytest.mark.parametrize("width", [20, 40, 80, 100, 132, 200])
def test_the_watch_block_fits_the_terminal(width) -> None:
    from gcs.watch import layout
    parts = ["LINK LOST   3s", "t   12.3s", "R  +1.0 P  -2.0 Y +30.0°", "alt  10.0m", "STAB ARMED ", "q  +30  -20°",
             "NN on ", "payload held", "v  +0.1  -0.2  +0.0m/s", "ω   +1   -2   +0°/s"]
    lines = layout(parts, width)
    assert 1 <= len(lines) <= 2 and all(len(s) <= width - 1 for s in lines)
    assert lines[0].startswith("LINK LOST"[:width - 1])
    shown = "  ".join(lines)
    kept = [p for p in parts if p in shown]
    assert kept == parts[:len(kept)]                        # what is left out is the least important
    if width >= 80:
        assert "payload held" in shown and "NN on" in shown


# --- item 14: a ground command starts without the flight controller's kernels -----------------------------------


def test_every_subcommand_is_in_the_lazy_table_with_its_own_module() -> None:
    # GIVEN the full parser (every module registered) and the table gcs dispatches by
    full = cli.build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    # THEN they name the same commands, and each command's parser has the flags of its module (not a placeholder)
    assert list(sub.choices) == list(cli.COMMANDS) or set(sub.choices) == set(cli.COMMANDS)
    for name in cli.COMMANDS:
        lazy = cli.build_parser([name])
        lazy_sub = next(a for a in lazy._actions if a.dest == "command")
        flags = {o for a in lazy_sub.choices[name]._actions for o in a.option_strings}
        assert flags == {o for a in sub.choices[name]._actions for o in a.option_strings}, name


@pytest.mark.parametrize("argv", [["--help"], ["send-attitude", "--help"], ["param", "--help"],
                                  ["watch", "--help"], ["arm", "--help"]])
def test_a_ground_command_imports_neither_numba_nor_numpy_nor_rerun(argv, procs) -> None:
    import sys
    code = (f"import sys\nfrom gcs import cli\ntry:\n    cli.main({argv!r})\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numba', 'numpy', 'rerun', 'fcu.kernels') if m in sys.modules))")
    r = procs.run([sys.executable, "-c", code], timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"


@settings(max_examples=500, deadline=None)
@given(st.floats(allow_nan=False))
def test_f32_is_numpys_float32_rounding_beyond_its_range_too(v) -> None:
    from fcu.params import f32
    with np.errstate(over="ignore"):
        assert f32(v) == float(np.float32(v))
