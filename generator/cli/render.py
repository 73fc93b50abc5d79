"""``hrc render``: render templates/ into models/ (``--check``: fail if models/ is stale)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from generator.cli.common import params_arg
from generator.model.params import load_params
from generator.render.prism import render_all, stale, write


def register(sub: Any) -> None:
    s = sub.add_parser("render", help="render templates/ into models/")
    params_arg(s)
    s.add_argument("--check", action="store_true", help="fail if models/ differs from a fresh render")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    params = load_params(args.params)
    models = render_all(params)
    if args.check:
        problems = stale(models)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print(f"models/ is stale: {len(problems)} file(s); run `make models` and commit", file=sys.stderr)
            return 1
        print(f"models/ matches a fresh render ({len(models)} files)")
        return 0
    for path in write(models):
        print(path.relative_to(Path.cwd()) if path.is_relative_to(Path.cwd()) else path)
    return 0
