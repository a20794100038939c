"""The `fcu` command line (its process shell is built by the wire issue)."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `fcu` console script."""
    parser = argparse.ArgumentParser(prog="fcu", description="quadarm fcu process (not built yet: see the wire issue).")
    parser.parse_args(argv)
    print("fcu: the MAVLink process is not built yet; run 'gcs demo' for the interim plant-only demo.", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
