"""Set-up of a process before the compiled kernels are imported: numba's on-disk cache and rerun's log filter.

Entry points (`python -m plant.process`, `python -m fcu.process`, `gcs`, the benchmarks) and the test configuration
call `setup()` first. Importing the physics core sets nothing.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2]
_PACKAGES = ("plant", "fcu", "gcs")

#: What makes a module a kernel source: it defines a compiled function or a vector layout the kernels inline (plain
#: substrings: a regular expression over every source costs ~10x more at every start).
_KERNEL_MARKS = (b"\n@njit", b".enum(", b"IntEnum(")
_THIS = Path("plant", "runtime", "cache.py")        # names the marks, defines no kernel
#: A module-level import of one of the packages: `import a.b`, `from a.b import c, d` or `from a.b import (...)`.
_IMPORT = re.compile(r"^(?:import\s+((?:plant|fcu|gcs)(?:\.\w+)*)"
                     r"|from\s+((?:plant|fcu|gcs)(?:\.\w+)*)\s+import\s+(\([^)]*\)|[^\n]*))", re.M)


def _module_files(root: Path) -> dict[str, Path]:
    """Every module of the three packages under root, by dotted name."""
    out = {}
    for pkg in _PACKAGES:
        for p in sorted((root / pkg).rglob("*.py")):
            rel = p.relative_to(root).with_suffix("").parts
            out[".".join(rel[:-1] if rel[-1] == "__init__" else rel)] = p
    return out


def _imported(text: bytes, known: dict[str, Path]) -> set[str]:
    """The modules of `known` a source imports at module level (`from a import b`: a.b when it is a module)."""
    found = set()
    for plain, base, names in _IMPORT.findall(text.decode()):
        if plain:
            found.add(plain)
            continue
        for name in names.strip("()").replace("\n", " ").split(","):
            sub = f"{base}.{name.split()[0]}" if name.split() else base
            found.add(sub if sub in known else base)
    return found & known.keys()


def kernel_sources(root: Path = _ROOT) -> tuple[str, ...]:
    """Every source whose code or constants can end up inside a compiled kernel, found in the tree (not listed):
    the modules that define an njit function or a layout, and every module of the packages they import at module
    level, directly or not (numba re-checks only the file a cached function is defined in, so these are hashed
    together: an edit to any of them starts a fresh cache). Paths relative to root, sorted."""
    known = _module_files(root)
    texts = {m: p.read_bytes() for m, p in known.items()}
    todo = [m for m, t in texts.items() if any(k in t for k in _KERNEL_MARKS) and known[m] != root / _THIS]
    seen = set(todo)
    while todo:
        for dep in _imported(texts[todo.pop()], known):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return tuple(sorted(str(known[m].relative_to(root)) for m in seen))


#: rerun logs a warning for every footerless part file we write on purpose (gcs merges them), and an error per
#: flush and per retry while a live viewer is unreachable, which `plant.runtime.rrstream.Stream` reports itself
#: in one line (and then drops the viewer); keep them quiet.
RUST_LOG_DEFAULT = "warn,re_log_encoding::rrd::file_sink=error,re_grpc_client=off,re_sdk::recording_stream=off"


def numba_cache_dir(sources: tuple[str, ...] | None = None) -> str:
    """numba's cache directory for this version of the kernels' sources (`kernel_sources()` unless given, paths
    relative to the repository or absolute): ~/.cache/quadarm/numba-<hash of them>."""
    h = hashlib.sha256()
    for rel in kernel_sources() if sources is None else sources:
        path = _ROOT / rel
        try:
            h.update(path.read_bytes())
        except OSError:
            h.update(rel.encode())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "quadarm", "numba-" + h.hexdigest()[:16])


def setup() -> None:
    """Point numba at the cache of these kernel sources and quiet rerun's part-file warning, unless the user set
    NUMBA_CACHE_DIR / RUST_LOG. Call before numba or rerun is imported (children inherit the environment)."""
    os.environ.setdefault("NUMBA_CACHE_DIR", numba_cache_dir())
    os.environ.setdefault("RUST_LOG", RUST_LOG_DEFAULT)
