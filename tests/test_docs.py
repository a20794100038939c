"""The docs and the code cite only what exists: files, #anchors, modules; no comment cites an issue or a goal."""

from __future__ import annotations

import importlib
import json
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Written on sibling branches (the MAVSDK example and how a script waits); the README names them without a link.
#: Empty this set once they are merged: the test then requires them like any other file.
PENDING: set[str] = set()
#: Tests that build scratch source trees in a temporary folder: the paths they write are theirs, not the repository's.
SCRATCH_TREES = {"tests/plant/runtime/test_cache.py", "tests/test_layers.py"}
#: Where a repository path can start: the top-level folders, and `spec/` and `../shared/`, which the code used to cite
#: (outside the repository, so every such citation fails).
TOP = r"(?:\.\./shared/|\.ci/|docs/|spec/|plant/|fcu/|gcs/|bench/|tests/)"
PATH = re.compile(rf"(?<![\w./-]){TOP}[\w./*{{}},-]*[\w/](?:#[\w-]+)?")
#: What a cited file's name ends with (anything else after a dot is a Python name: `bench/robust_eval.Noise`).
EXT = (".py", ".md", ".toml", ".txt", ".json", ".npz", ".npy", ".sh", ".cfg", ".yml", ".yaml", ".plan", ".rrd")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
DOTTED = re.compile(r"(?<![\w./-])((?:plant|fcu|gcs)(?:\.\w+)+)")
#: An issue or a goal by number, or "the issue" as a source of truth ("the issue's flights", "issue acceptance").
ISSUE = re.compile(r"\bissues?[\s-]*#?\d+|\bgoals? \d|\b(?:the|this|that) issues?\b(?!\s+(?:is|was)\b)"
                   r"|\bissue(?:'s)? (?:acceptance|analysis|goals?)\b", re.I)
#: Owned by another change that is rewriting them now (their comments are rewritten there).
ISSUE_EXEMPT = {"fcu/kernels.py", "fcu/robust.py", "fcu/controller.py", "fcu/layouts.py", "gcs/flight.py"}


def _files(*suffixes: str) -> list[Path]:
    """The repository's files (tracked or new, not ignored) with these suffixes."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return sorted(ROOT / f for f in out if f.endswith(suffixes) and (ROOT / f).is_file())


def slug(heading: str) -> str:
    """GitHub's anchor for a markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(md: Path) -> set[str]:
    """Every heading anchor of a markdown file (fenced code skipped; repeats get -1, -2, ... as on GitHub)."""
    seen: dict[str, int] = {}
    out: set[str] = set()
    fenced = False
    for line in md.read_text().splitlines():
        if line.startswith("```"):
            fenced = not fenced
        m = None if fenced else re.match(r"#{1,6} (.+)", line)
        if m:
            s = slug(m[1])
            out.add(s if s not in seen else f"{s}-{seen[s]}")
            seen[s] = seen.get(s, 0) + 1
    return out


def _strip_fences(text: str) -> str:
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


def citations(path: Path) -> list[tuple[str, Path, str]]:
    """(as written, the file it names, the #anchor or '') for every repository path and markdown link in a file.

    Paths in text are relative to the repository's root; markdown link targets `[..](x)` to the file's folder (so
    the path scan leaves them to the link scan; in a .py file one is text written into a markdown file elsewhere)."""
    text = path.read_text()
    out: list[tuple[str, Path, str]] = []
    for m in PATH.finditer(LINK.sub(" ", text)):
        cited = m[0].rstrip(".,")
        name = cited.partition("#")[0]
        if any(c in cited for c in "*{"):         # a pattern (`gcs/*.py`, `{a,b}.py`), not one file
            continue
        if "." in name.rsplit("/", 1)[-1] and not name.endswith(EXT):
            continue
        name, _, anchor = cited.partition("#")
        out.append((cited, ROOT / name, anchor))
    if path.suffix == ".md":
        for m in LINK.finditer(_strip_fences(text)):
            target = m[1]
            if re.match(r"[a-z]+:", target):        # http:, https:, mailto:
                continue
            name, _, anchor = target.partition("#")
            out.append((target, (path.parent / name) if name else path, anchor))
    return out


