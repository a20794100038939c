"""Set-up of a process before the compiled kernels are imported: numba's on-disk cache and rerun's log filter.

Entry points (`python -m plant.process`, `python -m fcu.process`, `gcs`, the benchmarks) and the test configuration
call `setup()` first. Importing the physics core sets nothing.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2]

#: Every source whose code or constants end up inside a compiled kernel (numba re-checks only the file a cached
#: function is defined in, so these are hashed together: an edit to any of them starts a fresh cache).
#: tests/plant/runtime/test_cache.py checks that every module defining an njit function or a layout is listed
#: (fcu/params.py: the gain vector's order is the table's).
KERNEL_SOURCES: tuple[str, ...] = (
    "plant/layout.py", "plant/state.py", "plant/frames.py", "plant/kernels.py", "plant/contact.py",
    "plant/hil/contract.py", "plant/process/lockstep.py", "plant/realism/rng.py", "plant/realism/noise.py",
    "plant/realism/wind.py", "plant/realism/drag.py", "plant/realism/faults.py", "plant/realism/config.py",
    "fcu/params.py", "fcu/layouts.py", "fcu/kernels.py", "fcu/robust.py", "gcs/flight.py",
)

#: rerun logs a warning for every footerless part file we write on purpose (gcs merges them), and an error per
#: flush and per retry while a live viewer is unreachable, which `plant.runtime.recording.Stream` reports itself
#: in one line (and then drops the viewer); keep them quiet.
RUST_LOG_DEFAULT = "warn,re_log_encoding::rrd::file_sink=error,re_grpc_client=off,re_sdk::recording_stream=off"


def numba_cache_dir(sources: tuple[str, ...] = KERNEL_SOURCES) -> str:
    """numba's cache directory for this version of the kernels' sources: ~/.cache/quadarm/numba-<hash of them>."""
    h = hashlib.sha256()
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
