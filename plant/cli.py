"""The `plant` command line (its process shell is built by the wire issue)."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `plant` console script."""
    parser = argparse.ArgumentParser(prog="plant", description="quadarm plant process (not built yet: see the wire issue).")
    parser.parse_args(argv)
    print("plant: the MAVLink process is not built yet; run 'gcs demo' for the interim plant-only demo.", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
