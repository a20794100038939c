"""Command-line pieces every shell shares (plant, fcu, gcs): argument types and a parser whose errors are one line."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from plant.suggest import did_you_mean

RECORDING_ID_ENV = "QUADARM_RECORDING_ID"  # how a parent passes the run's recording id to its children

#: The highest port any process binds is 18570 + N (the fcu's ground-tool port), so N <= 65535 - 18570.
MAX_INSTANCE = 65535 - 18570


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line naming the fix (`--help` still prints the usage), with a
    did-you-mean for a mistyped command, choice or flag (`plant.suggest`), the flag's own subcommand named."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see `{self.prog} --help`)\n")

    def _check_value(self, action: argparse.Action, value: object) -> None:
        if action.choices is not None and value not in action.choices and isinstance(value, str):
            choices = [str(c) for c in action.choices]
            hint = did_you_mean(value, choices)
            what = "command" if isinstance(action, argparse._SubParsersAction) else "choice"
            raise argparse.ArgumentError(action, f"unknown {what} {value!r}" + (f"; {hint}" if hint else "")
                                         + f" (one of: {', '.join(choices)})")
        super()._check_value(action, value)

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None) -> tuple[argparse.Namespace, list[str]]:
        ns, extras = super().parse_known_args(args, namespace)
        if extras and getattr(self, "_strict", False):
            self._owner(ns).unknown(extras)
        return ns, extras

    def parse_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                   namespace: argparse.Namespace | None = None) -> argparse.Namespace:
        self._strict = True
        try:
            ns, _ = self.parse_known_args(args, namespace)
        finally:
            self._strict = False
        return ns

    def _owner(self, ns: argparse.Namespace) -> Parser:
        """The (sub)parser the command line reached: its flags are the ones an unknown flag was meant to be."""
        for a in self._actions:
            if isinstance(a, argparse._SubParsersAction):
                sub = a.choices.get(getattr(ns, a.dest, None) or "")
                if isinstance(sub, Parser):
                    return sub._owner(ns)
        return self

    def unknown(self, extras: list[str]) -> NoReturn:
        """Unrecognized arguments: named, with the closest flag of this (sub)command for the first unknown flag."""
        flags = [s for a in self._actions for s in a.option_strings if s.startswith("--")]
        bad = next((e.split("=")[0] for e in extras if e.startswith("-")), None)
        hint = did_you_mean(bad, flags) if bad is not None else ""
        self.error(f"unrecognized arguments: {' '.join(extras)}" + (f"; {hint}" if hint else ""))


def version_string(prog: str) -> str:
    """`PROG VERSION` of the installed quadarm distribution (or `unknown` from a source tree not installed)."""
    from importlib import metadata
    try:
        v = metadata.version("quadarm")
    except metadata.PackageNotFoundError:
        v = "unknown (not installed)"
    return f"{prog} {v} (python {sys.version.split()[0]})"


class _Version(argparse.Action):
    """`--version`: the installed version, looked up only when asked (importlib.metadata costs ~40 ms)."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS, **kw: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        print(version_string(parser.prog))
        parser.exit()


def add_version(p: argparse.ArgumentParser) -> None:
    """`--version` on a command."""
    p.add_argument("--version", action=_Version)


def _number(s: str, what: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}, got {s!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{what}, got {s!r}")
    return v


def parse_speed(s: str) -> float:
    """`--speed`: 1, N (times real time) or max (as fast as the pair goes: returns inf)."""
    if s.strip().lower() == "max":
        return math.inf
    v = _number(s, "speed must be a positive number or 'max'")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"speed must be a positive number or 'max', got {s!r}")
    return v


def speed_text(s: str) -> str:
    """`--speed` of a command that passes it on to the plant: checked here (`parse_speed`), kept as text."""
    parse_speed(s)
    return s.strip().lower()


def instance(s: str) -> int:
    """`--instance N`: a whole number 0..MAX_INSTANCE (every port + N must stay a port)."""
    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"an instance is a whole number 0..{MAX_INSTANCE}, got {s!r}") from None
    if not 0 <= n <= MAX_INSTANCE:
        raise argparse.ArgumentTypeError(f"an instance is a whole number 0..{MAX_INSTANCE} (its ports are the "
                                         f"defaults + N), got {n}")
    return n


def sample(s: str) -> int:
    """`--sample K`: which draw of a scenario file's distributions, a whole number >= 0 (without it: the nominal)."""
    try:
        k = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a sample is a whole number >= 0, got {s!r}") from None
    if not 0 <= k < 2 ** 63:
        raise argparse.ArgumentTypeError(f"a sample is a whole number >= 0 (below 2^63), got {k}")
    return k


def positive_int(s: str) -> int:
    """A whole number >= 1 (a count)."""
    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {s!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {n}")
    return n


def port(s: str) -> int:
    """A UDP port 1..65535."""
    try:
        p = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a port is a whole number 1..65535, got {s!r}") from None
    if not 1 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"a port is a whole number 1..65535, got {p}")
    return p


def positive_seconds(s: str) -> float:
    """A positive, finite number of seconds."""
    v = _number(s, "expected a positive number of seconds")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {s!r}")
    return v


def period_seconds(s: str) -> float:
    """A period in seconds, 0 meaning never (status lines)."""
    v = _number(s, "expected a number of seconds >= 0 (0: never)")
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a number of seconds >= 0 (0: never), got {s!r}")
    return v


def positive_ms(s: str) -> float:
    """A positive, finite number of milliseconds."""
    v = _number(s, "expected a positive number of milliseconds")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of milliseconds, got {s!r}")
    return v


def finite(s: str) -> float:
    """Any finite number (an angle, a value)."""
    return _number(s, "expected a finite number")


def seed(s: str) -> int:
    """A seed: a whole number 0 <= N < 2^63."""
    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a seed is a whole number 0 <= N < 2^63, got {s!r}") from None
    if not 0 <= n < 2**63:
        raise argparse.ArgumentTypeError(f"a seed is a whole number 0 <= N < 2^63, got {n}")
    return n


def on_off(s: str) -> bool:
    """`on` / `off` (also true/false, 1/0, yes/no) as a bool."""
    v = s.strip().lower()
    if v in ("on", "true", "1", "yes"):
        return True
    if v in ("off", "false", "0", "no"):
        return False
    raise argparse.ArgumentTypeError(f"expected on or off, got {s!r}")


def angle_deg(what: str, limit: float) -> Callable[[str], float]:
    """The type of an angle argument in degrees within ±limit (roll and yaw 180, pitch 90): one outside is refused
    as such, never wrapped into range."""
    def parse(s: str) -> float:
        v = _number(s, f"{what} is a number of degrees")
        if not -limit <= v <= limit:
            raise argparse.ArgumentTypeError(f"{what} must be within ±{limit:g} deg, got {v:g}")
        return v
    parse.__name__ = what
    return parse
