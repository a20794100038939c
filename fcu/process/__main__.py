"""`python -m fcu.process` and the `fcu` console script: set the runtime up, then run the fcu shell."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Set up the kernel cache (before numba is imported), then run `fcu.process.cli.main`."""
    from plant.runtime import cache

    cache.setup()
    from plant.runtime import compiling

    compiling.child_setup("fcu")     # a parent waiting on this process reads what it compiles
    from fcu.process import cli

    return cli.main(argv)


if __name__ == "__main__":
    sys.exit(main())
