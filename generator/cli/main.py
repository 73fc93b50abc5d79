"""`hrc` command line. The only place that turns typed errors into exit codes."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from generator.errors import HrcError
from generator.model.params import DEFAULT_PARAMS, TASKS, load_params


def _params_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS,
                   help=f"parameter file (default {DEFAULT_PARAMS.name})")


def _cmd_strategy(args: argparse.Namespace) -> int:
    from generator.model.game import build_tables
    from generator.model.strategies import strategy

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
        if abs(tables.grid[idx] - args.trust) > 1e-9:
            raise HrcError(f"--trust {args.trust}: not an estimate of the grid "
                           f"{[float(g) for g in tables.grid]}")
        entries = [e for e in entries if abs(e["trust_estimate"] - args.trust) < 1e-9]
    if args.fatigue is not None:
        if not 0 <= args.fatigue < tables.n_fat:
            raise HrcError(f"--fatigue {args.fatigue}: expected a level in 0..{tables.n_fat - 1}")
        entries = [e for e in entries if e["fatigue_level"] == args.fatigue]
    if args.json:
        data["entries"] = entries
        print(json.dumps(data, indent=2))
        return 0
    if len(entries) == 1:
        e = entries[0]
        print(f"{args.model} ({args.robot} robot): task={e['task']} trust estimate="
              f"{e['trust_estimate']:g} fatigue={e['fatigue_level']}: "
              f"P(exec)={e['p_exec']:.2f} P(quit)={e['p_quit']:.2f}")
        return 0
    print(f"# {args.model} strategy, {args.robot} robot"
          + (f", design task mix P(nrm)={mix}" if args.model == "multi-round" else "")
          + ": P(exec) by trust estimate (rows) and fatigue level (columns)")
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


def _cmd_simulate(args: argparse.Namespace) -> int:
    from generator.model.game import build_tables
    from generator.model.simulate import simulate
    from generator.model.strategies import strategy

    params = load_params(args.params)
    tables = build_tables(params, args.robot)
    design = args.design_mix if args.design_mix is not None else args.task_mix
    table = strategy(tables, args.model, design)
    res = simulate(tables, table, task_mix=args.task_mix, paths=args.paths, seed=args.seed,
                   belief=args.belief, fatigue=args.fatigue)
    if args.json:
        print(json.dumps(res.to_json(), indent=2))
        return 0
    print(f"# {args.model}, {args.robot} robot, P(nrm)={args.task_mix}, {res.paths} paths, "
          f"seed {res.seed}, belief={res.belief}, fatigue={res.fatigue} "
          f"(estimates, {int(100 * 0.95)}% CI)")
    for k, e in res.estimates.items():
        print(f"  {k:13s} {e.mean:12.5f} +/- {e.half_width:.5f}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from generator.render.prism import render_all, stale, write

    params = load_params(args.params)
    models = render_all(params)
    if args.check:
        problems = stale(models)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print(f"models/ is stale: {len(problems)} file(s); run `make models` and commit",
                  file=sys.stderr)
            return 1
        print(f"models/ matches a fresh render ({len(models)} files)")
        return 0
    for path in write(models):
        print(path.relative_to(Path.cwd()) if path.is_relative_to(Path.cwd()) else path)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from generator.pipeline.check import run_check

    return run_check(args)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from generator.pipeline.sweep import run_sweep_cli

    return run_sweep_cli(args)


def _cmd_tables(args: argparse.Namespace) -> int:
    from generator.pipeline.collate import tables_cli

    return tables_cli(args)


def _cmd_figures(args: argparse.Namespace) -> int:
    from generator.pipeline.collate import figures_cli

    return figures_cli(args)


def _cmd_verify(args: argparse.Namespace) -> int:
    from generator.pipeline.verify import verify_cli

    return verify_cli(args)


def _cmd_beyond(args: argparse.Namespace) -> int:
    from generator.studies.beyond import beyond_cli

    return beyond_cli(args)


def _cmd_bench(args: argparse.Namespace) -> int:
    from generator.studies.bench import bench_cli

    return bench_cli(args)


def _params_arg_if_missing(p: argparse.ArgumentParser) -> None:
    if not any("--params" in a.option_strings for a in p._actions):
        _params_arg(p)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hrc", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    s = sub.add_parser("strategy", help="print a robot strategy table")
    _params_arg(s)
    s.add_argument("--model", choices=["no-trust", "single-round", "multi-round"], required=True)
    s.add_argument("--robot", default="high")
    s.add_argument("--task-mix", type=float, default=None,
                   help="design P(nrm) for the multi-round look-ahead (default 0.5)")
    s.add_argument("--task", choices=list(TASKS))
    s.add_argument("--trust", type=float, help="trust estimate (a grid value, e.g. 5)")
    s.add_argument("--fatigue", type=int, help="fatigue level")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=_cmd_strategy)

    s = sub.add_parser("simulate", help="Monte Carlo simulation of the game (independent of PRISM)")
    _params_arg(s)
    s.add_argument("--model", choices=["no-trust", "single-round", "multi-round"], required=True)
    s.add_argument("--robot", default="high")
    s.add_argument("--task-mix", type=float, default=0.5, help="P(nrm) of the simulated game")
    s.add_argument("--design-mix", type=float, default=None,
                   help="P(nrm) the multi-round strategy is optimised for (default: --task-mix)")
    s.add_argument("--paths", type=int, default=10000)
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--belief", choices=["finite", "exact"], default="exact")
    s.add_argument("--fatigue", choices=["levels", "continuous"], default="continuous")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("render", help="render templates/ into models/")
    _params_arg(s)
    s.add_argument("--check", action="store_true", help="fail if models/ differs from a fresh render")
    s.set_defaults(func=_cmd_render)

    s = sub.add_parser("check", help="check any PRISM model against a property file")
    try:
        from generator.pipeline.check import add_check_arguments
        add_check_arguments(s)
    except ImportError:  # pragma: no cover - only while the module is missing
        pass
    s.set_defaults(func=_cmd_check)

    for name, helptext, func in (("sweep", "run a sweep (default: the paper's)", _cmd_sweep),
                                 ("verify", "CI gate: render check, sweep, requirements, report",
                                  _cmd_verify)):
        s = sub.add_parser(name, help=helptext)
        s.add_argument("sweep_file", nargs="?", type=Path, default=None)
        s.add_argument("--engine", choices=["storm", "prism", "both", "sim"], default="storm",
                       help="storm (exact numerics, default), prism (CLI), both (cross-check), sim (statistical estimates)")
        s.add_argument("--jobs", type=int, default=2)
        s.add_argument("--force", action="store_true", help="recompute cached points")
        s.add_argument("--results", type=Path, default=None, help="results directory")
        s.add_argument("--executor", choices=["local", "dask"], default="local",
                       help="where points run: local processes (--jobs of them, default) or "
                            "a dask.distributed cluster (needs the [cluster] extra)")
        s.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="with --executor dask: address of a running Dask scheduler, e.g. "
                            "tcp://HOST:8786 (workers must see --results at the same path); "
                            "default: a LocalCluster of --jobs worker processes")
        s.set_defaults(func=func)
    s = sub.add_parser("tables", help="collate results/records into results/tables")
    s.add_argument("--results", type=Path, default=None)
    s.set_defaults(func=_cmd_tables)
    s = sub.add_parser("figures", help="draw results/figures")
    s.add_argument("--results", type=Path, default=None)
    _params_arg(s)
    s.set_defaults(func=_cmd_figures)
    s = sub.add_parser("beyond", help="optimality gap (MDP, POMDP bounds) and robustness to the "
                                      "task mix (writes results/beyond; ~10 min)")
    from generator.studies.beyond import add_beyond_arguments
    add_beyond_arguments(s)
    _params_arg_if_missing(s)
    s.set_defaults(func=_cmd_beyond)
    s = sub.add_parser("bench", help="speed and memory figures (prints, writes results/bench)")
    s.add_argument("--quick", action="store_true")
    s.set_defaults(func=_cmd_bench)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except HrcError as exc:
        print(f"hrc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hrc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
