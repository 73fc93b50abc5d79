"""`hrc` command line: one module per subcommand (generator/cli/<name>.py, each with
``register(subparsers)`` adding its parser and handler). The only place that parses
arguments, prints, and turns typed errors into exit codes."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Callable, Sequence

from generator.cli import (ask, beyond, bench, calibrate, check, diff, docs, figures, render,
                           sensitivity, simulate, strategy, sweep, tables, verify)
from generator.errors import HrcError


# the subcommands, in `hrc --help` order: adding one is one module and one entry here
COMMANDS: tuple[Callable[[Any], None], ...] = (
    strategy.register,
    simulate.register,
    render.register,
    docs.register,
    check.register,
    ask.register,
    sweep.register,
    verify.register,
    diff.register,
    tables.register,
    figures.register,
    beyond.register,
    bench.register,
    sensitivity.register,
    calibrate.register,
)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hrc", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    for register in COMMANDS:
        register(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except HrcError as exc:
        print(f"hrc: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`hrc strategy --json | head`): stop quietly, and point
        # stdout at devnull so that the interpreter's final flush does not complain either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141                               # 128 + SIGPIPE, as a shell tool would
    except KeyboardInterrupt:
        print("hrc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
