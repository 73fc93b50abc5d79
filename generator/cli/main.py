"""`hrc` command line: one module per subcommand (generator/cli/<name>.py, each with
``register(subparsers)`` adding its parser and handler). The only place that parses
arguments, prints, and turns typed errors into exit codes."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import Any, Callable, Sequence

from generator.cli import (
    ask,
    beyond,
    bench,
    calibrate,
    check,
    diff,
    docs,
    figures,
    render,
    sensitivity,
    simulate,
    strategy,
    sweep,
    tables,
    verify,
)
from generator.errors import HrcError, Interrupted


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


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _on_signal(signum: int, frame: object) -> None:
    # the first one stops the run; any further one must not cut its cleanup short
    for sig in STOP_SIGNALS:
        signal.signal(sig, _ignore)
    raise Interrupted(signum)


def _ignore(signum: int, frame: object) -> None:
    return None


def install_signal_handlers() -> dict[int, Any]:
    """SIGINT and SIGTERM stop hrc whatever disposition it inherited: a background job of a
    non-interactive shell (``nohup hrc ... &``, CI runners) starts with SIGINT ignored, and
    CI cancellation sends SIGTERM, which by default kills Python without any cleanup.
    Returns the handlers before (main() restores them: tests call it in-process)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {int(sig): signal.signal(sig, _on_signal) for sig in STOP_SIGNALS}


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    before = install_signal_handlers()
    try:
        return _run(args)
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except HrcError as exc:
        print(f"hrc: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`hrc strategy --json | head`): stop quietly, and point
        # stdout at devnull so that the interpreter's final flush does not complain either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell tool would
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
        print(
            f"hrc: interrupted ({signal.Signals(signum).name}); finished records are kept, a rerun resumes",
            file=sys.stderr,
        )
        return 128 + signum


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
