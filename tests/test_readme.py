"""The README's two commands are the ones CI and users run; the README stays short; its scenario file flies."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 200       # what it is, install and demo, the commands, attaching tools, the packages, the docs


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```sh\n(.+?)\n```", text)


def test_ci_runs_exactly_the_readme_test_command() -> None:
    cmds = _readme_commands()
    assert len(cmds) >= 2, "README must open with the run command and the test command"
    ci = (ROOT / ".ci" / "run").read_text()
    assert cmds[1] in ci, f"README test command {cmds[1]!r} not found verbatim in .ci/run"
    # and it is CI's last command, so that a failing step of its && chain is CI's exit status (set -e does not
    # stop a script inside a chain)
    assert ci.rstrip().splitlines()[-1] == cmds[1], "the README's test command must end .ci/run"
    assert "pytest" in cmds[1] and "gcs" in cmds[0]


def test_the_readme_opens_with_the_two_commands_and_stays_short() -> None:
    # GIVEN the README
    text = (ROOT / "README.md").read_text()
    fences = re.findall(r"^```(\w*)$", text, re.M)[::2]       # the opening fence of each block
    # THEN its first two code blocks are the shell commands: install and fly the demo, install and test
    assert fences[:2] == ["sh", "sh"], fences[:3]
    first = _readme_commands()[0]
    assert first.startswith("python3 -m venv .venv && ") and first.endswith(" && .venv/bin/gcs demo")
    # AND it is a page, not a manual: everything else is in docs/
    n = len(text.splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES}): move the detail to docs/"


def test_the_documented_scenario_file_flies_as_the_docs_say(tmp_path) -> None:
    # GIVEN the scenario file docs/scenario-files.md writes from scratch, and the output it shows for its sample 3
    from gcs import sim
    from plant import scenario_file as sf
    text = (ROOT / "docs" / "scenario-files.md").read_text()
    toml = re.findall(r"```toml\n(.+?)```", text, re.S)
    assert len(toml) == 1
    p = tmp_path / "grab.toml"
    p.write_text(toml[0])
    shown = text.split("`gcs run grab.toml --sample 3`", 1)[1]
    shown = re.search(r"```text\n(.+?)```", shown, re.S)[1]
    # THEN it flies, its draw 3 is what the README prints, and so are its numbers
    s = sf.load(p).sample(3)
    assert f"sha256 {s.content_hash[:12]}, sample 3, seed 2024" in shown
    for key, v in s.sampled.items():
        assert f"{key} = {v:.6g}" in shown
    for c in ("baseline", "adaptive"):
        m = sim.run(p, c, sample=3).metrics()
        assert f"{c:<9s} RMS {m['rms_deg']:.4f} deg (thesis -), max |e| {m['max_err_norm_deg']:.2f} deg: holds; pass" \
            in shown