def test_every_cited_file_and_anchor_exists() -> None:
    # GIVEN every .py and .md file of the repository (but this one, whose own examples cite missing files)
    missing = []
    for f in _files(".py", ".md"):
        if f == Path(__file__).resolve() or f.relative_to(ROOT).as_posix() in SCRATCH_TREES:
            continue
        for cited, target, anchor in citations(f):
            rel = target.resolve()
            inside = rel.is_relative_to(ROOT)
            key = rel.relative_to(ROOT).as_posix() if inside else cited
            if key in PENDING:
                continue
            # THEN each names a file or folder inside the repository, and each #anchor a heading of that file
            if not inside or not rel.exists():
                missing.append(f"{f.relative_to(ROOT)}: {cited}: no such file in the repository")
            elif anchor and (rel.suffix != ".md" or anchor not in anchors(rel)):
                missing.append(f"{f.relative_to(ROOT)}: {cited}: no heading #{anchor} in {key}")
    assert not missing, "\n".join(missing)


def test_the_slug_is_githubs() -> None:
    # GIVEN headings whose GitHub anchors are known (as GitHub renders them)
    assert slug("The robust attitude law (beyond the thesis)") == "the-robust-attitude-law-beyond-the-thesis"
    assert slug("plant ↔ fcu: lockstep over UDP") == "plant--fcu-lockstep-over-udp"
    assert slug("The law step by step (R.0–R.12)") == "the-law-step-by-step-r0r12"
    assert slug("Sweeps: many flights, paired") == "sweeps-many-flights-paired"


def test_the_scanner_finds_what_is_missing(tmp_path: Path) -> None:
    # GIVEN a file citing a spec path outside the repository, a link to a missing anchor and one to a real file
    f = tmp_path / "x.md"
    f.write_text("see spec/control.md and `docs/spec/control.md#no-such-heading`, [ok](../README.md)\n")
    got = {c: (t, a) for c, t, a in citations(f)}
    # THEN all three are found, with their anchors
    assert got["spec/control.md"] == (ROOT / "spec/control.md", "")
    assert got["docs/spec/control.md#no-such-heading"] == (ROOT / "docs/spec/control.md", "no-such-heading")
    assert got["../README.md"] == (tmp_path / "../README.md", "")
    assert "no-such-heading" not in anchors(ROOT / "docs/spec/control.md")


