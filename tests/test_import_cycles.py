"""No import cycles among the modules of plant/, fcu/ and gcs/: neither among the imports a module runs when it is
imported nor counting the ones inside functions (a cycle there works only by the order things happen to run)."""

from __future__ import annotations

import pytest
from importgraph import cycles, graph, one_cycle, sources

#: The one cycle still known, until the branch that splits fcu/kernels.py and fcu/robust.py is merged: remove this
#: exception at that merge (the test then holds it at zero).
KNOWN = [["fcu.kernels", "fcu.robust"]]


@pytest.mark.parametrize("module_level", [True, False], ids=["module-level", "with-function-level"])
def test_no_import_cycles(module_level: bool) -> None:
    g = graph(module_level)
    found = [c for c in cycles(g) if c not in KNOWN]
    assert not found, "import cycles: " + "; ".join(" -> ".join(one_cycle(g, c)) for c in found)


def test_the_known_exception_still_exists() -> None:
    # an exception that is no longer needed must go (so that the test holds the count at zero)
    assert all(c in cycles(graph()) for c in KNOWN), "the known cycle is gone: empty KNOWN"


def test_the_graph_sees_every_kind_of_import(tmp_path, monkeypatch) -> None:
    # GIVEN a package of four modules that import each other in every form the finder must resolve
    import importgraph
    pkg = tmp_path / "plant"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from plant.sub import b\n")                       # `from pkg import submodule`
    (pkg / "sub" / "b.py").write_text("from . import c\n")                       # relative, a sibling module
    (pkg / "sub" / "c.py").write_text("def f():\n    from ..a import x\n")       # relative, inside a function
    (pkg / "d.py").write_text("import plant.a\nif False:\n    from plant.sub.b import y\n")
    monkeypatch.setattr(importgraph, "ROOT", tmp_path)
    monkeypatch.setattr(importgraph, "PACKAGES", ("plant",))
    assert set(sources()) == {"plant", "plant.sub", "plant.a", "plant.sub.b", "plant.sub.c", "plant.d"}
    # THEN the graph has each edge, the function-level one only when asked for, and the cycle a -> b -> c -> a
    assert graph(module_level=False) == {"plant": set(), "plant.sub": set(), "plant.a": {"plant.sub.b"},
                                         "plant.sub.b": {"plant.sub.c"}, "plant.sub.c": {"plant.a"},
                                         "plant.d": {"plant.a", "plant.sub.b"}}
    assert graph(module_level=True)["plant.sub.c"] == set()
    assert cycles(graph(module_level=False)) == [["plant.a", "plant.sub.b", "plant.sub.c"]]
    assert cycles(graph(module_level=True)) == []
