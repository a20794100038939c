"""Checks of a `gcs` command line that need no numerical stack: a busy port, an unknown case, a missing file.

`gcs.__main__` runs `check` before the command's module is imported (numpy, numba and rerun take seconds to
load on a busy machine), so these mistakes are refused at once. The command checks the same again when it runs:
a line this module cannot read for sure (an option it does not know, --help) is left to the command.
"""

from __future__ import annotations

import argparse
import re
import socket
from pathlib import Path
from typing import NoReturn

from fcu.ground.contract import GCS_REMOTE, Ports
from plant.runtime import args as argtypes
from plant.suggest import did_you_mean

#: The shipped scenarios' names, in `plant.scenario_file.shipped_names()`'s order (a test keeps the two equal).
SHIPPED: tuple[str, ...] = ("1", "2", "3", "4", "5", "6", "7", "payload", "stress-10xd2", "stress-dstep",
                            "stress-dstep2", "stress-payload0", "demo", "free")
#: `gcs reproduce --cases` names (`fcu.scenarios.NAMES`: every shipped one but "free").
CASE_NAMES: tuple[str, ...] = tuple(n for n in SHIPPED if n != "free")


def busy_ports(ports: Ports, host: str = "127.0.0.1") -> list[tuple[int, str]]:
    """The ports a pair binds (plant HIL, fcu ground-tool, fcu API) that something else holds, with their roles."""
    busy = []
    for port, role in ((ports.hil, "the plant's HIL port"), (ports.gcs, "the fcu's ground-tool port"),
                       (ports.api, "the fcu's API port")):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind((host, port))
        except OSError:
            busy.append((port, role))
        finally:
            s.close()
    return busy


def free_instance(start: int, tries: int = 64) -> int | None:
    """The first instance from start whose default ports are all free, or None within tries."""
    for n in range(start, min(start + tries, argtypes.MAX_INSTANCE + 1)):
        if not busy_ports(Ports.of(n)):
            return n
    return None


def ports_of(args: argparse.Namespace) -> Ports:
    """The ports of `--instance N` (PX4's -i: +N on all but 14550), each overridden by its own flag."""
    d = Ports.of(args.instance)
    return Ports(args.hil_port or d.hil, args.gcs_port or d.gcs, args.api_port or d.api,
                 args.api_remote or d.api_remote, args.gcs_remote)


def busy_message(args: argparse.Namespace, command: str) -> str | None:
    """Why the pair of `args` cannot start (a port in use, named, with a free --instance), or None."""
    busy = busy_ports(ports_of(args))
    if not busy:
        return None
    port, role = busy[0]
    n = free_instance(args.instance + 1)
    tip = (f"use --instance {n} (its ports are free), or " if n is not None else "") + "stop the vehicle there"
    why = "its plant and fcu could not start there" if command == "gcs sitl" else \
        f"{command} flies only a vehicle it starts itself"
    return (f"UDP port {port} ({role} of instance {args.instance}) is in use — another vehicle (a `gcs sitl`?) "
            f"runs there, and {why}; {tip}")


def scenario_message(name_or_path: str) -> str | None:
    """Why a FILE argument names no scenario (`plant.scenario_file.resolve`'s words), or None if it may."""
    key = name_or_path[4:] if name_or_path.startswith("case") and name_or_path[4:].isdigit() else name_or_path
    if key in SHIPPED or Path(name_or_path).is_file():
        return None
    p = Path(name_or_path)
    what = "no such file" if (p.suffix or len(p.parts) > 1) else "neither a shipped scenario nor a file"
    return f"{name_or_path}: {what}; shipped scenarios: {', '.join(SHIPPED)}"


def cases_message(spec: str) -> str | None:
    """Why `--cases SPEC` names an unknown case (`gcs.reproduce.parse_cases`' words), or None (ranges and the rest
    are the command's to check)."""
    for part in (p.strip() for p in spec.split(",")):
        if not part or part in CASE_NAMES or re.fullmatch(r"(\d+)\s*-\s*(\d+)", part):
            continue
        hint = did_you_mean(part, list(CASE_NAMES), n=3)
        return (f"--cases: unknown case {part!r}" + (f" ({hint})" if hint else "")
                + f"; the cases: {', '.join(CASE_NAMES)}, and ranges like 1-7")
    return None


def _pair_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--instance", type=argtypes.instance, default=0)
    for flag in ("--hil-port", "--gcs-port", "--api-port", "--api-remote"):
        p.add_argument(flag, type=argtypes.port, default=None)
    p.add_argument("--gcs-remote", type=argtypes.port, default=GCS_REMOTE)


