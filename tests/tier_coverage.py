"""`make coverage`: how much of what the full test suite covers in generator/ the fast tier
covers too. Reads the fast tier's coverage data file and those of the full suite (the fast
and the slow tier's files: their union is what the full suite covers), prints the share of
the full suite's covered lines that the fast tier also covers, and the files that lose
most; exits 1 below --min percent. Not a test module (no test_ prefix): run by the Makefile."""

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
    ap.add_argument("full", nargs="+", help="the full suite's data files (lines: their union)")
    ap.add_argument("--min", type=float, default=85.0)
    args = ap.parse_args()
    fast = covered(args.fast)
    full: dict[str, set[int]] = {}
    for path in args.full:
        for f, lines in covered(path).items():
            full.setdefault(f, set()).update(lines)
    total = sum(len(lines) for lines in full.values())
    if not total:
        print(f"{' '.join(args.full)}: no lines of generator/ covered (did the suite run?)")
        return 1
    both = {f: lines & fast.get(f, set()) for f, lines in full.items()}
    shared = sum(len(lines) for lines in both.values())
    share = 100.0 * shared / total
    losses = sorted(((len(full[f]) - len(both[f]), f) for f in full), reverse=True)[:8]
    print(
        f"fast tier covers {shared} of the {total} lines of generator/ that the full tier "
        f"covers: {share:.1f} % (minimum {args.min:g} %)"
    )
    for lost, f in losses:
        if lost:
            print(
                f"  {lost:5d} lines only in the slow tier: {Path(f).relative_to(Path.cwd()) if Path(f).is_relative_to(Path.cwd()) else f}"
            )
    return 0 if share >= args.min else 1


if __name__ == "__main__":
    sys.exit(main())
