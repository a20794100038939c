"""quadarm's plant: the physics of a quadrotor carrying a serial robot arm (thesis Ch. 2, Sec. 4.1)."""

import hashlib
import os

__version__ = "0.1.0"

# The processes write their rerun part files without a footer on purpose (flat memory; gcs merges them at the
# end). Keep rerun's warning about that out of the user's terminal: this must be set before rerun is imported,
# and every quadarm package imports `plant` first. A RUST_LOG the user set is left alone.
os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd::file_sink=error")

_HERE = os.path.dirname(os.path.abspath(__file__))
#: Every source file whose numbers end up inside a compiled kernel (kernels, and the constants they inline).
KERNEL_SOURCES = tuple(os.path.join(_HERE, *p) for p in (("kernels.py",), ("hil.py",), ("..", "fcu", "kernels.py")))


def numba_cache_dir(sources: tuple[str, ...] = KERNEL_SOURCES) -> str:
    """numba's cache directory for this version of the kernels' sources (a hash of their bytes).

    numba re-checks only the file a cached function is defined in, so an edit to plant/kernels.py would leave the
    fcu's cached kernels, which inline it, silently stale; one directory per source version cannot.
    """
    h = hashlib.sha256()
    for path in sources:
        try:
            with open(path, "rb") as f:
                h.update(f.read())
        except OSError:
            h.update(path.encode())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "quadarm", "numba-" + h.hexdigest()[:16])


# before numba is imported (every quadarm package imports `plant` first); a NUMBA_CACHE_DIR the user set wins
os.environ.setdefault("NUMBA_CACHE_DIR", numba_cache_dir())
