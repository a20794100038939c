"""`python -m plant.process` and the `plant` console script: set the runtime up, then run the plant shell."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Set up the kernel cache (before numba is imported), then run `plant.process.cli.main`."""
    from plant.runtime import cache

    cache.setup()
    from plant.runtime import compiling

    compiling.child_setup("plant")     # a parent waiting on this process reads what it compiles
    from plant.process import cli

    return cli.main(argv)


if __name__ == "__main__":
    sys.exit(main())
