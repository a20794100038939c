"""The fcu process's command-line values that need more than a type: the scenario flown and its parameters, the
plant's address."""

from __future__ import annotations

import argparse

from fcu import scenarios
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
