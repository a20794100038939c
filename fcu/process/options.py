"""The fcu process's command line (`build_parser`) and the values that need more than a type: the scenario flown
and its parameters, the plant's address."""

from __future__ import annotations

import argparse

from fcu import scenarios
from fcu.ground import signing
from fcu.ground.contract import GCS_REMOTE
from plant.runtime import args as argtypes
from plant.runtime import recording
from plant.runtime.link import Address


def scenario_params(args: argparse.Namespace) -> tuple[scenarios.FlightScenario | None, dict[str, float]]:
    """The scenario flown (--scenario, --sample) and the parameters it sets, or None and --controller's."""
    if args.sample is not None and not args.scenario:
        raise SystemExit("fcu: --sample K draws from a scenario file: give --scenario FILE too")
    if not args.scenario:
        return None, scenarios.controller_params(args.controller) if args.controller else {}
    try:
        sc = scenarios.load(args.scenario, args.sample)
        return sc, sc.params(args.controller or sc.controllers[0])
    except ValueError as exc:                       # a ScenarioError: one line naming the file and the key
        raise SystemExit(f"fcu: --scenario: {exc}") from None


def address(s: str) -> Address:
    """--plant HOST:PORT (HOST empty: 127.0.0.1)."""
    host, _, port = s.rpartition(":")
    return host or "127.0.0.1", int(port)


def build_parser() -> argparse.ArgumentParser:
    """The `fcu` command line."""
    p = argtypes.Parser(prog="fcu", description="quadarm fcu: the thesis' adaptive sliding-mode attitude "
                                "controller, in lockstep with the plant, with PX4-like ground links.")
    p.add_argument("--instance", type=argtypes.instance, default=0,
                   help="PX4-style instance N: ports + N, system id 1 + N")
    p.add_argument("--plant", default=None, help="the plant's HIL address HOST:PORT (default 127.0.0.1:4560+N)")
    p.add_argument("--gcs-port", type=argtypes.port, default=None, help="ground-tool port to bind (default 18570+N)")
    p.add_argument("--gcs-remote", type=argtypes.port, default=GCS_REMOTE,
                   help="ground-tool remote port (default 14550)")
    p.add_argument("--api-port", type=argtypes.port, default=None, help="API port to bind (default 14580+N)")
    p.add_argument("--api-remote", type=argtypes.port, default=None, help="API remote port (default 14540+N)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default loopback)")
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="fly the command profile of a shipped scenario (1..7, payload, demo, ...) or of a scenario "
                   "file, with its parameters (refuses ground commands that change state)")
    p.add_argument("--sample", type=argtypes.sample, default=None, metavar="K",
                   help="with --scenario: fly draw K of the file's distributions (default: the nominal flight)")
    p.add_argument("--controller", choices=scenarios.CONTROLLERS, default=None,
                   help="which controller flies: sets its parameters at start-up, after --params (default: the "
                        "parameter defaults, NN_ENABLE 0; with --scenario: the scenario's first; robust, the robust "
                        "law, flies any scenario)")
    p.add_argument("--params", default=None, help="load parameters from this file at start-up")
    p.add_argument("--on-ground", action="store_true", help="start disarmed (the plant starts on the ground)")
    p.add_argument("--stall-ms", type=argtypes.positive_ms, default=500.0, help="stall timeout, wall ms (default 500)")
    p.add_argument("--status-s", type=argtypes.period_seconds, default=5.0,
                   help="status line period, wall s (0: never)")
    p.add_argument("--speed", type=argtypes.parse_speed, default=1.0,
                   help="the plant's --speed (1, N or max; default 1): below 0.9 of it for 5 s the fcu says the "
                        "vehicle runs behind (console and STATUSTEXT), and again when it is back above 0.95")
    p.add_argument("--summary", default=None, help="write the exit summary as JSON to this file")
    signing.add_flags(p, " on both ground links (unsigned frames other than HEARTBEAT, RADIO_STATUS, "
                      "ADSB_VEHICLE, COLLISION are refused)")
    p.add_argument("--tlog", default=None, metavar="FILE",
                   help="record every MAVLink frame the fcu receives and sends, on every link, to this .tlog")
    recording.add_flags(p)
    argtypes.add_version(p)
    return p
