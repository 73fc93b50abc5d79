"""``hrc beyond``: optimality gap (MDP, POMDP bounds), robustness to the task mix, estimator
and statistical studies; writes results/beyond and prints a short summary of its files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from generator.cli.common import params_arg
from generator.model.params import load_params
from generator.paths import RESULTS


def register(sub: Any) -> None:
    s = sub.add_parser(
        "beyond",
        help="optimality gap (MDP, POMDP bounds) and robustness to the task mix (writes results/beyond; ~10 min)",
    )
    s.add_argument("--results", type=Path, default=None, help="results directory (default results/)")
    s.add_argument("--quick", action="store_true", help="smoke test: p=0.5 only, tiny parametric horizon")
    s.add_argument(
        "--render-only",
        action="store_true",
        help="rewrite the tables and figures from results/beyond/*.csv, *.json (no model checking)",
    )
    params_arg(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # pandas, matplotlib and stormpy: only for this subcommand, not every hrc start-up
    import pandas as pd

    from generator.studies.approximation import write_estimator_study, write_statistical_check
    from generator.pipeline.evidence import record_folder
    from generator.studies.beyond import accuracy_ranges, render_beyond, write_beyond

    results = Path(args.results or RESULTS)
    params = load_params(args.params)
    if args.render_only:
        paths = render_beyond(results, threshold=params.accuracy_requirement)
    else:
        paths = write_beyond(results, params=params, quick=args.quick, progress=print)
        paths += write_estimator_study(results, params=params, resolutions=(1, 2) if args.quick else (1, 2, 4))
        paths += write_statistical_check(results, params=params, rounds=(100,) if args.quick else (100, 1000))
        # what results/beyond was computed from (verify marks the section STALE otherwise)
        record_folder(results / "beyond", args.params, params.digest())
    est_file = results / "beyond" / "estimator.csv"
    if est_file.exists():
        est = pd.read_csv(est_file)
        print("estimator error |E[final trust]: DTMC - exact filter| by resolution:")
        for (res, model), g in est[est["metric"] == "trust_end"].groupby(["resolution", "strategy"]):
            print(
                f"  r={res} {model:12s} {g['states'].iloc[0]:6d} states: "
                f"{g['abs_error'].iloc[0]:.4f} (CI +/- {g['ci95'].iloc[0]:.4f})"
            )
    gap = pd.read_csv(results / "beyond" / "optimality_gap.csv")
    print(
        "ISTSG efficiency as % of: POMDP upper bound | MDP constrained | MDP unconstrained | "
        "obs.-based + accuracy upper bound"
    )
    for _, r in gap.iterrows():
        print(
            f"  N={int(r['rounds']):3d} p={r['p']:.1f}: {r['istsg_pct_pomdp_upper']:6.2f} % | "
            f"{r['istsg_pct_mdp_constrained']:6.2f} % | {r['istsg_pct_mdp_unconstrained']:6.2f} % | "
            f"{r['istsg_pct_obs_constrained_upper']:6.2f} %"
        )
    rob = pd.read_csv(results / "beyond" / "robustness.csv")
    ranges = accuracy_ranges(rob, params.accuracy_requirement)
    print(f"accuracy >= {params.accuracy_requirement:g} with the p0=0.5 tables ({int(rob['rounds'].iloc[0])} rounds):")
    for _, r in ranges.iterrows():
        print(f"  {r['strategy']:12s} {r['range_interpolated']}")
    par = json.loads((results / "beyond" / "parametric_robustness.json").read_text())
    worst = max(e["max_abs_diff"] for e in par["strategies"].values())
    print(f"parametric ({par['rounds']} rounds): max |exact - float| = {worst:.2e}")
    errors = gap[[c for c in gap.columns if c.endswith("_error")]].notna().to_numpy().sum()
    print(f"{len(paths)} files written to {results / 'beyond'}" + (f"; {errors} POMDP errors" if errors else ""))
    return 0 if errors == 0 else 1
