"""`make coverage`: how much of what the full test suite covers in generator/ the fast tier
covers too. Reads two coverage data files (fast tier, both tiers), prints the share of the
full tier's covered lines that the fast tier also covers, and the files that lose most; exits
1 below --min percent. Not a test module (no test_ prefix): run by the Makefile."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from coverage import CoverageData


def covered(path: str) -> dict[str, set[int]]:
    data = CoverageData(basename=path)
    data.read()
    return {f: set(data.lines(f) or ()) for f in data.measured_files() if "/generator/" in f}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fast")
    ap.add_argument("full")
    ap.add_argument("--min", type=float, default=85.0)
    args = ap.parse_args()
    fast, full = covered(args.fast), covered(args.full)
    total = sum(len(lines) for lines in full.values())
    if not total:
        print(f"{args.full}: no lines of generator/ covered (did the full tier run?)")
        return 1
    both = {f: lines & fast.get(f, set()) for f, lines in full.items()}
    shared = sum(len(lines) for lines in both.values())
    share = 100.0 * shared / total
    losses = sorted(((len(full[f]) - len(both[f]), f) for f in full), reverse=True)[:8]
    print(f"fast tier covers {shared} of the {total} lines of generator/ that the full tier "
          f"covers: {share:.1f} % (minimum {args.min:g} %)")
    for lost, f in losses:
        if lost:
            print(f"  {lost:5d} lines only in the slow tier: {Path(f).relative_to(Path.cwd()) if Path(f).is_relative_to(Path.cwd()) else f}")
    return 0 if share >= args.min else 1


if __name__ == "__main__":
    sys.exit(main())
