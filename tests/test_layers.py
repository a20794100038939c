"""The layers have no loops (plant <- fcu <- gcs), the physics core has no transport, recording or side effects, and
no process shell imports another (STYLE.md, Architecture)."""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

import importgraph

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"plant": {"fcu", "gcs"}, "fcu": {"gcs"}}
#: The physics core: the top-level modules of plant/.
CORE = sorted(p.stem for p in (ROOT / "plant").glob("*.py") if p.stem != "__init__")
#: What the physics core may not pull in: transport, recording, the shells.
NOT_IN_CORE = ("plant.hil", "plant.runtime", "plant.process", "pymavlink", "rerun", "socket", "fcu", "gcs")
#: The process shells, and who may import them (their own package's launcher; the tests).
SHELLS = {"plant.process.cli": {"plant.process.__main__"}, "fcu.process.cli": {"fcu.process.__main__"}}


def _imports(path: Path) -> set[str]:
    """Every module a file imports, anywhere in it (absolute names; `from a import b` gives a and a.b)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return names


def _module(path: Path) -> str:
    return importgraph.module_name(path)


def _sources() -> list[Path]:
    return sorted(importgraph.sources().values())


def _layer_violations() -> dict[str, list[str]]:
    """module -> the upper-layer modules it depends on: imported anywhere in it (relative imports resolved, those
    inside functions too) or named in a string (a dynamic import, a source path to read)."""
    mods = importgraph.sources()
    known = set(mods)
    offenders = {}
    for name, path in mods.items():
        deps = importgraph.imports(name, path, known) | importgraph.named_in_strings(path, known)
        bad = sorted(d for d in deps if d.split(".")[0] in FORBIDDEN.get(name.split(".")[0], ()))
        if bad:
            offenders[name] = bad
    return offenders


def test_every_module_is_checked() -> None:
    # the layer check walks every source file of the three packages, not a list
    on_disk = {p for pkg in ("plant", "fcu", "gcs") for p in (ROOT / pkg).rglob("*.py")}
    assert set(importgraph.sources().values()) == on_disk
    assert {"plant.kernels", "plant.runtime.cache", "fcu.ground.core", "gcs.sim"} <= set(importgraph.sources())


def test_lower_layers_never_import_upper_ones() -> None:
    assert not _layer_violations(), f"layer violations: {_layer_violations()}"


def test_the_layer_check_sees_function_level_relative_and_string_dependencies(tmp_path, monkeypatch) -> None:
    # GIVEN a plant that reaches up to fcu three hidden ways, and an fcu that imports gcs at its top
    for pkg in ("plant", "fcu", "gcs"):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "fcu" / "law.py").write_text("")
    (tmp_path / "gcs" / "tool.py").write_text("")
    (tmp_path / "plant" / "a.py").write_text("def f():\n    from fcu import law\n")     # inside a function
    (tmp_path / "plant" / "b.py").write_text('"""doc: fcu.law"""\nSOURCES = ("fcu/law.py",)\n')  # a path
    (tmp_path / "plant" / "c.py").write_text("import plant.a\n")                        # clean
    (tmp_path / "fcu" / "d.py").write_text("from gcs.tool import x\n")
    monkeypatch.setattr(importgraph, "ROOT", tmp_path)
    # THEN each upward dependency is found, and nothing else (a docstring naming a module is no dependency)
    assert _layer_violations() == {"plant.a": ["fcu.law"], "plant.b": ["fcu.law"], "fcu.d": ["gcs.tool"]}


def test_the_physics_core_imports_only_the_core() -> None:
    offenders = {}
    for name in CORE:
        bad = {n for n in _imports(ROOT / "plant" / f"{name}.py") if n.startswith(NOT_IN_CORE)}
        if bad:
            offenders[name] = sorted(bad)
    assert not offenders, f"the physics core imports transport, recording or a shell: {offenders}"


def test_importing_the_physics_core_has_no_side_effects(procs) -> None:
    # GIVEN a fresh interpreter with no quadarm environment WHEN it imports every module of the physics core
    code = ("import os, sys, json; before = dict(os.environ); "
            + "; ".join(f"import plant.{m}" for m in CORE)
            + "; print(json.dumps({'env': sorted(set(os.environ.items()) ^ set(before.items())), "
              "'mods': sorted(m for m in sys.modules if m.split('.')[0] in ('pymavlink', 'rerun') "
              "or m.startswith(('plant.hil', 'plant.runtime', 'plant.process', 'fcu', 'gcs')))}))")
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("NUMBA_CACHE_DIR", "RUST_LOG")}
    out = procs.run([sys.executable, "-c", code], env=env, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.splitlines()[-1])
    # THEN the environment is as it was and nothing of transport, recording or the shells was imported
    assert got == {"env": [], "mods": []}


def test_no_shell_imports_another() -> None:
    offenders = {}
    for path in _sources():
        mod = _module(path)
        for shell, allowed in SHELLS.items():
            if shell in _imports(path) and mod not in allowed and mod != shell:
                offenders.setdefault(mod, []).append(shell)
        if mod.startswith("fcu.") and any(n.startswith("plant.process") for n in _imports(path)):
            offenders.setdefault(mod, []).append("plant.process")
    assert not offenders, f"a shell imported elsewhere: {offenders}"


def test_only_a_shell_imports_its_own_package() -> None:
    # library code lives outside the process packages: what gcs or the other package uses is never in one
    g = importgraph.graph()
    shells = ("plant.process", "fcu.process")
    offenders = {m: sorted(d for d in deps if d.startswith(shells) and not m.startswith(".".join(d.split(".")[:2])))
                 for m, deps in g.items()}
    assert not {m: d for m, d in offenders.items() if d}, offenders


def test_the_ground_contract_does_not_need_the_compiled_controller() -> None:
    # a ground client (gcs) needs the contract and the parameter table, not the flight controller's kernels
    offenders = {str(p.relative_to(ROOT)): sorted(n for n in _imports(p) if n.startswith(("fcu.kernels",
                                                                                            "fcu.controller", "numba")))
                 for p in sorted((ROOT / "fcu" / "ground").rglob("*.py"))}
    assert not {k: v for k, v in offenders.items() if v}
