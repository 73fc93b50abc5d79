"""``hrc docs``: write docs/model-reference.md from the rendered models (``--check``: fail
if the committed page is stale)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from generator.cli.common import params_arg
from generator.model.params import load_params
from generator.render.reference import REFERENCE, reference_stale, render_reference


def register(sub: Any) -> None:
    s = sub.add_parser("docs", help="write docs/model-reference.md from the rendered models")
    params_arg(s)
    s.add_argument("--check", action="store_true", help="fail if docs/model-reference.md differs from a fresh render")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    text = render_reference(load_params(args.params))
    if args.check:
        problem = reference_stale(text)
        if problem:
            print(problem, file=sys.stderr)
            return 1
        print(f"{REFERENCE.name} matches a fresh render")
        return 0
    if not REFERENCE.exists() or REFERENCE.read_text() != text:
        REFERENCE.write_text(text)
    print(REFERENCE)
    return 0
