"""numba's on-disk cache follows the kernels' sources: an edit to any of them means a fresh cache directory."""

from __future__ import annotations

import os
import re
from pathlib import Path

import importgraph

from plant.runtime import cache

ROOT = Path(cache.__file__).resolve().parents[2]


def test_cache_directory_changes_with_any_kernel_source(tmp_path: Path) -> None:
    # GIVEN copies of the kernel sources
    srcs = []
    for i, p in enumerate(cache.kernel_sources()):
        q = tmp_path / f"{i}.py"
        q.write_bytes((ROOT / p).read_bytes())
        srcs.append(str(q))
    before = cache.numba_cache_dir(tuple(srcs))
    # THEN the same bytes give the same directory, and editing any one of them gives another
    assert cache.numba_cache_dir(tuple(srcs)) == before
    for q in srcs:
        old = Path(q).read_bytes()
        Path(q).write_bytes(old + b"\n# edited\n")
        assert cache.numba_cache_dir(tuple(srcs)) != before, q
        Path(q).write_bytes(old)
    assert cache.numba_cache_dir(tuple(srcs)) == before
    # AND the default is the hash of the tree's kernel sources
    assert cache.numba_cache_dir() == cache.numba_cache_dir(cache.kernel_sources())


def test_every_kernel_source_is_hashed() -> None:
    # GIVEN every module that defines a compiled function or a vector layout the kernels inline, and every module
    # of the packages those import at module level, directly or not (read with ast: an independent parser)
    mods = importgraph.sources()
    marked = {m for m, p in mods.items() if re.search(r"^@njit|\.enum\(|IntEnum\(", p.read_text(), re.M)}
    marked.discard("plant.runtime.cache")                     # it names the marks in a string
    g = importgraph.graph(module_level=True)
    closure, todo = set(marked), list(marked)
    while todo:
        for dep in g[todo.pop()] - closure:
            closure.add(dep)
            todo.append(dep)
    # THEN the cache key hashes exactly those (an edit to any other leaves other modules' cached kernels stale;
    # one more would start a fresh cache for nothing)
    assert set(cache.kernel_sources()) == {str(mods[m].relative_to(ROOT)) for m in closure}
    assert {"plant/kernels.py", "fcu/params.py", "gcs/flight.py"} <= set(cache.kernel_sources())


def test_a_new_kernel_module_is_found_without_a_list(tmp_path: Path) -> None:
    # GIVEN a tree where a new module defines a kernel over another module's constants, and one more module that
    # neither defines a kernel nor is imported by one
    for pkg in ("plant", "fcu", "gcs"):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "fcu" / "gains.py").write_text("K = 2.0\n")
    (tmp_path / "fcu" / "law.py").write_text("from fcu import gains\nfrom plant.sub import (\n    a,\n    b,\n)\n\n\n"
                                             "@njit(cache=True)\ndef f(x):\n    return gains.K * x\n")
    (tmp_path / "plant" / "sub").mkdir()
    (tmp_path / "plant" / "sub" / "__init__.py").write_text("a = 1\n")
    (tmp_path / "plant" / "sub" / "b.py").write_text("")
    (tmp_path / "gcs" / "tool.py").write_text("import fcu.law\n")
    # THEN the kernel, what it imports (a submodule named in a parenthesised import, a package for a name), and
    # nothing else are its sources
    assert cache.kernel_sources(tmp_path) == ("fcu/gains.py", "fcu/law.py", "plant/sub/__init__.py",
                                              "plant/sub/b.py")


def test_this_process_caches_there() -> None:
    # the test configuration set it up before numba was imported (unless the environment already had one)
    import numba
    assert os.environ["NUMBA_CACHE_DIR"] == numba.config.CACHE_DIR
