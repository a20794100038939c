"""No source or bench file is longer than a reader can hold: at most 450 lines, with the named exceptions."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 450
#: Allowed to be longer: the articulated-body recursion reads as one derivation; the scenario-file reader is
#: rewritten by the sweeps work.
EXCEPTIONS = {"plant/scenario_file.py"}
#: Being split on another branch (the control laws into files named after what they are): remove at that merge.
SPLIT_ELSEWHERE = {"fcu/kernels.py", "fcu/robust.py"}


def _lengths() -> dict[str, int]:
    return {str(p.relative_to(ROOT)): len(p.read_text().splitlines())
            for d in ("plant", "fcu", "gcs", "bench") for p in sorted((ROOT / d).rglob("*.py"))}


def test_every_file_is_at_most_450_lines() -> None:
    long = {f: n for f, n in _lengths().items() if n > MAX_LINES and f not in EXCEPTIONS | SPLIT_ELSEWHERE}
    assert not long, f"longer than {MAX_LINES} lines: {long}"


def test_the_temporary_exceptions_are_still_needed() -> None:
    lengths = _lengths()
    gone = {f for f in SPLIT_ELSEWHERE if lengths.get(f, 0) <= MAX_LINES}
    assert not gone, f"no longer long (or gone), drop them from the exceptions: {sorted(gone)}"
