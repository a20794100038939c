"""numba's on-disk cache follows the kernels' sources: an edit to any of them means a fresh cache directory."""

from __future__ import annotations

import os
from pathlib import Path

import plant


def test_cache_directory_changes_with_any_kernel_source(tmp_path: Path) -> None:
    # GIVEN copies of the kernel sources
    srcs = []
    for i, p in enumerate(plant.KERNEL_SOURCES):
        q = tmp_path / f"{i}.py"
        q.write_bytes(Path(p).read_bytes())
        srcs.append(str(q))
    before = plant.numba_cache_dir(tuple(srcs))
    # THEN the same bytes give the same directory, and editing any one of them gives another
    assert plant.numba_cache_dir(tuple(srcs)) == before
    for q in srcs:
        old = Path(q).read_bytes()
        Path(q).write_bytes(old + b"\n# edited\n")
        assert plant.numba_cache_dir(tuple(srcs)) != before, q
        Path(q).write_bytes(old)
    assert plant.numba_cache_dir(tuple(srcs)) == before


def test_this_process_caches_there() -> None:
    # the package set it before numba was imported (unless the environment already had one)
    import numba
    assert os.environ["NUMBA_CACHE_DIR"] == numba.config.CACHE_DIR
    assert all(os.path.exists(p) for p in plant.KERNEL_SOURCES)
