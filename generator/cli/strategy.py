"""``hrc strategy``: print a robot strategy table (or one entry of it)."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from typing import Any

from generator.cli.common import params_arg
from generator.errors import HrcError
from generator.model.game import build_tables
from generator.model.params import TASKS, load_params
from generator.model.strategies import MODELS, strategy
from generator.tolerances import same_float


def register(sub: Any) -> None:
    s = sub.add_parser("strategy", help="print a robot strategy table")
    params_arg(s)
    s.add_argument("--model", choices=list(MODELS), required=True)
    s.add_argument("--robot", default="high")
    s.add_argument(
        "--task-mix", type=float, default=None, help="design P(nrm) for the multi-round look-ahead (default 0.5)"
    )
    s.add_argument("--task", choices=list(TASKS))
    s.add_argument("--trust", type=float, help="trust estimate (a grid value, e.g. 5)")
    s.add_argument("--fatigue", type=int, help="fatigue level")
    out = s.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="JSON (with robot, model, parameter file and its digest)")
    out.add_argument("--csv", action="store_true", help="CSV, one row per (task, trust estimate, fatigue level)")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    params = load_params(args.params)
    tables = build_tables(params, args.robot)
    mix = args.task_mix
    if args.model == "multi-round" and mix is None:
        mix = 0.5
    table = strategy(tables, args.model, mix)
    data = table.to_json()
    entries = data["entries"]
    if args.task is not None:
        entries = [e for e in entries if e["task"] == args.task]
    if args.trust is not None:
        idx = int(abs(tables.grid - args.trust).argmin())
        if not same_float(float(tables.grid[idx]), args.trust):
            raise HrcError(f"--trust {args.trust}: not an estimate of the grid {[float(g) for g in tables.grid]}")
        entries = [e for e in entries if same_float(e["trust_estimate"], args.trust)]
    if args.fatigue is not None:
        if not 0 <= args.fatigue < tables.n_fat:
            raise HrcError(f"--fatigue {args.fatigue}: expected a level in 0..{tables.n_fat - 1}")
        entries = [e for e in entries if e["fatigue_level"] == args.fatigue]
    provenance = {
        "robot": args.robot,
        "model": args.model,
        "design_task_mix": mix if args.model == "multi-round" else None,
        "params_file": str(args.params),
        "params_digest": params.digest(),
    }
    if args.json:
        data["entries"] = entries
        print(json.dumps({**provenance, **data}, indent=2))
        return 0
    if args.csv:
        cols = ["task", "trust_estimate", "fatigue_level", "p_exec", "p_quit"]
        w = csv.writer(sys.stdout, lineterminator="\n")
        w.writerow(["robot", "model", "design_task_mix", *cols, "params_file", "params_digest"])
        for e in entries:
            w.writerow(
                [
                    args.robot,
                    args.model,
                    provenance["design_task_mix"] or "",
                    *(e[c] for c in cols),
                    provenance["params_file"],
                    provenance["params_digest"],
                ]
            )
        return 0
    if len(entries) == 1:
        e = entries[0]
        print(
            f"{args.model} ({args.robot} robot): task={e['task']} trust estimate="
            f"{e['trust_estimate']:g} fatigue={e['fatigue_level']}: "
            f"P(exec)={e['p_exec']:.2f} P(quit)={e['p_quit']:.2f}"
        )
        return 0
    print(
        f"# {args.model} strategy, {args.robot} robot"
        + (f", design task mix P(nrm)={mix}" if args.model == "multi-round" else "")
        + ": P(exec) by trust estimate (rows) and fatigue level (columns)"
    )
    levels = sorted({e["fatigue_level"] for e in entries})
    for task in TASKS:
        rows = [e for e in entries if e["task"] == task]
        if not rows:
            continue
        print(f"\ntask {task}   fatigue: " + " ".join(f"{l:>5d}" for l in levels))
        for m in sorted({e["trust_estimate"] for e in rows}):
            vals = {e["fatigue_level"]: e["p_exec"] for e in rows if e["trust_estimate"] == m}
            print(f"  trust {m:4g}        " + " ".join(f"{vals[l]:5.2f}" for l in levels))
    return 0
