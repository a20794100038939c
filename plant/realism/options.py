"""The plant's realism options on its command line: the flags, their conversion to `Realism` (one-line errors with
the fix), and the line the plant says at start-up."""

from __future__ import annotations

import argparse
import math

from plant.realism import faults as rfaults
from plant.realism import wind as rwind
from plant.realism.config import DT_US as REALISM_DT_US
from plant.realism.config import Realism
from plant.runtime import args as argtypes

#: The plant scenario of a flight from a ground tool (`gcs sitl`, `gcs demo`, a plain `plant`): realism on by
#: default there; every other named scenario is a scripted experiment, realism off unless asked.
GROUND_TOOL_SCENARIO = "free"
TURBULENCE = ("on", "off", *[k for k in rwind.W20_LEVELS if k != "none"])


def add_realism_flags(p: argparse.ArgumentParser) -> None:
    """The realism switch and its main knobs (`plant.realism`), in one group of the plant's command line."""
    d = rwind.WindParams()
    g = p.add_argument_group("plant realism (drag, wind, sensor noise, rotor faults; README: Plant realism)")
    g.add_argument("--realism", type=argtypes.on_off, default=None, metavar="on|off",
                   help="every realism option at once (default: on for a flight from a ground tool, the free "
                        "scenario; off for a named scenario, a scripted experiment)")
    g.add_argument("--seed", type=argtypes.seed, default=0,
                   help="seed of the realism's random draws (sensor noise, turbulence; default 0): the same seed "
                        "flies the same numbers on every path")
    g.add_argument("--drag", type=argtypes.on_off, default=True, metavar="on|off",
                   help="body and rotor drag (default on; the wind acts through it)")
    g.add_argument("--wind", type=argtypes.finite, nargs=3, default=None, metavar=("N", "E", "D"),
                   help="steady wind: the air's velocity in world NED, m/s, where it blows to (default "
                        f"{' '.join(f'{v:g}' for v in d.steady_ned)}: {abs(d.steady_ned[1]):g} m/s toward the east)")
    g.add_argument("--turbulence", choices=TURBULENCE, default="on",
                   help="Dryden turbulence (MIL-F-8785C low altitude): on = intensity of the steady wind's "
                        "speed taken as the 20 ft wind W20 (default); light, moderate, severe = W20 of 15, 30, "
                        "45 kt; off")
    g.add_argument("--noise", type=argtypes.on_off, default=True, metavar="on|off",
                   help="sensor errors on what the fcu reads: gyro, accelerometer, attitude estimate, baro "
                        "altitude, vertical velocity (default on)")
    g.add_argument("--rotor-fault", nargs=3, action="append", default=None, metavar=("ROTOR", "T", "ETA"),
                   help="rotor ROTOR (1 front, 2 right, 3 back, 4 left) at efficiency ETA (0..1; 'stop': stopped) "
                        "from T s of simulated time; once per rotor")
    g.add_argument("--actuator-delay-ms", type=float, default=0.0, metavar="MS",
                   help=f"extra delay of every rotor command from t = 0 (ms, in {REALISM_DT_US / 1000:g} ms steps, "
                        f"at most {rfaults.DELAY_MAX * REALISM_DT_US / 1000:g}; default 0)")


def _fault(spec: list[str], delay_steps: int) -> rfaults.RotorFault:
    rotor, t, eta = spec
    try:
        r, t_s = int(rotor), float(t)
        stopped = eta.strip().lower() == "stop"
        e = 0.0 if stopped else float(eta)
        return rfaults.RotorFault(r, t_s, eta=e, stopped=stopped, delay_steps=delay_steps, delay_from=0.0)
    except ValueError as exc:
        raise SystemExit(f"plant: --rotor-fault {' '.join(spec)}: {exc} (ROTOR 1..4, T >= 0 s, ETA 0..1 or stop)"
                         ) from None


def realism_from_args(args: argparse.Namespace, scenario: str) -> Realism:
    """The realism options of the command line for a flight of `scenario` (SystemExit with the fix if wrong)."""
    on = args.realism if args.realism is not None else scenario == GROUND_TOOL_SCENARIO
    knobs = [f for f, v in (("--wind", args.wind), ("--rotor-fault", args.rotor_fault),
                            ("--actuator-delay-ms", args.actuator_delay_ms or None)) if v is not None]
    if not on:
        if knobs:
            why = "--realism off" if args.realism is not None else f"scenario {scenario} (a scripted experiment)"
            raise SystemExit(f"plant: {knobs[0]} needs the realism on ({why} flies without it): add --realism on")
        return Realism()
    ms = args.actuator_delay_ms
    steps = round(ms * 1000 / REALISM_DT_US) if math.isfinite(ms) else -1
    if not 0 <= steps <= rfaults.DELAY_MAX:
        raise SystemExit(f"plant: --actuator-delay-ms {ms:g}: give 0..{rfaults.DELAY_MAX * REALISM_DT_US / 1000:g}")
    faults = {f.rotor: f for f in (_fault(s, steps) for s in args.rotor_fault or [])}
    if len(faults) != len(args.rotor_fault or []):
        raise SystemExit("plant: --rotor-fault: one fault per rotor")
    if steps:
        for i in range(1, 5):
            faults.setdefault(i, rfaults.RotorFault(i, 0.0, delay_steps=steps))
    wp = rwind.WindParams()
    steady = tuple(args.wind) if args.wind is not None else wp.steady_ned
    if args.turbulence == "on":
        w20 = math.hypot(steady[0], steady[1])           # the typed (horizontal) wind as the 20 ft wind
    elif args.turbulence == "off":
        w20 = 0.0
    else:
        w20 = rwind.W20_LEVELS[args.turbulence]
    try:
        wind = rwind.WindParams(steady_ned=steady, W20=w20)
    except ValueError as exc:
        raise SystemExit(f"plant: --wind: {exc}") from None
    return Realism(enabled=True, drag=args.drag, wind=True, wind_params=wind, noise=args.noise,
                   faults=tuple(faults[i] for i in sorted(faults)))


def describe_realism(r: Realism, seed: int) -> str:
    """One line: what of the realism is on (the plant says it at start-up)."""
    if not r.enabled:
        return "realism off (the thesis' clean plant)"
    w = r.wind_params
    parts = ["drag" if r.drag else "no drag",
             f"wind {' '.join(f'{v:g}' for v in w.steady_ned)} m/s NED"
             + (f" + Dryden turbulence (W20 {w.W20:.1f} m/s)" if w.W20 > 0 else ", no turbulence"),
             "sensor noise" if r.noise else "no sensor noise"]
    for f in r.faults:
        what = ("stopped" if f.stopped else f"efficiency {f.eta:g}" if f.eta < 1 else "") + \
            (f" from {f.t_start:g} s" if f.stopped or f.eta < 1 else "")
        if f.delay_steps:
            what += f"{', ' if what else ''}delay {f.delay_steps * REALISM_DT_US / 1000:g} ms from {f.delay_start:g} s"
        parts.append(f"rotor {f.rotor} {what}")
    return "realism on: " + ", ".join(parts) + f"; seed {seed}"
