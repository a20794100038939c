"""The plant's realism flags: on for a ground tool's flight, off for a scripted one, the knobs, the refusals."""

from __future__ import annotations

import math

import pytest

from plant.process.cli import build_parser
from plant.realism import faults, wind
from plant.realism.config import Realism
from plant.realism.options import describe_realism, realism_from_args


def realism(*argv: str, scenario: str | None = None) -> Realism:
    args = build_parser().parse_args([*argv] + (["--scenario", scenario] if scenario else []))
    return realism_from_args(args, args.scenario or "free")


def test_on_for_a_ground_tool_off_for_a_scripted_flight() -> None:
    # GIVEN a plain plant (what gcs sitl and gcs demo start: the free scenario) and named scenarios
    on = realism()
    # THEN the plain plant flies the default realism: drag, 2 m/s toward the east with its turbulence, noise
    assert on == Realism(enabled=True)
    assert on.wind_params.steady_ned == (0.0, 2.0, 0.0) and on.wind_params.W20 == 2.0 and on.faults == ()
    # AND every named scenario (gcs case, the thesis' cases, the demo replay) flies the thesis' clean plant
    for sc in ("1", "5", "payload", "demo", "stress-dstep"):
        assert realism(scenario=sc) == Realism()
    # AND --realism says otherwise either way
    assert realism("--realism", "off") == Realism()
    assert realism("--realism", "on", scenario="5").enabled


def test_the_knobs() -> None:
    r = realism("--wind", "3", "-4", "0.5", "--turbulence", "on", "--noise", "off", "--drag", "on", "--seed", "9")
    assert r.enabled and r.drag and not r.noise and r.wind_params.steady_ned == (3.0, -4.0, 0.5)
    assert r.wind_params.W20 == pytest.approx(5.0)             # the typed horizontal wind as the 20 ft wind
    assert realism("--turbulence", "off").wind_params.W20 == 0.0
    assert realism("--turbulence", "severe").wind_params.W20 == pytest.approx(wind.W20_LEVELS["severe"])
    assert build_parser().parse_args(["--seed", "9"]).seed == 9
    # rotor faults and the actuator delay (every rotor, from t = 0; a faulted rotor keeps its delay from 0)
    r = realism("--rotor-fault", "3", "5", "0.8", "--rotor-fault", "1", "2.5", "stop", "--actuator-delay-ms", "10")
    f = {x.rotor: x for x in r.faults}
    assert f[3] == faults.RotorFault(3, 5.0, eta=0.8, delay_steps=4, delay_from=0.0)
    assert f[1].stopped and f[1].t_start == 2.5 and f[1].eta == 0.0 and f[1].delay_steps == 4
    assert f[2] == faults.RotorFault(2, 0.0, delay_steps=4) and f[4].delay_steps == 4
    assert realism("--rotor-fault", "2", "1", "0.5").faults == (faults.RotorFault(2, 1.0, eta=0.5, delay_from=0.0),)


@pytest.mark.parametrize("argv, says", [
    (["--scenario", "5", "--wind", "0", "3", "0"], "--wind needs the realism on (scenario 5"),
    (["--realism", "off", "--rotor-fault", "1", "2", "0.5"], "--rotor-fault needs the realism on (--realism off"),
    (["--rotor-fault", "5", "2", "0.5"], "ROTOR 1..4"),
    (["--rotor-fault", "1", "2", "1.5"], "eta must be in [0, 1]"),
    (["--rotor-fault", "1", "2", "0.5", "--rotor-fault", "1", "3", "0.5"], "one fault per rotor"),
    (["--actuator-delay-ms", "200"], "--actuator-delay-ms 200"),
])
def test_refusals_name_the_fix(argv: list[str], says: str) -> None:
    args = build_parser().parse_args(argv)
    with pytest.raises(SystemExit) as exc:
        realism_from_args(args, args.scenario or "free")
    assert says in str(exc.value)


@pytest.mark.parametrize("argv, says", [(["--realism", "maybe"], "expected on or off"),
                                        (["--seed", "-1"], "a seed is a whole number"),
                                        (["--wind", "1", "nan", "0"], "expected a finite number"),
                                        (["--turbulence", "gale"], "unknown choice 'gale'")])
def test_bad_values_are_usage_errors(capsys, argv: list[str], says: str) -> None:
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(argv)
    assert exc.value.code == 2 and says in capsys.readouterr().err


def test_start_up_line() -> None:
    assert describe_realism(Realism(), 0) == "realism off (the thesis' clean plant)"
    line = describe_realism(realism("--rotor-fault", "2", "4", "0.7", "--actuator-delay-ms", "5"), 3)
    assert line.startswith("realism on: drag, wind 0 2 0 m/s NED + Dryden turbulence (W20 2.0 m/s), sensor noise")
    assert "rotor 2 efficiency 0.7 from 4 s, delay 5 ms from 0 s" in line and line.endswith("; seed 3")
    assert math.isfinite(float(line.split("W20 ")[1].split(" ")[0]))
