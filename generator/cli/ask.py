"""``hrc ask "PCTL"``: one question on the paper's models, for every robot x strategy x
design mix (each model at its own task mix), printed as a small table or ``--json``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from generator.pipeline.ask import AskResult, ask


def register(sub: Any) -> None:
    s = sub.add_parser("ask", help="check one PCTL question on the paper's models", description=__doc__)
    s.add_argument("question", help="a P or R query, e.g. 'P=? [ F (r<10 & ah=2 & out=2) ]'")
    s.add_argument("--robot", action="append", default=[], help="robot (repeatable; default all)")
    s.add_argument(
        "--strategy",
        action="append",
        default=[],
        help="no-trust, single-round, multi-round or 0/1/2 (repeatable; default all)",
    )
    s.add_argument(
        "--mix",
        action="append",
        type=float,
        default=[],
        help="design task mix P(nrm) (repeatable; default the paper's five)",
    )
    s.add_argument("--rounds", type=int, default=None, help="rounds N (default the paper's 100)")
    s.add_argument(
        "--sweep", type=Path, default=None, help="sweep file whose grid and parameters to use (default the paper's)"
    )
    s.add_argument(
        "--engine",
        choices=("storm", "prism", "both"),
        default="storm",
        help="model checker (both: run both and cross-check, as elsewhere)",
    )
    s.add_argument("--json", action="store_true", help="print JSON instead of the table")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    res = ask(
        args.question,
        robots=args.robot,
        strategies=args.strategy,
        mixes=args.mix,
        rounds=args.rounds,
        sweep_file=args.sweep,
        engine=args.engine,
    )
    if args.json:
        print(json.dumps(res.to_json(), indent=1))
    else:
        print(table(res))
    return 1 if any(a.result.error for a in res.answers) else 0


def _cell(a: Any) -> str:
    v = a.result.value
    if a.result.error is not None:
        return "error"
    if isinstance(v, float):
        return f"{v:.4g}"
    return a.shown


def table(res: AskResult) -> str:
    mixes = sorted({a.design_mix for a in res.answers}, reverse=True)
    rows: dict[tuple[str, str], dict[float, str]] = {}
    several = len({a.engine for a in res.answers}) > 1
    for a in res.answers:
        strategy = f"{a.strategy} [{a.engine}]" if several else a.strategy
        rows.setdefault((a.robot, strategy), {})[a.design_mix] = _cell(a)
    head = ["robot", "strategy"] + [f"p={m:g}" for m in mixes]
    body = [[r, s] + [cells.get(m, "") for m in mixes] for (r, s), cells in rows.items()]
    widths = [max(len(row[i]) for row in [head] + body) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" if i < 2 else f"{{:>{w}}}" for i, w in enumerate(widths))
    forms = sorted({a.form for a in res.answers})
    cached = sum(a.cached for a in res.answers)
    errors = [a for a in res.answers if a.result.error]
    lines = [
        f"{res.question}   (N = {res.rounds} rounds; each model at its design mix p)",
        fmt.format(*head),
        fmt.format(*["-" * w for w in widths]),
    ]
    lines += [fmt.format(*row) for row in body]
    lines.append(
        f"{len(res.answers)} points, checked on the {' and '.join(forms)} model"
        f"{'s' if len(forms) > 1 else ''} ({cached} cached) in {res.seconds:.1f} s"
    )
    lines += [f"  ERROR {a.robot} {a.strategy} p={a.design_mix:g} [{a.engine}]: {a.result.error}" for a in errors[:3]]
    return "\n".join(lines)
