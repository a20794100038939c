"""What a new user is told: did-you-mean for commands, flags and choices, angles refused as such, parameter files
and values in one clear line (each before any vehicle is asked)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from fcu import params as fparams
from fcu import scenarios as fscen
from gcs import cli, reproduce
from gcs.commands import _param_line
from plant import suggest

ROOT = Path(__file__).resolve().parents[2]


def _err(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert cli.main(argv) == 2
    out = capsys.readouterr()
    assert "Traceback" not in out.out + out.err
    lines = [ln for ln in out.err.splitlines() if ln.strip()]
    assert len(lines) == 1, out.err
    return lines[0]


# --- did-you-mean: one helper, commands, flags, choices ------------------------------------------------------------

def test_one_did_you_mean_helper_for_the_whole_codebase() -> None:
    users = sorted(str(p.relative_to(ROOT)) for pkg in ("plant", "fcu", "gcs") for p in (ROOT / pkg).rglob("*.py")
                   if "difflib" in {n.name for node in ast.walk(ast.parse(p.read_text()))
                                    if isinstance(node, ast.Import) for n in node.names}
                   | {node.module for node in ast.walk(ast.parse(p.read_text()))
                      if isinstance(node, ast.ImportFrom)})
    assert users == ["plant/suggest.py"]


def test_the_helper_ignores_case_and_suggests_nothing_unrelated() -> None:
    assert suggest.close("OFFBOARD", ["stabilized", "offboard"]) == ["offboard"]
    assert suggest.close("adaptve", fscen.CONTROLLERS) == ["adaptive"]
    assert suggest.did_you_mean("zzz", fscen.CONTROLLERS) == ""
    assert suggest.did_you_mean("stres-payload0", fscen.NAMES, n=3) == "did you mean stress-payload0 or payload?"


def test_a_mistyped_command_gets_a_did_you_mean(capsys) -> None:
    line = _err(["send-atitude", "1", "2", "3"], capsys)
    assert "unknown command 'send-atitude'; did you mean send-attitude?" in line


def test_a_mistyped_flag_points_at_its_own_commands_help(capsys) -> None:
    line = _err(["send-attitude", "1", "2", "3", "--trust", "0.3"], capsys)
    assert line.startswith("gcs send-attitude: unrecognized arguments: --trust 0.3; did you mean --thrust?")
    assert "(see `gcs send-attitude --help`)" in line


def test_a_mistyped_choice_gets_a_did_you_mean(capsys) -> None:
    line = _err(["run", "5", "--controller", "adaptve"], capsys)
    assert "unknown choice 'adaptve'; did you mean adaptive?" in line and "gcs run --help" in line


def test_mode_names_are_case_insensitive() -> None:
    for typed in ("OFFBOARD", "Offboard", "offboard"):
        assert cli.build_parser(["mode", typed]).parse_args(["mode", typed]).mode == "offboard"


# --- a controller flies any file --------------------------------------------------------------------------------

def test_any_registered_controller_flies_any_file(monkeypatch, tmp_path, capsys) -> None:
    from gcs import sim
    flown = []

    def fake_run(s, controller, duration=None, params=None):
        flown.append(controller)
        raise cli.UserError("stop here")

    monkeypatch.setattr(sim, "run", fake_run)
    assert "robust" not in fscen.get("5").controllers
    assert cli.main(["run", "5", "--controller", "robust", "--out", str(tmp_path)]) == 2
    assert flown == ["robust"] and "flies baseline, adaptive" not in capsys.readouterr().err
    # and the fcu's half gives every registered controller its parameters on a file that does not list it
    fs = fscen.get("1")
    for c in fscen.CONTROLLERS:
        assert fs.params(c)["CTL_MODE"] == fscen.controller_params(c)["CTL_MODE"]
    with pytest.raises(ValueError, match="did you mean adaptive"):
        fs.params("adaptve")


# --- angles refused as such ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["400", "0", "0"], "roll must be within ±180 deg, got 400"),
    (["0", "91", "0"], "pitch must be within ±90 deg, got 91"),
    (["0", "0", "-181"], "yaw must be within ±180 deg, got -181"),
])
def test_send_attitude_refuses_angles_out_of_range(argv, words, capsys) -> None:
    line = _err(["send-attitude", *argv, "--port", "9"], capsys)
    assert words in line and "SAF_TILT_MAX" not in line


# --- parameter files and values ------------------------------------------------------------------------------------

def test_param_save_to_a_missing_folder_is_one_line(tmp_path, capsys) -> None:
    line = _err(["param", "save", str(tmp_path / "nope" / "p.txt"), "--port", "9"], capsys)
    assert line == (f"gcs param: cannot save to {tmp_path / 'nope' / 'p.txt'}: the folder {tmp_path / 'nope'} does "
                    "not exist (create it first, or save elsewhere)")


def test_param_load_of_a_missing_file_is_one_line(tmp_path, capsys) -> None:
    line = _err(["param", "load", str(tmp_path / "p.txt"), "--port", "9"], capsys)
    assert line == f"gcs param: cannot load {tmp_path / 'p.txt'}: no such file (`gcs param save FILE` writes one)"
    assert "Errno" not in line


def test_a_refused_value_has_no_stray_unit_and_angles_show_degrees() -> None:
    with pytest.raises(ValueError) as e:
        fparams.validate("SMC_EPS", 0)
    assert str(e.value) == "SMC_EPS: 0 is out of range [0.0001, 10]"
    with pytest.raises(ValueError) as e:
        fparams.validate("ARM_QMAX", 4)
    assert str(e.value) == "ARM_QMAX: 4 is out of range [0, 3.14159] rad" and len(str(e.value)) <= 50   # STATUSTEXT
    assert fparams.span(fparams.BY_NAME["ARM_QMAX"]) == "[0, 3.14159] rad (0° to 180°)"
    assert "= 2.0943952 rad (120°)" in _param_line("ARM_QMAX", fparams.BY_NAME["ARM_QMAX"].default)
    assert "= 0.2617994 rad (15°)" in _param_line("NN_SUP_E_MAX", fparams.BY_NAME["NN_SUP_E_MAX"].default)
    assert "= 35 deg" in _param_line("SAF_TILT_MAX", 35.0)


def test_a_refused_angle_parameter_is_explained_in_degrees(monkeypatch, capsys) -> None:
    from gcs import commands

    class FakeVehicle:                               # the vehicle's answers as gcs.client.Vehicle returns them
        sysid, reason = 1, None

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def param_set(self, name, value):
            return fparams.f32(fparams.BY_NAME[name].default), "ARM_QMAX: 4 is out of range [0, 3.14159] rad"

    monkeypatch.setattr(commands, "connect", lambda args: FakeVehicle())
    line = _err(["param", "set", "arm_qmax", "4"], capsys)
    assert "(in force: ARM_QMAX = 2.0943952 rad (120°); it takes [0, 3.14159] rad (0° to 180°))" in line


def test_an_unknown_case_reads_as_one_sentence() -> None:
    with pytest.raises(cli.UserError) as e:
        reproduce.parse_cases("stres-payload0")
    msg = str(e.value)
    assert msg.startswith("--cases: unknown case 'stres-payload0' (did you mean stress-payload0 or payload?); the "
                          "cases: 1,")
    assert "?;" not in msg
