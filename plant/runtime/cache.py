"""Set-up of a process before the compiled kernels are imported: numba's on-disk cache and rerun's log filter.

Entry points (`python -m plant.process`, `python -m fcu.process`, `gcs`, the benchmarks) and the test configuration
call `setup()` first. Importing the physics core sets nothing.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2]
_PACKAGES = ("plant", "fcu", "gcs")

#: What makes a module a kernel source: it defines a compiled function or a vector layout the kernels inline (plain
#: substrings: a regular expression over every source costs ~10x more at every start).
_KERNEL_MARKS = (b"\n@njit", b".enum(", b"IntEnum(")
_THIS = os.path.join("plant", "runtime", "cache.py")     # names the marks, defines no kernel
_IMPORT_STARTS = tuple(f"{kw} {pkg}".encode() for kw in ("import", "from") for pkg in _PACKAGES)   # + . or space


def _module_files(root: Path) -> dict[str, str]:
    """Every module of the three packages under root, by dotted name: its path relative to root."""
    out = {}
    for pkg in _PACKAGES:
        for d, dirs, files in os.walk(os.path.join(root, pkg)):
            dirs[:] = sorted(x for x in dirs if not x.startswith((".", "__")))
            rel_dir = os.path.relpath(d, root)
            for f in sorted(files):
                if f.endswith(".py"):
                    parts = rel_dir.split(os.sep) + ([] if f == "__init__.py" else [f[:-3]])
                    out[".".join(parts)] = os.path.join(rel_dir, f)
    return out


def _import_lines(text: bytes) -> list[str]:
    """The unindented import statements of a source that name one of the packages, each on one line (found with
    bytes.find: a line-by-line or regular-expression scan of every kernel source costs several times more)."""
    text = b"\n" + text
    out = []
    for start in _IMPORT_STARTS:
        i = text.find(b"\n" + start)
        while i >= 0:
            end = text.find(b"\n", i + 1)
            end = len(text) if end < 0 else end
            line = text[i + 1:end].decode().split("#")[0]
            if "(" in line and ")" not in line:              # a parenthesised list over several lines
                close = text.find(b")", end)
                end = len(text) if close < 0 else close + 1
                line = text[i + 1:end].decode()
            out.append(" ".join(ln.split("#")[0] for ln in line.split("\n")))
            i = text.find(b"\n" + start, end)
    return out


def _imported(text: bytes, known: dict[str, str]) -> set[str]:
    """The modules of `known` a source imports at module level (unindented `import a.b`, `from a.b import c, d`
    or `from a.b import (...)`; `from a import b`: a.b when it is a module)."""
    found = set()
    for line in _import_lines(text):
        words = line.replace("(", " ").replace(")", " ").split()
        if words[0] == "import":
            found.add(words[1])
            continue
        for name in " ".join(words[3:]).split(","):
            if name.split():
                sub = f"{words[1]}.{name.split()[0]}"
                found.add(sub if sub in known else words[1])
    return found & known.keys()


def _kernel_texts(root: Path) -> dict[str, bytes]:
    """The kernel sources (`kernel_sources`) and their bytes, by path relative to root."""
    known = _module_files(root)
    texts = {}
    for m, rel in known.items():
        with open(os.path.join(root, rel), "rb") as f:
            texts[m] = f.read()
    todo = [m for m, t in texts.items() if any(k in t for k in _KERNEL_MARKS) and known[m] != _THIS]
    seen = set(todo)
    while todo:
        for dep in _imported(texts[todo.pop()], known):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return {known[m]: texts[m] for m in sorted(seen, key=lambda m: known[m])}


def kernel_sources(root: Path = _ROOT) -> tuple[str, ...]:
    """Every source whose code or constants can end up inside a compiled kernel, found in the tree (not listed):
    the modules that define an njit function or a layout, and every module of the packages they import at module
    level, directly or not (numba re-checks only the file a cached function is defined in, so these are hashed
    together: an edit to any of them starts a fresh cache). Paths relative to root, sorted."""
    return tuple(_kernel_texts(root))


#: rerun logs a warning for every footerless part file we write on purpose (gcs merges them), and an error per
#: flush and per retry while a live viewer is unreachable, which `plant.runtime.rrstream.Stream` reports itself
#: in one line (and then drops the viewer); keep them quiet.
RUST_LOG_DEFAULT = "warn,re_log_encoding::rrd::file_sink=error,re_grpc_client=off,re_sdk::recording_stream=off"


def numba_cache_dir(sources: tuple[str, ...] | None = None) -> str:
    """numba's cache directory for this version of the kernels' sources (`kernel_sources()` unless given, paths
    relative to the repository or absolute): ~/.cache/quadarm/numba-<hash of them>."""
    h = hashlib.sha256()
    if sources is None:                        # the tree's kernel sources, hashed from the bytes the scan read
        for text in _kernel_texts(_ROOT).values():
            h.update(text)
        sources = ()
    for rel in sources:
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
