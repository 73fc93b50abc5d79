"""``hrc simulate``: Monte Carlo simulation of the game (independent of PRISM)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from generator.cli.common import params_arg
from generator.model.game import build_tables
from generator.model.params import load_params
from generator.model.simulate import simulate
from generator.model.strategies import MODELS, strategy


def register(sub: Any) -> None:
    s = sub.add_parser("simulate", help="Monte Carlo simulation of the game (independent of PRISM)")
    params_arg(s)
    s.add_argument("--model", choices=list(MODELS), required=True)
    s.add_argument("--robot", default="high")
    s.add_argument("--task-mix", type=float, default=0.5, help="P(nrm) of the simulated game")
    s.add_argument(
        "--design-mix",
        type=float,
        default=None,
        help="P(nrm) the multi-round strategy is optimised for (default: --task-mix)",
    )
    s.add_argument("--paths", type=int, default=10000)
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--belief", choices=["finite", "exact"], default="exact")
    s.add_argument("--fatigue", choices=["levels", "spells", "continuous"], default="continuous")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    params = load_params(args.params)
    tables = build_tables(params, args.robot)
    design = args.design_mix if args.design_mix is not None else args.task_mix
    table = strategy(tables, args.model, design)
    res = simulate(
        tables,
        table,
        task_mix=args.task_mix,
        paths=args.paths,
        seed=args.seed,
        belief=args.belief,
        fatigue=args.fatigue,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "robot": args.robot,
                    "model": args.model,
                    "params_file": str(args.params),
                    "params_digest": params.digest(),
                    **res.to_json(),
                },
                indent=2,
            )
        )
        return 0
    print(
        f"# {args.model}, {args.robot} robot, P(nrm)={args.task_mix}, {res.paths} paths, "
        f"seed {res.seed}, belief={res.belief}, fatigue={res.fatigue} "
        f"(estimates, {int(100 * 0.95)}% CI)"
    )
    for k, e in res.estimates.items():
        print(f"  {k:13s} {e.mean:12.5f} +/- {e.half_width:.5f}")
    return 0