def _sink_flags(p: argparse.ArgumentParser) -> None:
    for flag in ("--rrd", "--connect", "--recording-id"):
        p.add_argument(flag)
    p.add_argument("--web-port", type=int)
    for flag in ("--viewer", "--web"):
        p.add_argument(flag, action="store_true")


class _Unsure(Exception):
    """The light parser cannot read the line for sure: the command's own parser will."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise _Unsure(message)


def _parser(command: str) -> argparse.ArgumentParser:
    """What of `command`'s options this module reads; each as the command declares it (a test checks)."""
    p = _Parser(prog=f"gcs {command}", add_help=False, exit_on_error=False, allow_abbrev=False)
    if command in ("run", "case"):
        p.add_argument("file")
        p.add_argument("--sample", type=argtypes.sample)
        p.add_argument("--duration", type=argtypes.positive_seconds)
        p.add_argument("--json")
        p.add_argument("--out")
    if command in ("demo", "case", "sitl"):
        _pair_flags(p)
        p.add_argument("--speed", type=argtypes.speed_text)
        p.add_argument("--controller")
    if command == "run":
        p.add_argument("--controller")
        p.add_argument("--no-figures", action="store_true")
    if command == "case":
        p.add_argument("--keep-logs", action="store_true")
    if command == "demo":
        for flag in ("--tlog", "--realism", "--signing-key", "--signing-passphrase", "--log-dir"):
            p.add_argument(flag)
        p.add_argument("--keep-logs", action="store_true")
    if command == "sitl":
        for flag in ("--scenario", "--realism", "--tlog", "--signing-key", "--signing-passphrase"):
            p.add_argument(flag)
        p.add_argument("--sample", type=argtypes.sample)
        p.add_argument("--on-ground", action="store_true")
    if command == "reproduce":
        for flag in ("--cases", "--out", "--json"):
            p.add_argument(flag)
        p.add_argument("--duration", type=argtypes.positive_seconds)
        p.add_argument("--jobs", type=int)
        p.add_argument("--param", action="append")
        for flag in ("--no-figures", "--no-robust", "--quiet"):
            p.add_argument(flag, action="store_true")
    _sink_flags(p)
    return p


CHECKED = ("demo", "case", "run", "sitl", "reproduce")


def check(argv: list[str]) -> str | None:
    """The one-line refusal of a command line these checks can judge without the numerical stack, or None.

    An unknown option or argument is refused in the command's parser's words (the light parser has every option
    the command declares; a test checks both ways). None when the line is not certain to be read right here
    (--help, a value the light parser cannot judge): the command then parses and checks it itself.
    """
    if not argv or argv[0] not in CHECKED or any(a in ("-h", "--help", "--version") for a in argv):
        return None
    command = argv[0]
    try:
        args, rest = _parser(command).parse_known_args(argv[1:])
    except argparse.ArgumentError as exc:        # a value its option's type refuses: the command's own words
        typed = exc.argument_name is not None and "invalid choice" not in str(exc)
        return f"gcs {command}: {exc} (see `gcs {command} --help`)" if typed else None
    except (_Unsure, SystemExit, ValueError, TypeError):
        return None
    if rest:                                     # the light parser has every option of the command (tested)
        flags = [o for a in _parser(command)._actions for o in a.option_strings if o.startswith("--")]
        bad = next((e.split("=")[0] for e in rest if e.startswith("-")), None)
        if any(e.startswith("--") and any(f.startswith(e.split("=")[0]) for f in flags) for e in rest):
            return None                          # an abbreviation, which the command's parser takes
        hint = did_you_mean(bad, [*flags, "--help"]) if bad is not None else ""
        return (f"gcs {command}: unrecognized arguments: {' '.join(rest)}" + (f"; {hint}" if hint else "")
                + f" (see `gcs {command} --help`)")
    why = None
    if command in ("run", "case"):
        why = scenario_message(args.file)
    elif command == "sitl" and args.scenario is not None:
        why = scenario_message(args.scenario)
    elif command == "reproduce" and args.cases is not None:
        why = cases_message(args.cases)
    if why is None and command in ("demo", "case", "sitl"):
        what = f"gcs case {args.file}" if command == "case" else f"gcs {command}"
        why = busy_message(args, what)
    return None if why is None else f"gcs {command}: {why}"
