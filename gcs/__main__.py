"""`python -m gcs` and the `gcs` console script: set the runtime up, then run the command line."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Refuse what `gcs.precheck` can tell is wrong (before the numerical stack is imported: at once), set up the
    kernel cache (before numba is imported), then run `gcs.cli.main`."""
    from gcs import precheck
    from plant.runtime import cache

    why = precheck.check(sys.argv[1:] if argv is None else argv)
    if why is not None:
        print(why, file=sys.stderr)
        return 2
    cache.setup()
    from gcs import cli

    return cli.main(argv)


if __name__ == "__main__":
    sys.exit(main())
