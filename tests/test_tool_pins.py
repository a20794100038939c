"""The checking tools CI runs are pinned, so a new release of one cannot turn a fresh clone's test command red."""

from __future__ import annotations

import re
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
# the tools whose verdict gates CI: a checker exactly, a test runner or plugin below its next major release
EXACT = ("ruff", "mypy")
BOUNDED = ("pytest", "hypothesis")


def _specs() -> dict[str, str]:
    extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"]
    out = {}
    for req in extra:
        m = re.match(r"\s*([A-Za-z0-9_.\-]+)\s*(.*)", req)
        assert m, req
        out[m.group(1).lower()] = m.group(2).replace(" ", "")
    return out


def test_the_checkers_are_pinned_exactly() -> None:
    specs = _specs()
    for name in EXACT:
        assert re.fullmatch(r"==\d+(\.\d+)+", specs.get(name, "")), f"{name} is not pinned exactly: {specs.get(name)!r}"


def test_the_test_runner_and_its_plugins_have_an_upper_bound() -> None:
    specs = _specs()
    for name in BOUNDED:
        spec = specs.get(name, "")
        assert spec.startswith("==") or spec.startswith("~=") or "<" in spec, \
            f"{name} has no upper bound: {spec!r} (a new major release could break the suite)"
