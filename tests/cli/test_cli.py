"""The command line: every subcommand is registered from its own module, and the
subcommands that moved out of the library modules still run end to end."""

from __future__ import annotations

import json


from generator.cli.main import COMMANDS, build_parser, main
from generator.model.params import DEFAULT_PARAMS

SUBCOMMANDS = {
    "strategy",
    "simulate",
    "render",
    "docs",
    "check",
    "sweep",
    "verify",
    "diff",
    "tables",
    "figures",
    "beyond",
    "bench",
    "sensitivity",
    "ask",
    "calibrate",
}

OAT = f"""
[sweep]
name = "oat"
params = "{DEFAULT_PARAMS}"
properties = ["efficiency.props", "fatigue.props"]
[grid]
design = "one-at-a-time"
robot = ["high"]
design_mix = [0.5]
x = [1]
[grid.params]
"game.rounds" = [2]
"human.k" = [0.5, 1.3]
"""


def test_every_subcommand_is_registered():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == SUBCOMMANDS
    assert len(COMMANDS) == len(SUBCOMMANDS)


def test_strategy_entry(capsys):
    # multi-round at full trust and no fatigue executes the normal task (P(exec) = 1)
    assert (
        main(["strategy", "--model", "multi-round", "--task", "nrm", "--trust", "7", "--fatigue", "0", "--json"]) == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert len(data["entries"]) == 1 and data["entries"][0]["task"] == "nrm"


def test_bad_input_is_one_line_and_exit_2(capsys):
    assert main(["strategy", "--model", "no-trust", "--trust", "4.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hrc: error: --trust 4.3")


def test_sweep_then_sensitivity(tmp_path, capsys):
    f = tmp_path / "oat.toml"
    f.write_text(OAT)
    res = tmp_path / "res"
    assert main(["sweep", str(f), "--results", str(res), "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    # baseline (paper.toml: human.k = 0.9) + human.k 0.5 + human.k 1.3: 3 points
    assert "sweep oat: 3 points (0 cached, 0 failed)" in out
    assert main(["sensitivity", str(f), "--results", str(res), "--metric", "efficiency"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("sensitivity: 3 of 3 points; wrote ")
    assert (res / "sensitivity_tornado.png").stat().st_size > 0
    rows = (res / "sensitivity.csv").read_text().splitlines()
    assert len(rows) == 2 and ",human.k," in rows[1]  # header + one (strategy, metric, parameter)
