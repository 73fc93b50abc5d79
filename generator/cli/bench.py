"""``hrc bench``: speed and memory figures (printed, written to results/bench; no asserts)."""

from __future__ import annotations

import argparse
from typing import Any

from generator.paths import RESULTS


def register(sub: Any) -> None:
    s = sub.add_parser("bench", help="speed and memory figures (prints, writes results/bench)")
    s.add_argument("--quick", action="store_true")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from generator.studies.bench import bench  # pandas, stormpy: only for this subcommand
    from generator.studies.bench_prism import prism_lines  # pandas, as above
    from generator.studies.bench_verify import verify_lines  # pandas, as above

    out_dir = RESULTS / "bench"
    frames = bench(quick=args.quick, out_dir=out_dir)
    o = frames["overhead"].iloc[0]
    print(
        f"1. default sweep, {int(o['points'])} points: runner {o['runner_s']:.1f} s (1 job), "
        f"{o['runner_2jobs_s']:.1f} s (2 jobs); bare stormpy (same compact models and "
        f"properties, 1 process) {o['bare_stormpy_s']:.1f} s; overhead ratio {o['ratio']:.2f}"
    )
    g = frames["smc"].iloc[0]
    print(
        f"1d. game verdicts (SMC, 2 jobs): {int(g['verdicts'])} (requirement, point) pairs at "
        f"{int(g['points'])} points, {int(g['paths'])} paths, {g['smc_2jobs_s']:.1f} s; the "
        f"finite-model sweep (2 jobs, same run) {g['finite_sweep_2jobs_s']:.1f} s; ratio "
        f"{g['ratio']:.2f} ({int(g['pass'])} PASS, {int(g['fail'])} FAIL, "
        f"{int(g['undecided'])} UNDECIDED, {int(g['unsupported'])} UNSUPPORTED, "
        f"{int(g['error'])} ERROR)"
    )
    qs = frames["questions"]
    print("1b. the paper sweep alone and with properties/questions.props (1 job, same run):")
    for _, r in qs.iterrows():
        print(
            f"   {r['sweep']:18s} {int(r['points'])} points x {int(r['properties'])} "
            f"properties: {r['seconds']:.1f} s, full-model builds {int(r['full_model_builds'])}, "
            f"ratio {r['ratio']:.2f}"
        )
    print("1c. the paper sweep through the forward engine (fresh, same run; the questions are UNSUPPORTED by it):")
    for _, r in frames["forward"].iterrows():
        print(
            f"   {r['fatigue']:6s} r={int(r['resolution'])}: {int(r['points'])} points, "
            f"{int(r['jobs'])} jobs, {r['seconds']:.1f} s, {int(r['states_per_round'])} "
            f"states per round, {int(r['answered'])}/{int(r['properties'])} properties "
            f"answered, {int(r['errors'])} failed points"
        )
    print(
        "1e. the batched Storm engine (1 job unless said; same run; ratios to the bare build and to the paper sweep):"
    )
    for line in batched_lines(frames["batched"]):
        print(line)
    print("2. PRISM (ratio = PRISM time / runner time, measured in this run):")
    for line in prism_lines(frames["prism"]):
        print(line)
    sc = frames["scaling"]
    print("3. scaling (high robot, p=0.5, x=2, 3 properties):")
    for _, r in sc.iterrows():
        print(
            f"   {r['form']:7s} N={int(r['rounds']):4d} resolution={int(r['resolution'])}: "
            f"{int(r['states']):8d} states, {int(r['transitions']):9d} transitions, build "
            f"{r['build']:.2f} s, check {r['check']:.2f} s, peak RSS {r['peak_rss_mb']:.0f} MB"
        )
    for form in ("compact", "full"):
        sub = sc[sc["form"] == form]
        if len(sub):
            print(
                f"   fitted exponents in N ({form}): states {sub['exponent_states'].iloc[0]:.2f}, "
                f"build {sub['exponent_build'].iloc[0]:.2f}, check {sub['exponent_check'].iloc[0]:.2f}"
            )
    print("4. ISTSG solve time (whole table):")
    for _, r in frames["istsg"].iterrows():
        print(f"   grid step {r['grid_step']:<5g} depth {int(r['depth']):2d}: {r['seconds'] * 1000:.1f} ms")
    print("5. make verify's phases (paper sweep, fresh results folder; wall and CPU seconds):")
    for line in verify_lines(frames["verify"]):
        print(line)
    print(f"written to {out_dir}")
    return 0


def batched_lines(df: Any) -> list[str]:
    """Section 1e's lines: each sweep row with its ratios, then the spells point's two
    builds (Storm's, direct.py's) with the ratio to Storm's."""
    out: list[str] = []
    builds = df[df["run"].str.startswith("spells point")]
    for _, r in df.drop(builds.index).iterrows():
        extra = (
            ""
            if r["run"].startswith("bare")
            else f", {int(r['properties'])} properties, {int(r['batched'])} batched, "
            f"{int(r['full_model_builds'])} full-model builds, {int(r['errors'])} errors"
        )
        out.append(
            f"   {r['run']:40s} {int(r['points'])} points, {int(r['jobs'])} jobs: {r['seconds']:.1f} s "
            f"(x{r['ratio_to_bare_build']:.2f} bare build, x{r['ratio_to_paper_sweep']:.2f} paper sweep); "
            f"CPU {r['cpu_seconds']:.1f} s (x{r['cpu_ratio_to_bare_build']:.2f}, "
            f"x{r['cpu_ratio_to_paper_sweep']:.2f}), load {r['load_1min']:.1f}{extra}"
        )
    storm_s = None
    for _, r in builds.iterrows():  # one spells point's compact model, no properties
        storm_s = storm_s or r["seconds"]
        out.append(
            f"   {r['run']:40s} {int(r['states']):,} states: {r['seconds']:.2f} s, CPU "
            f"{r['cpu_seconds']:.2f} s (x{r['seconds'] / storm_s:.2f} Storm's), load {r['load_1min']:.1f}"
        )
    return out