def _docstrings_and_comments(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every comment and every docstring line of a Python file."""
    import ast
    import io
    import tokenize
    src = path.read_text()
    out = [(t.start[0], t.string) for t in tokenize.generate_tokens(io.StringIO(src).readline)
           if t.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc and node.body:
                first = node.body[0].lineno
                out += [(first + i, line) for i, line in enumerate(doc.splitlines())]
    return out


def test_no_comment_cites_an_issue_or_a_goal() -> None:
    # GIVEN every comment and docstring of the Python files, and the bench's notes
    found = []
    for f in _files(".py", ".md"):
        rel = f.relative_to(ROOT).as_posix()
        if f == Path(__file__).resolve():           # its own examples of what it finds
            continue
        if rel in ISSUE_EXEMPT or (f.suffix == ".md" and not (rel.startswith(("bench/", "docs/")) or
                                                              rel == "README.md")):
            continue
        lines = _docstrings_and_comments(f) if f.suffix == ".py" else enumerate(f.read_text().splitlines(), 1)
        found += [f"{rel}:{n}: {line.strip()}" for n, line in lines if ISSUE.search(line)]
    # THEN none cites an issue or a goal by number: a reader cannot look those up; the reason is written instead
    assert not found, "\n".join(found)


@pytest.mark.parametrize("text, cites", [("the one definition of issue 13", True), ("(issue #14)", True),
                                         ("goal 6: Monte Carlo", True), ("the issue's flights", True),
                                         ("a flight issues a command", False), ("no issue with that", False),
                                         ("issue-3 target", True), ("# issue acceptance", True),
                                         ("the issue is that", False)])
def test_the_issue_pattern(text: str, cites: bool) -> None:
    assert bool(ISSUE.search(text)) is cites


def test_package_docstrings_name_modules_that_exist() -> None:
    # GIVEN the docstring of every package's __init__ (its map of the package) and the packaging file's comments
    names: list[tuple[str, str]] = []
    for f in _files("__init__.py"):
        pkg = ".".join(f.relative_to(ROOT).parent.parts)
        doc = _docstrings_and_comments(f)
        for _, line in doc:
            names += [(pkg, n) for n in DOTTED.findall(line)]
            # a table of parts: `a`, `b` in the first column are modules or packages of this package
            cell = re.match(r"\|\s*(`[^|]+)\|", line)
            if cell:
                names += [(pkg, f"{pkg}.{m}") for m in re.findall(r"`(\w+)`", cell[1])]
    names += [("pyproject.toml", n) for n in DOTTED.findall((ROOT / "pyproject.toml").read_text())]
    # THEN each is a module, or a module's attribute
    bad = [f"{where}: {name}" for where, name in names if not _resolves(name)]
    assert not bad, "\n".join(bad)


def test_the_docs_name_modules_and_functions_that_exist() -> None:
    # GIVEN every dotted plant/fcu/gcs name the README and docs/ cite (`gcs.scoring.lost`, `fcu.layouts.GI.RB_*`)
    names = [(f.relative_to(ROOT).as_posix(), n) for f in _files(".md")
             if f.relative_to(ROOT).parts[0] in ("README.md", "docs") for n in DOTTED.findall(f.read_text())]
    # THEN each is a module, or a module's attribute (a trailing `_*` is a family: some attribute starts so)
    bad = [f"{where}: {name}" for where, name in names if not _resolves(name)]
    assert not bad, "\n".join(bad)


def _resolves(dotted: str) -> bool:
    """Whether a dotted name is a module or a module's attribute; `X.Y_` (cited as `X.Y_*`): some attribute of X
    starts with Y_."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for k, attr in enumerate(parts[i:], i):
            if attr.endswith("_") and k == len(parts) - 1:
                return any(a.startswith(attr) for a in dir(obj))
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_results_md_is_what_the_generator_writes_for_the_stored_results() -> None:
    # GIVEN the stored reproduce document and the generator
    from gcs import results_doc
    doc = json.loads((ROOT / "docs/results.json").read_text())
    # THEN docs/results.md is its rendering, byte for byte (regenerate it: python -m gcs.results_doc)
    assert (ROOT / "docs/results.md").read_text() == results_doc.render(doc)
    # AND it holds every case that `gcs reproduce` flies by default, each with its thesis figure
    from fcu import scenarios as fscen
    from gcs import reproduce
    want = {(c, ctl) for c in reproduce.parse_cases("1-7,payload") for ctl in fscen.get(c).controllers}
    assert {(str(r["case"]), r["controller"]) for r in doc["runs"]} == want
    for r in doc["runs"]:
        assert r["thesis_rms_deg"] == fscen.get(str(r["case"])).thesis_rms_deg.get(r["controller"])
    # AND the scenario files it flew are the shipped files as they are now (a changed file must regenerate it)
    import hashlib
    for case, f in doc["files"].items():
        assert hashlib.sha256((ROOT / f["source"]).read_bytes()).hexdigest() == f["content_hash"], case


@pytest.mark.parametrize("case, controller", [("1", "baseline"), ("5", "adaptive"), ("payload", "robust")])
def test_the_stored_results_are_what_the_code_flies(case: str, controller: str) -> None:
    # GIVEN three of the stored runs (one per law; flying all 21 is `gcs reproduce`'s job, not the fast suite's)
    from gcs import sim
    doc = json.loads((ROOT / "docs/results.json").read_text())
    row = next(r for r in doc["runs"] + doc["robust_runs"] if str(r["case"]) == case and r["controller"] == controller)
    # WHEN the same flight is flown now, in-process
    m = sim.run(case, controller).metrics()
    # THEN its scores are the stored ones to the bit (a flight that changed must regenerate docs/results.md)
    assert m["rms_deg"] == row["rms_deg"]
    assert m["rms_axis_deg"] == row["rms_axis_deg"]
